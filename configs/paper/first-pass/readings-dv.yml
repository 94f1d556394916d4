# First pass of the 5000-grain studies (issue 16): a reduced grid, run to strain 0.008 without
# the post-peak stop so every study shares the benchmark's point (seed 1). Commands: README.md.
name: readings-dv
base: ../benchmark.yaml
grid:
  packing.phi_basis: [disc]
  cohesion.section: [radius, voronoi]
  compression.eps_max: [0.008]
  compression.stop_fraction: [0.0]
replicates: 1
