# Second pass (issue 16, 2026-12-22): the strength study's middle points on the benchmark's
# sample (E_M and peak / sigma_r; the secondary peaks are read at 2e-4, first pass).
name: strength-mid
base: ../benchmark.yaml
grid:
  cohesion.sigma_r: [5.0e-4, 2.0e-3]
  compression.eps_max: [0.008]
replicates: 1
