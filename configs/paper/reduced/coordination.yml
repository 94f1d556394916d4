# Reduced version of ../coordination.yml: the demo's 500 grains and 5x faster platen
# (../../demo.yaml), about 40 s a run here; docs/paper-reproduction.md uses it.
#   cdem sweep configs/paper/reduced/coordination.yml
name: reduced-coordination
base: ../../demo.yaml
grid:
  cohesion.z: [6.0, 5.0, 4.0, 3.0]
replicates: 1
