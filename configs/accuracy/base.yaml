# The reduced benchmark of the speed-against-error study (docs/accuracy.md): the paper's
# benchmark (configs/paper/benchmark.yaml) at 1000 grains, the platen at 1e-4 (5x the
# paper's V_c, post-peak in about 14 000 steps at dt = 0.1), every run stopped at strain
# 0.004 so all cover the same elastic part, peak and first softening. The sweeps beside
# this file vary one solver setting each; scripts/accuracy.py runs them all and writes
# the report.
name: accuracy
seed: 1
packing:     {n_particles: 1000, shape: pentagon, size_range: [0.5, 1.5],
              orientation: same, phi: 0.84, aspect_ratio: 1.2, wall_speed: 5.0e-3,
              dt: 0.1}
cohesion:    {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, sigma_r_t: 2.0e-3, R_over_r: 1.0, z: 6.0,
              section: voronoi, damping_ratio: 1.0}
contact:     {mu_pp: 0.3, mu_pw: 0.5}
solver:      {dt: 0.1, theta: 0.5, tol: 1.0e-4, max_iter: 200}
compression: {velocity: 1.0e-4, eps_max: 0.004, stop_fraction: 0.3,
              record_every: 10, snapshot_every: 1000000, checkpoint_every: 20000,
              max_steps: 700000}
