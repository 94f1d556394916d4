# The friction study: E_M changes by < 4 %, nu_M 0.145-0.2; mu 0 fails abruptly.
# At 1000 grains, the paper's settings otherwise (../benchmark.yaml: V_c = 2e-5, dt = 0.1),
# for both readings of phi (packing.phi_basis) and both paste sections (cohesion.section):
# the evidence docs/packing.md weighs, and the tables of the readings not chosen in
# docs/paper-reproduction.md. Runs sharing a packing reuse one sample.
#   cdem sweep configs/paper/size1000/friction.yml -o runs/size1000/friction
name: size1000-friction
base: ../benchmark.yaml
grid:
  packing.n_particles: [1000]
  packing.phi_basis: [disc, grain]
  cohesion.section: [radius, voronoi]
  packing.phi: [0.60, 0.70, 0.84]
  contact.mu_pp: [0.0, 0.1, 0.3, 0.5, 0.7]
  compression.stop_fraction: [0.05]
replicates: 1
