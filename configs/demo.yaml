# A small uniaxial compression: 500 bonded pentagons, about a minute on a 2-core laptop.
#   cdem compress configs/demo.yaml      (packs first, then compresses; outputs in runs/demo)
# Units (docs/model.md section 1): lengths in mean grain diameters d, stresses in E_mu, time in t0.
# The platen moves at 1e-4, 5x the paper's V_c = 2e-5 (configs/paper/benchmark.yaml),
# so the demo reaches the post-peak in about 12 000 steps; the two platens' stresses in
# stress_strain.csv show that it is still quasi-static.
name: demo
seed: 1
packing:     {n_particles: 500, shape: pentagon, size_range: [0.5, 1.5],
              orientation: same, phi: 0.84, aspect_ratio: 1.2}
cohesion:    {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, R_over_r: 1.0, z: 6.0,
              section: diameter, displacement: paper, damping_ratio: 1.0}
contact:     {mu_pp: 0.3, mu_pw: 0.5}
solver:      {dt: 0.1, theta: 0.5, tol: 1.666e-4, max_iter: 200}
compression: {velocity: 1.0e-4, eps_max: 0.01, stop_fraction: 0.3,
              record_every: 100, snapshot_every: 1000, checkpoint_every: 5000,
              max_steps: 100000}
