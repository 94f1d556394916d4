# Speed against error, solver tolerance: the 1000-grain benchmark (scripts/accuracy.py has
# the same runs) at dt = 0.1 with tol from 1e-2 down to 1e-7, the reference the tightest.
#   cdem sweep configs/accuracy/tol.yml
#   cdem plot runs/accuracy-tol --kind work-precision --y E_M
name: accuracy-tol
base:
  name: accuracy
  seed: 1
  packing: {n_particles: 1000, phi: 0.84}
  cohesion: {sigma_r: 5.0e-3, sigma_r_t: 2.0e-3, z: 6.0}
  contact: {mu_pp: 0.3, mu_pw: 0.5}
  solver: {dt: 0.1}
  compression: {velocity: 1.0e-4, eps_max: 0.004, record_every: 100, snapshot_every: 100000,
                checkpoint_every: 20000, max_steps: 700000}
grid:
  solver.tol: [1.0e-2, 1.0e-3, 1.0e-4, 1.0e-5, 1.0e-6, 1.0e-7]
replicates: 1
