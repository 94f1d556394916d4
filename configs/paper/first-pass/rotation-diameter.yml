# Second pass of the 5000-grain studies (issue 16, 2026-12-22): the rotation study on the
# default section: diameter (S = 2 min(r_i, r_j) / n_pts, independent of R and of l0), from
# R/r = 0 (paste, no resistance to rotation). Its R/r = 1 point is the benchmark's (bench-s1):
# diameter and radius are the same expression there (tests/regression/test_compress.py).
# The post-peak stop (0.3) ends each run after the peak: the paper's statement is on E_M.
name: rotation-diameter
base: ../benchmark.yaml
grid:
  cohesion.section: [diameter]
  cohesion.R_over_r: [0.0, 2.0, 0.5, 1.5]
  compression.eps_max: [0.008]
replicates: 1
