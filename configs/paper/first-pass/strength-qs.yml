# Second pass (issue 16, 2026-12-22): the strength study at a quasi-static loading.
# At V_c = 2e-5 (strength.yml) the sample with sigma_r = 2e-4 reaches its peak after
# 8.8 elastic-wave transits of its height (the benchmark: 253), so its E_M fit (10-50 %
# of the peak) reads the start's wave, not the material (docs/paper-reproduction.md,
# strength). Here V_c and eps_max scale with sigma_r, V_c = 2e-5 sigma_r / 5e-3: every
# run takes the benchmark's steps to its peak and as many transits. sigma_r = 5e-3 is the
# benchmark's point (bench-s1). No post-peak stop: the 2e-4 curve's secondary peaks.
name: strength-qs
base: ../benchmark.yaml
# section: radius, as the base had when these ran (the same numbers as diameter at
# R/r = 1); pinned so the run ids stay those runs'.
grid:
  cohesion.section: [radius]
  cohesion.sigma_r, compression.velocity, compression.eps_max:
    - [2.0e-4, 8.0e-7, 3.2e-4]
    - [1.0e-3, 4.0e-6, 1.6e-3]
    - [5.0e-4, 2.0e-6, 8.0e-4]
    - [2.0e-3, 8.0e-6, 3.2e-3]
  compression.stop_fraction: [0.0]
replicates: 1
