# Reduced version of ../phi.yml: the demo's 500 grains and 5x faster platen
# (../../demo.yaml), about 40 s a run here; docs/paper-reproduction.md uses it.
#   cdem sweep configs/paper/reduced/phi.yml
name: reduced-phi
base: ../../demo.yaml
grid:
  packing.phi: [0.60, 0.65, 0.70, 0.75, 0.80, 0.84]
replicates: 1
