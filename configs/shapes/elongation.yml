# Issue 30's shape study, elongation: random convex octagons of elongation 1, 1.5, 2 and 3
# (each grain's, random orientations) at grain phi 0.75 and the full network, the
# benchmark's material and loading, 2000 grains, three packings (seeds 0-2).
#   cdem sweep configs/shapes/elongation.yml -o runs/shapes/elongation --workers 2
name: shapes-elongation
base: ../paper/benchmark.yaml
grid:
  seed: [0, 1, 2]
  packing.n_particles: [2000]
  packing.shape: [random_convex]
  packing.n_vertices: [8]
  packing.orientation: [random]
  packing.phi_basis: [grain]
  packing.phi: [0.75]
  packing.elongation: [1.0, 1.5, 2.0, 3.0]
replicates: 1
