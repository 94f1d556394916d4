# The paper's benchmark material (configs/paper/benchmark.yaml: 5000 pentagons, phi 0.84,
# the full network, R/r = 1, the paper's law, dt 0.1, V_c 2e-5) in physical units, the
# start of a calibration to Lac du Bonnet granite (acceptance 4 of docs/calibration.md):
#   E = 69 +- 5.8 GPa, nu = 0.26 +- 0.04, uniaxial compressive strength 200 +- 22 MPa,
# the laboratory values D. O. Potyondy and P. A. Cundall calibrate their bonded-particle
# model to ("A bonded-particle model for rock", Int. J. Rock Mech. Min. Sci. 41 (2004)
# 1329-1364, their table of the granite's macroproperties).
#   cdem calibrate configs/calibration/granite.yaml --target E_M=69GPa --target nu_M=0.26
#     --target peak_stress=200MPa                 (outputs in runs/granite-calibration)
# units: stresses in MPa; cohesion.E = 60 GPa is the start (the benchmark's E_M / E of
# about 1.1 gives about 66 GPa), sigma_r = 300 MPa the benchmark's sigma_r / E = 5e-3.
# grain_size_mm and density_kg_m3 only set the sizes and times the report gives in mm and
# seconds (a medium- to coarse-grained granite of 2650 kg/m^3: assumed, not measured).
# The 2D sample is a slab one grain diameter thick in plane stress (cdem/units.py).
name: granite
seed: 1
units:       {stress: MPa, grain_size_mm: 2.0, density_kg_m3: 2650.0}
packing:     {n_particles: 5000, shape: pentagon, size_range: [0.5, 1.5], phi_basis: disc,
              orientation: same, phi: 0.84, aspect_ratio: 1.2, wall_speed: 5.0e-3,
              press_layer: 1.0, final_mix_travel: 75.0}
cohesion:    {E: 60000.0, nu: 0.25, sigma_r: 300.0, R_over_r: 1.0, z: 6.0,
              section: diameter, displacement: paper, damping_ratio: 1.0}
contact:     {mu_pp: 0.3, mu_pw: 0.5}
solver:      {dt: 0.1, theta: 0.5, tol: 1.666e-4, max_iter: 200}
compression: {velocity: 2.0e-5, eps_max: 0.01, stop_fraction: 0.3,
              record_every: 100, snapshot_every: 5000, checkpoint_every: 20000,
              max_steps: 1000000}
