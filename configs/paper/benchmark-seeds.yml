# Issue 24 (the paper's model as written): every run is the benchmark compression
# (benchmark.yaml: 5000 pentagons, the paper's law, V_c = 2e-5, dt = 0.1), to strain 0.006
# (1.4 x the peak strain: the drop and the secondary peaks) unless the grid says otherwise;
# runs sharing a packing reuse one sample, and a study sharing points with another takes
# them over (cdem sweep --reuse). docs/paper-reproduction.md is built from the tables that
# scripts/paper_reproduction.py --collect makes of these sweeps (its docstring has the
# commands).
# The benchmark on three packings (seeds 0, 1, 2): behaviour, reproducibility, the
# fracture pattern (stages I-III).
#   cdem sweep configs/paper/benchmark-seeds.yml -o runs/paper/benchmark-seeds --workers 2
name: paper-benchmark-seeds
base: benchmark.yaml
grid:
  seed: [0, 1, 2]
  compression.eps_max: [0.006]
  compression.stop_fraction: [0.0]
replicates: 1
