# Issue 27, acceptance 4: the phi, z and R/r directions of the 2D studies in 3D, on
# 2000 bonded spheres (two packings each). One axis of linked cases, so that the cases at
# phi 0.56 share their packings: phi 0.545-0.62 at the full network and R/r 1 (the deposit at
# deposit_mu 0.3 is at 0.537: looser targets are refused); z 6, 8, 10
# at phi 0.56 (the full network is the phi-0.56 case); R/r 0, 0.5, 2 at phi 0.56.
#   cdem sweep configs/sweeps/3d-directions.yml -o runs/3d-directions --workers 2
#   python scripts/study_3d_directions.py --results runs/3d-directions/results.csv
# (copies the table into docs/data/study3d-directions/ and writes
# docs/study-3d-directions.md; without --results, the report from the committed table).
name: 3d-directions
base:
  name: 3d-directions
  dimension: 3
  seed: 0
  solver: {dt: 0.1, tol: 1.0e-4, max_iter: 200}
  contact: {mu_pp: 0.3, mu_pw: 0.5}
  packing: {n_particles: 2000, shape: sphere, phi: 0.56, aspect_ratio: 2.0}
  cohesion: {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, section: diameter, displacement: paper}
  compression: {velocity: 2.0e-4, eps_max: 0.02, stop_fraction: 0.3, record_every: 100,
                snapshot_every: 100000, checkpoint_every: 100000}
grid:
  packing.phi, cohesion.z, cohesion.R_over_r:
    - [0.545, null, 1.0]
    - [0.56, null, 1.0]
    - [0.58, null, 1.0]
    - [0.60, null, 1.0]
    - [0.62, null, 1.0]
    - [0.56, 6.0, 1.0]
    - [0.56, 8.0, 1.0]
    - [0.56, 10.0, 1.0]
    - [0.56, null, 0.0]
    - [0.56, null, 0.5]
    - [0.56, null, 2.0]
replicates: 2
