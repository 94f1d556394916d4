# Second pass (issue 16, 2026-12-22): the phi study's middle points, each its own packing.
# The post-peak stop (0.3) ends each run after the peak: the paper's statement is on E_M.
name: phi-mid
base: ../benchmark.yaml
# section: radius, as the base had when these ran (the same numbers as diameter at
# R/r = 1); pinned so the run ids stay those runs'.
grid:
  cohesion.section: [radius]
  packing.phi: [0.65, 0.75, 0.8]
  compression.eps_max: [0.008]
replicates: 1
