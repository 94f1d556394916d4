# Issue 24: where the rotation resistance R/r acts. E_M at R/r 0 and 2 under the paper's
# law as the share of contacts grows: the default sample (disc basis 0.84, grains 0.636)
# and denser ones on the grain basis (0.70, 0.78, 0.82: grains closer, more of them
# touching), with and without friction. 1000 grains, stopped after the peak (E_M is what
# this reads). docs/model-choices.md section 1 reads the table made from it.
#   cdem sweep configs/paper/rotation-contacts.yml -o runs/paper/rotation-contacts --workers 1
name: paper-rotation-contacts
base: benchmark.yaml
grid:
  packing.n_particles: [1000]
  packing.phi_basis, packing.phi:
    - [disc, 0.84]
    - [grain, 0.70]
    - [grain, 0.78]
    - [grain, 0.82]
  contact.mu_pp: [0.0, 0.3]
  cohesion.R_over_r: [0.0, 2.0]
  compression.eps_max: [0.006]
  compression.stop_fraction: [0.3]
replicates: 1
