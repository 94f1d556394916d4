# Issue 24 (the fracture pattern): what the pattern becomes as the compression goes on.
# The paper draws its stage III after "several minor peaks which correspond to the
# extension of the macroscopic crack or the initiation of a new one"; it does not give
# that stage's strain. benchmark-seeds stops at strain 0.006 (1.4 x the peak strain).
# The same three packings (seeds 0-2, the same samples), the benchmark unchanged, to
# strain 0.012: up to 0.006 these runs are benchmark-seeds' runs step for step (the same
# spec and seed), after it they show whether the later cracks follow the diagonals or
# the platens. An experiment on the reading, not a change of the stop: benchmark-seeds
# stays the benchmark's verdict.
#   cdem sweep configs/paper/benchmark-long.yml -o runs/paper/benchmark-long \
#       --workers 2 --reuse runs/paper/benchmark-seeds
name: paper-benchmark-long
base: benchmark.yaml
grid:
  seed: [0, 1, 2]
  compression.eps_max: [0.012]
  compression.stop_fraction: [0.0]
replicates: 1
