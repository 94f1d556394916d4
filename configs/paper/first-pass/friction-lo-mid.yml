# Second pass (issue 16, 2026-12-22): friction at phi 0.6, on the phi study's sample
# (--reuse; mu 0.3 is the phi study's point). E_M and nu_M: the post-peak stop (0.3).
name: friction-lo-mid
base: ../benchmark.yaml
# section: radius, as the base had when these ran (the same numbers as diameter at
# R/r = 1); pinned so the run ids stay those runs'.
grid:
  cohesion.section: [radius]
  packing.phi: [0.6]
  contact.mu_pp: [0.0, 0.7, 0.1, 0.5]
  compression.eps_max: [0.008]
replicates: 1
