# Issue 24 (the paper's model as written): every run is the benchmark compression
# (benchmark.yaml: 5000 pentagons, the paper's law, V_c = 2e-5, dt = 0.1), to strain 0.006
# (1.4 x the peak strain: the drop and the secondary peaks) unless the grid says otherwise;
# runs sharing a packing reuse one sample, and a study sharing points with another takes
# them over (cdem sweep --reuse). docs/paper-reproduction.md is built from the tables that
# scripts/paper_reproduction.py --collect makes of these sweeps (its docstring has the
# commands).
# The strength study at a quasi-static loading: V_c = 2e-5 sigma_r / 5e-3 and eps_max =
# 0.006 sigma_r / 5e-3, so every run takes the benchmark's steps to its peak and as many
# elastic-wave transits of the sample (seed 1; sigma_r = 5e-3 is the benchmark's point).
#   cdem sweep configs/paper/strength-qs.yml -o runs/paper/strength-qs --workers 1 \
#       --reuse runs/paper/benchmark-seeds
name: paper-strength-qs
base: benchmark.yaml
grid:
  cohesion.sigma_r, compression.velocity, compression.eps_max:
    - [2.0e-4, 8.0e-7, 2.4e-4]
    - [5.0e-4, 2.0e-6, 6.0e-4]
    - [1.0e-3, 4.0e-6, 1.2e-3]
    - [2.0e-3, 8.0e-6, 2.4e-3]
    - [5.0e-3, 2.0e-5, 0.006]
  compression.stop_fraction: [0.0]
replicates: 1
