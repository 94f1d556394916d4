# Reduced version of ../friction.yml: the demo's 500 grains and 5x faster platen
# (../../demo.yaml), about 40 s a run here; docs/paper-reproduction.md uses it.
#   cdem sweep configs/paper/reduced/friction.yml
name: reduced-friction
base: ../../demo.yaml
grid:
  contact.mu_pp: [0.0, 0.1, 0.3, 0.5, 0.7]
  packing.phi: [0.60, 0.70, 0.84]
replicates: 1
