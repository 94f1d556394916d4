# A sweep that finishes in about half a minute on a 2-core laptop: 2 x 2 grid x 2 seeds
# of a 40-grain, 200-step compression (the base spec is inline).
#   cdem sweep configs/sweeps/tiny.yml          (outputs in runs/tiny: results.csv, runs/<id>/)
#   cdem plot runs/tiny --kind sweep --x cohesion.sigma_r --y E_M --hue contact.mu_pp
# Sweep files are .yml here so that tests/regression/test_configs.py (configs/**/*.yaml
# are experiment specs) does not take them for experiments.
name: tiny
base:
  name: tiny
  seed: 1
  packing: {n_particles: 40, phi: 0.75}
  cohesion: {}
  compression: {velocity: 2.5e-4, max_steps: 200, record_every: 20, snapshot_every: 100,
                checkpoint_every: 100}
grid:
  cohesion.sigma_r: [5.0e-3, 1.0e-2]
  contact.mu_pp: [0.1, 0.3]
replicates: 2
