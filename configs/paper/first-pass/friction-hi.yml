# First pass of the 5000-grain studies (issue 16): a reduced grid, run to strain 0.008 without
# the post-peak stop so every study shares the benchmark's point (seed 1). Commands: README.md.
name: friction-hi
base: ../benchmark.yaml
# section: radius, as the base had when these ran (the same numbers as diameter at
# R/r = 1); pinned so the run ids stay those runs'.
grid:
  cohesion.section: [radius]
  packing.phi: [0.84]
  contact.mu_pp: [0.0, 0.3, 0.7]
  compression.eps_max: [0.008]
  compression.stop_fraction: [0.0]
replicates: 1
