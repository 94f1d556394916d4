# Second pass (issue 16, 2026-12-22): z = 4 and 3 (each its own network, so its own
# packing), to strain 0.009 without the post-peak stop: the paper reads the broken maps
# at 0.009. z = 6 is the benchmark's point (bench-s1, to 0.008).
name: coordination-mid
base: ../benchmark.yaml
# section: radius, as the base had when these ran (the same numbers as diameter at
# R/r = 1); pinned so the run ids stay those runs'.
grid:
  cohesion.section: [radius]
  cohesion.z: [4.0, 3.0]
  compression.eps_max: [0.009]
  compression.stop_fraction: [0.0]
replicates: 1
