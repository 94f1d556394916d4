# Reduced version of ../strength.yml: the demo's 500 grains and 5x faster platen
# (../../demo.yaml), about 40 s a run here; docs/paper-reproduction.md uses it.
#   cdem sweep configs/paper/reduced/strength.yml
name: reduced-strength
base: ../../demo.yaml
grid:
  cohesion.sigma_r: [2.0e-4, 5.0e-4, 1.0e-3, 2.0e-3, 5.0e-3]
replicates: 1
