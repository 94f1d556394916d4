# A bonded 3D sample of dodecahedra under uniaxial compression (docs/model.md section
# 11.2): 500 regular dodecahedra (each inscribed in a sphere of the size distribution,
# in a random orientation) at phi 0.56 in a square prism of H/W 2, the 2D benchmark's
# paste (E 1, nu 0.25, sigma_r 5e-3, the diameter section, z left full), a platen ten
# times the 2D benchmark's speed. cdem compress configs/3d/dodecahedra.yaml
name: dodecahedra3d
dimension: 3
seed: 0
solver: {dt: 0.1, tol: 1.0e-4, max_iter: 200}
contact: {mu_pp: 0.3, mu_pw: 0.5}
packing: {n_particles: 500, shape: dodecahedron, phi: 0.56, aspect_ratio: 2.0}
cohesion: {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, section: diameter}
compression: {velocity: 2.0e-4, eps_max: 0.02, stop_fraction: 0.3, record_every: 100}
