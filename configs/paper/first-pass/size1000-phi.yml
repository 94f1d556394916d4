# First pass (issue 16): the phi study at 1000 grains for the four readings of phi and the
# paste section, on four of the six phi values (the readings not chosen, beside the chosen).
#   cdem sweep configs/paper/first-pass/size1000-phi.yml -o runs/size1000/phi
name: size1000-phi
base: ../benchmark.yaml
grid:
  packing.n_particles: [1000]
  packing.phi_basis: [disc, grain]
  cohesion.section: [radius, voronoi]
  packing.phi: [0.60, 0.70, 0.80, 0.84]
replicates: 1
