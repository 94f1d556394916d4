# configs/paper/reduced/strength.yml at 1000 grains: the second size of the trend
# (docs/paper-reproduction.md).
#   cdem sweep configs/paper/reduced1000/strength.yml -o runs/reduced1000/strength
name: reduced1000-strength
base: ../../demo.yaml
grid:
  packing.n_particles: [1000]
  cohesion.sigma_r: [2.0e-4, 5.0e-4, 1.0e-3, 2.0e-3, 5.0e-3]
replicates: 1
