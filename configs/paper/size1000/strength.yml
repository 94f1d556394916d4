# The strength study at phi 0.84: peak stress scales with sigma_r, E_M unchanged.
# At 1000 grains, the paper's settings otherwise (../benchmark.yaml: V_c = 2e-5, dt = 0.1),
# for both readings of phi (packing.phi_basis) and both paste sections (cohesion.section):
# the evidence docs/packing.md weighs, and the tables of the readings not chosen in
# docs/paper-reproduction.md. Runs sharing a packing reuse one sample.
#   cdem sweep configs/paper/size1000/strength.yml -o runs/size1000/strength
name: size1000-strength
base: ../benchmark.yaml
grid:
  packing.n_particles: [1000]
  packing.phi_basis: [disc, grain]
  cohesion.section: [radius, voronoi]
  cohesion.sigma_r: [2.0e-4, 5.0e-4, 1.0e-3, 2.0e-3, 5.0e-3]
  compression.stop_fraction: [0.05]
replicates: 1
