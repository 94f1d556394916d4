# configs/paper/reduced/coordination.yml at 1000 grains: the second size of the trend
# (docs/paper-reproduction.md).
#   cdem sweep configs/paper/reduced1000/coordination.yml -o runs/reduced1000/coordination
name: reduced1000-coordination
base: ../../demo.yaml
grid:
  packing.n_particles: [1000]
  cohesion.z: [6.0, 5.0, 4.0, 3.0]
replicates: 1
