# First pass of the 5000-grain studies (issue 16): a reduced grid, run to strain 0.008 without
# the post-peak stop so every study shares the benchmark's point (seed 1). Commands: README.md.
name: rotation
base: ../benchmark.yaml
# The rotation study on section: radius (the benchmark's), run 2026-12-22 into
# RUNS/paper/rotation (the name is kept so the run ids are those runs'). S = 2 R / n_pts
# makes the stiffness grow with R; R/r = 0 (the paper's first point) has no paste under it
# (refused), so the study starts at 0.25. The default section is now diameter
# (rotation-diameter.yml). See docs/paper-reproduction.md, rotation.
grid:
  cohesion.section: [radius]
  cohesion.R_over_r: [0.25, 1.0, 2.0]
  compression.eps_max: [0.008]
  compression.stop_fraction: [0.0]
replicates: 1
