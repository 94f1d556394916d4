# The benchmark on three packings (seeds 0, 1, 2; issue 16): behaviour and reproducibility,
# run past the secondary peaks (stop_fraction 0: to eps_max; a post-peak stop at 5 %
# of the peak ended two of three runs before any).
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, V_c = 2e-5,
# dt = 0.1; 5-15 minutes a run on one thread here); runs sharing a packing reuse one
# sample. docs/paper-reproduction.md reads the results (scripts/paper_reproduction.py).
#   cdem sweep configs/paper/benchmark-seeds.yml -o runs/paper/benchmark-seeds [--workers N | --scheduler ADDRESS]
name: paper-benchmark-seeds
base: benchmark.yaml
grid:
  seed: [0, 1, 2]
  compression.eps_max: [0.008]
  compression.stop_fraction: [0.0]
replicates: 1
