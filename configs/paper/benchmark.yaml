# The paper's benchmark (docs/model.md section 9): 5000 regular pentagons, phi = 0.84,
# H/W = 1.2, full Delaunay network (z = 6), R/r = 1, dt = 0.1, V = 5e-3, V_c = 2e-5;
# section: diameter (S = 2 min(r_i, r_j) / n_pts; until 7a4ebde section: radius, the same
# expression at R/r = 1: the studies' runs of 2026-12-22 were made with it);
# the shear strength is the paper's sigma_r / (2 (1 + nu)) = 2e-3 (sigma_r_t left out, so a
# sweep over sigma_r scales it too); displacement: paper (the paper's law, Delta = d - l0 n0;
# the default since issue 24, docs/model-choices.md); the packing's press 1 d and final mix
# 75 d (issue 24: a 3 d press left the sample weak under its top crust, docs/packing.md).
#   cdem pack configs/paper/benchmark.yaml        (the sample, runs/benchmark/sample.h5)
#   cdem compress configs/paper/benchmark.yaml    (the compression to post-peak)
name: benchmark
seed: 1
packing:     {n_particles: 5000, shape: pentagon, size_range: [0.5, 1.5], phi_basis: disc,
              orientation: same, phi: 0.84, aspect_ratio: 1.2, wall_speed: 5.0e-3,
              press_layer: 1.0, final_mix_travel: 75.0}
cohesion:    {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, R_over_r: 1.0, z: 6.0,
              section: diameter, displacement: paper, damping_ratio: 1.0}
contact:     {mu_pp: 0.3, mu_pw: 0.5}
solver:      {dt: 0.1, theta: 0.5, tol: 1.666e-4, max_iter: 200}
compression: {velocity: 2.0e-5, eps_max: 0.01, stop_fraction: 0.3,
              record_every: 100, snapshot_every: 5000, checkpoint_every: 20000,
              max_steps: 1000000}  # a safety limit: eps_max or the post-peak stop ends it
