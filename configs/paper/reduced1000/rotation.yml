# configs/paper/reduced/rotation.yml at 1000 grains: the second size of the trend
# (docs/paper-reproduction.md).
#   cdem sweep configs/paper/reduced1000/rotation.yml -o runs/reduced1000/rotation
name: reduced1000-rotation
base: ../../demo.yaml
grid:
  packing.n_particles: [1000]
  cohesion.R_over_r: [0.0, 0.5, 1.0, 1.5, 2.0]
replicates: 1
