# Second pass (issue 16, 2026-12-22): z = 5, the coordination study's fourth point (its own
# network, so its own packing), to strain 0.009 without the post-peak stop.
name: coordination-z5
base: ../benchmark.yaml
grid:
  cohesion.z: [5.0]
  compression.eps_max: [0.009]
  compression.stop_fraction: [0.0]
replicates: 1
