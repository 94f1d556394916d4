# Issue 24 (the paper's model as written): every run is the benchmark compression
# (benchmark.yaml: 5000 pentagons, the paper's law, V_c = 2e-5, dt = 0.1), to strain 0.006
# (1.4 x the peak strain: the drop and the secondary peaks) unless the grid says otherwise;
# runs sharing a packing reuse one sample, and a study sharing points with another takes
# them over (cdem sweep --reuse). docs/paper-reproduction.md is built from the tables that
# scripts/paper_reproduction.py --collect makes of these sweeps (its docstring has the
# commands).
# The coordination z = 6, 5, 4, 3 at phi 0.84 (seed 1): the paper finds E_M falling
# linearly with z, a lower peak, smaller secondary peaks and residual stiffness, diffuse
# cracks at small z. z = 3 peaks later (strain 0.006 in the first pass): it runs to 0.009.
#   cdem sweep configs/paper/coordination.yml -o runs/paper/coordination --workers 1 \
#       --reuse runs/paper/benchmark-seeds
name: paper-coordination
base: benchmark.yaml
grid:
  cohesion.z, compression.eps_max:
    - [6.0, 0.006]
    - [5.0, 0.006]
    - [4.0, 0.006]
    - [3.0, 0.009]
  compression.stop_fraction: [0.0]
replicates: 1
