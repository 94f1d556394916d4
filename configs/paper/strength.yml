# Issue 24 (the paper's model as written): every run is the benchmark compression
# (benchmark.yaml: 5000 pentagons, the paper's law, V_c = 2e-5, dt = 0.1), to strain 0.006
# (1.4 x the peak strain: the drop and the secondary peaks) unless the grid says otherwise;
# runs sharing a packing reuse one sample, and a study sharing points with another takes
# them over (cdem sweep --reuse). docs/paper-reproduction.md is built from the tables that
# scripts/paper_reproduction.py --collect makes of these sweeps (its docstring has the
# commands).
# The strength sigma_r from 2e-4 to 5e-3 at the paper's V_c = 2e-5 (seed 1): peak stress
# and strain scale with sigma_r, E_M unchanged, no secondary peaks at 2e-4. Each run goes
# to 1.4 x its expected peak strain (eps_max = 0.006 sigma_r / 5e-3). At 2e-4 the peak
# comes a few elastic-wave transits after the start: see strength-qs.yml.
#   cdem sweep configs/paper/strength.yml -o runs/paper/strength --workers 1 \
#       --reuse runs/paper/benchmark-seeds
name: paper-strength
base: benchmark.yaml
grid:
  cohesion.sigma_r, compression.eps_max:
    - [2.0e-4, 2.4e-4]
    - [5.0e-4, 6.0e-4]
    - [1.0e-3, 1.2e-3]
    - [2.0e-3, 2.4e-3]
    - [5.0e-3, 0.006]
  compression.stop_fraction: [0.0]
replicates: 1
