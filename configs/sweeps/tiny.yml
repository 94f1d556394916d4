# A sweep that finishes in under a minute on a 2-core laptop: 2 x 2 grid x 2 seeds of a
# 40-grain compression run past its peak (the base spec is inline). Every run reaches
# its peak and breaks bonds (R^2 of E_M > 0.99), and stops once the stress falls to 30 %
# of the peak or at strain 0.015.
#   cdem sweep configs/sweeps/tiny.yml          (outputs in runs/tiny: results.csv, runs/<id>/)
#   cdem plot runs/tiny --kind sweep --x cohesion.sigma_r --y peak_stress --hue contact.mu_pp
# Sweep files are .yml here so that tests/regression/test_configs.py (configs/**/*.yaml
# are experiment specs) does not take them for experiments.
name: tiny
base:
  name: tiny
  seed: 1
  packing: {n_particles: 40, phi: 0.75}
  cohesion: {}
  compression: {velocity: 2.5e-4, eps_max: 0.015, stop_fraction: 0.3, max_steps: 20000,
                record_every: 20, snapshot_every: 500, checkpoint_every: 2000}
grid:
  cohesion.sigma_r: [5.0e-3, 1.0e-2]
  contact.mu_pp: [0.1, 0.3]
replicates: 2
