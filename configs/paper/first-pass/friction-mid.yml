# Second pass (issue 16, 2026-12-22): friction at mu 0.1 and 0.5, phi 0.84 and 0.7 (on the
# benchmark's and the phi study's samples, --reuse). At 0.84 the post-peak
# statements are on mu 0 and 0.3 (first pass); these read E_M and nu_M, so they stop
# after the peak (0.3).
name: friction-mid
base: ../benchmark.yaml
# section: radius, as the base had when these ran (the same numbers as diameter at
# R/r = 1); pinned so the run ids stay those runs'.
grid:
  cohesion.section: [radius]
  packing.phi: [0.84, 0.7]
  contact.mu_pp: [0.1, 0.5]
  compression.eps_max: [0.008]
replicates: 1
