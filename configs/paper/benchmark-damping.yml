# Issue 24 (the fracture pattern): does more damping of the release after the peak bring
# the paper's diagonal planes? The benchmark (benchmark.yaml) on the two packings whose
# post-peak breakage comes fastest (seeds 0 and 2 of benchmark-seeds), with the cohesive
# dashpots at 4 times the critical damping (the paper's: 1); to strain 0.006 as
# benchmark-seeds. An experiment on the cause, not the paper's model: damping_ratio stays 1
# in benchmark.yaml.
#   cdem sweep configs/paper/benchmark-damping.yml -o runs/paper/benchmark-damping \
#       --workers 2 --reuse runs/paper/benchmark-seeds
name: paper-benchmark-damping
base: benchmark.yaml
grid:
  seed: [0, 2]
  cohesion.damping_ratio: [4.0]
  compression.eps_max: [0.006]
  compression.stop_fraction: [0.0]
replicates: 1
