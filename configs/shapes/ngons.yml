# Issue 30's shape study, regular n-gons: regular polygons of 3 to 12 sides (random
# orientations) at grain phi 0.75 and z = 6 (the benchmark's reduction of the full
# network), the benchmark's material and loading, 2000 grains, three packings (seeds 0-2).
#   cdem sweep configs/shapes/ngons.yml -o runs/shapes/ngons --workers 2
name: shapes-ngons
base: ../paper/benchmark.yaml
grid:
  seed: [0, 1, 2]
  packing.n_particles: [2000]
  packing.shape: [polygon]
  packing.n_vertices: [3, 4, 5, 6, 7, 8, 9, 10, 11, 12]
  packing.orientation: [random]
  packing.phi_basis: [grain]
  packing.phi: [0.75]
replicates: 1
