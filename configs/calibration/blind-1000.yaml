# The start of the blind-recovery calibrations (scripts/calibration_study.py,
# docs/calibration.md): the paper's benchmark material (configs/paper/benchmark.yaml) at
# 1000 grains, the platen at 1e-4 (5x the paper's V_c, as configs/accuracy/base.yaml:
# post-peak in about 15 000 steps at dt = 0.1). cdem calibrate scales the loading with
# each point's material (dt ~ E^-1/2, V_c ~ sigma_r / E^1/2, eps_max ~ sigma_r / E), so
# every point takes these steps to its peak.
#   cdem calibrate configs/calibration/blind-1000.yaml --target E_M=... --target nu_M=...
#     --target peak_stress=...                    (outputs in runs/blind-1000-calibration)
name: blind-1000
seed: 1
packing:     {n_particles: 1000, shape: pentagon, size_range: [0.5, 1.5], phi_basis: disc,
              orientation: same, phi: 0.84, aspect_ratio: 1.2, wall_speed: 5.0e-3,
              press_layer: 1.0, final_mix_travel: 75.0}
cohesion:    {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, R_over_r: 1.0, z: 6.0,
              section: diameter, displacement: paper, damping_ratio: 1.0}
contact:     {mu_pp: 0.3, mu_pw: 0.5}
solver:      {dt: 0.1, theta: 0.5, tol: 1.666e-4, max_iter: 200}
compression: {velocity: 1.0e-4, eps_max: 0.01, stop_fraction: 0.3,
              record_every: 50, snapshot_every: 100000, checkpoint_every: 20000,
              max_steps: 200000}
