# configs/paper/reduced/phi.yml at 1000 grains: the second size of the trend
# (docs/paper-reproduction.md).
#   cdem sweep configs/paper/reduced1000/phi.yml -o runs/reduced1000/phi
name: reduced1000-phi
base: ../../demo.yaml
grid:
  packing.n_particles: [1000]
  packing.phi: [0.60, 0.65, 0.70, 0.75, 0.80, 0.84]
replicates: 1
