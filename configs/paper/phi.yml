# Issue 24 (the paper's model as written): every run is the benchmark compression
# (benchmark.yaml: 5000 pentagons, the paper's law, V_c = 2e-5, dt = 0.1), to strain 0.006
# (1.4 x the peak strain: the drop and the secondary peaks) unless the grid says otherwise;
# runs sharing a packing reuse one sample, and a study sharing points with another takes
# them over (cdem sweep --reuse). docs/paper-reproduction.md is built from the tables that
# scripts/paper_reproduction.py --collect makes of these sweeps (its docstring has the
# commands).
# The solid fraction from 0.60 to 0.84 (disc basis), one packing each (seed 1): the paper
# finds E_M growing with phi, by up to 40 %; z = 6 at every phi.
#   cdem sweep configs/paper/phi.yml -o runs/paper/phi --workers 1 \
#       --reuse runs/paper/friction --reuse runs/paper/benchmark-seeds
name: paper-phi
base: benchmark.yaml
# Stopped after the peak (E_M is what this study reads), but for 0.84, the benchmark's
# point, which runs past it.
grid:
  packing.phi, compression.stop_fraction:
    - [0.60, 0.3]
    - [0.65, 0.3]
    - [0.70, 0.3]
    - [0.75, 0.3]
    - [0.80, 0.3]
    - [0.84, 0.0]
  compression.eps_max: [0.006]
replicates: 1
