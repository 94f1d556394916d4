# Issue 30's Voronoi study: a Voronoi rock's grain fraction from 0.85 to 0.98 (the cells
# shrunk by the gap that gives it; sections the shared edges), the benchmark's material and
# loading, 2000 cells, three packings (seeds 0-2).
#   cdem sweep configs/shapes/voronoi-phi.yml -o runs/shapes/voronoi-phi --workers 2
name: shapes-voronoi-phi
base: ../paper/benchmark.yaml
grid:
  seed: [0, 1, 2]
  packing.n_particles: [2000]
  packing.shape: [voronoi]
  packing.phi_basis: [grain]
  cohesion.section: [edge]
  packing.phi: [0.85, 0.90, 0.95, 0.98]
replicates: 1
