# Reduced version of ../rotation.yml: the demo's 500 grains and 5x faster platen
# (../../demo.yaml), about 40 s a run here; docs/paper-reproduction.md uses it.
#   cdem sweep configs/paper/reduced/rotation.yml
name: reduced-rotation
base: ../../demo.yaml
grid:
  cohesion.R_over_r: [0.0, 0.5, 1.0, 1.5, 2.0]
replicates: 1
