# Lac du Bonnet granite (configs/calibration/granite.yaml: E = 69 GPa, nu = 0.26, UCS
# 200 MPa) on irregular grains: random convex octagons of elongation 2 (random
# orientations) at grain phi 0.75, the shape study's grains whose nu_M is about 0.26 at
# the reference paste (docs/shapes.md, elongation); the pentagons of granite.yaml reach
# nu_M 0.14-0.174 only (docs/calibration.md). Otherwise granite.yaml's material, network
# and loading.
#   cdem calibrate configs/calibration/granite-convex.yaml --target E_M=69GPa
#     --target nu_M=0.26 --target peak_stress=200MPa
# units: stresses in MPa; cohesion.E = 35 GPa is the start (E_M / E about 1.98 for these
# grains), sigma_r = 190 MPa (their peak / E about 5.3e-3 at sigma_r / E = 5e-3).
name: granite-convex
seed: 1
units:       {stress: MPa, grain_size_mm: 2.0, density_kg_m3: 2650.0}
packing:     {n_particles: 5000, shape: random_convex, n_vertices: 8, elongation: 2.0,
              orientation: random, size_range: [0.5, 1.5], phi_basis: grain, phi: 0.75,
              aspect_ratio: 1.2, wall_speed: 5.0e-3, press_layer: 1.0,
              final_mix_travel: 75.0}
cohesion:    {E: 35000.0, nu: 0.25, sigma_r: 190.0, R_over_r: 1.0, z: 6.0,
              section: diameter, displacement: paper, damping_ratio: 1.0}
contact:     {mu_pp: 0.3, mu_pw: 0.5}
solver:      {dt: 0.1, theta: 0.5, tol: 1.666e-4, max_iter: 200}
compression: {velocity: 2.0e-5, eps_max: 0.01, stop_fraction: 0.3,
              record_every: 100, snapshot_every: 5000, checkpoint_every: 20000,
              max_steps: 1000000}
