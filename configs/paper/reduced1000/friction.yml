# configs/paper/reduced/friction.yml at 1000 grains: the second size of the trend
# (docs/paper-reproduction.md).
#   cdem sweep configs/paper/reduced1000/friction.yml -o runs/reduced1000/friction
name: reduced1000-friction
base: ../../demo.yaml
grid:
  packing.n_particles: [1000]
  contact.mu_pp: [0.0, 0.1, 0.3, 0.5, 0.7]
  packing.phi: [0.60, 0.70, 0.84]
replicates: 1
