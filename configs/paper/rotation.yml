# Issue 24 (the paper's model as written): every run is the benchmark compression
# (benchmark.yaml: 5000 pentagons, the paper's law, V_c = 2e-5, dt = 0.1), to strain 0.006
# (1.4 x the peak strain: the drop and the secondary peaks) unless the grid says otherwise;
# runs sharing a packing reuse one sample, and a study sharing points with another takes
# them over (cdem sweep --reuse). docs/paper-reproduction.md is built from the tables that
# scripts/paper_reproduction.py --collect makes of these sweeps (its docstring has the
# commands).
# The rotation resistance R/r from 0 to 2 at phi 0.84 on three packings, under both
# displacement laws (the paper's, the default, and the objective one): the paper finds E_M
# up to 20 % higher at 2, levelling off above 1. Only R/r = 1 runs past the peak (it is
# the benchmark's point); the others stop after it (stop_fraction 0.3): E_M is what
# this study reads.
# Scope (2026-12-24, the session's CPU budget): the paper's law on the five R/r, the
# objective law on 0, 1 and 2 (R/r 1 stopping after the peak like the others). On 2026-12-24
# the points ran one at a time, the paper's law first, as one-point sweeps into the same
# directory (the same run ids); 21 of the 24 finished.
#   cdem sweep configs/paper/rotation.yml -o runs/paper/rotation --workers 1 \
#       --reuse runs/paper/benchmark-seeds
name: paper-rotation
base: benchmark.yaml
grid:
  cohesion.displacement, cohesion.R_over_r, compression.stop_fraction:
    - [paper, 0.0, 0.3]
    - [paper, 0.5, 0.3]
    - [paper, 1.0, 0.0]
    - [paper, 1.5, 0.3]
    - [paper, 2.0, 0.3]
    - [objective, 0.0, 0.3]
    - [objective, 2.0, 0.3]
    - [objective, 1.0, 0.3]
  seed: [0, 1, 2]
  compression.eps_max: [0.006]
replicates: 1
