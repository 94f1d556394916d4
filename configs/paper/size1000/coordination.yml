# The coordination study at phi 0.84: E_M linear in z; run to strain 0.009.
# At 1000 grains, the paper's settings otherwise (../benchmark.yaml: V_c = 2e-5, dt = 0.1),
# for both readings of phi (packing.phi_basis) and both paste sections (cohesion.section):
# the evidence docs/packing.md weighs, and the tables of the readings not chosen in
# docs/paper-reproduction.md. Runs sharing a packing reuse one sample.
#   cdem sweep configs/paper/size1000/coordination.yml -o runs/size1000/coordination
name: size1000-coordination
base: ../benchmark.yaml
grid:
  packing.n_particles: [1000]
  packing.phi_basis: [disc, grain]
  cohesion.section: [radius, voronoi]
  cohesion.z: [6.0, 5.0, 4.0, 3.0]
  compression.eps_max: [0.009]
  compression.stop_fraction: [0.0]
  compression.max_steps: [1000000]
replicates: 1
