# The rotation-resistance study at phi 0.84: E_M grows with R/r, levelling off above 1.
# At 1000 grains, the paper's settings otherwise (../benchmark.yaml: V_c = 2e-5, dt = 0.1),
# for both readings of phi (packing.phi_basis) and both paste sections (cohesion.section):
# the evidence docs/packing.md weighs, and the tables of the readings not chosen in
# docs/paper-reproduction.md. Runs sharing a packing reuse one sample.
#   cdem sweep configs/paper/size1000/rotation.yml -o runs/size1000/rotation
name: size1000-rotation
base: ../benchmark.yaml
# R/r = 0 (the paper's first point) has no paste under section: radius (S = 2 R / n_pts,
# refused); the study starts at 0.25. See docs/paper-reproduction.md, rotation.
grid:
  packing.n_particles: [1000]
  packing.phi_basis: [disc, grain]
  cohesion.section: [radius, voronoi]
  cohesion.R_over_r: [0.25, 0.5, 1.0, 1.5, 2.0]
replicates: 1
