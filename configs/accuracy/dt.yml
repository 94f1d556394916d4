# Speed against error, time step: the 1000-grain benchmark (scripts/accuracy.py has the
# same runs with a hand-stopped reference) with dt from 0.4 down to 0.0125 at tol 1e-4
# The reference is the smallest dt.
#   cdem sweep configs/accuracy/dt.yml
#   cdem plot runs/accuracy-dt --kind work-precision --y E_M
name: accuracy-dt
base:
  name: accuracy
  seed: 1
  packing: {n_particles: 1000, phi: 0.84}
  cohesion: {sigma_r: 5.0e-3, sigma_r_t: 2.0e-3, z: 6.0}
  contact: {mu_pp: 0.3, mu_pw: 0.5}
  solver: {tol: 1.0e-4}
  compression: {velocity: 1.0e-4, eps_max: 0.004, record_every: 100, snapshot_every: 100000,
                checkpoint_every: 20000, max_steps: 700000}
grid:
  solver.dt: [0.4, 0.2, 0.1, 0.05, 0.025, 0.0125]
replicates: 1
