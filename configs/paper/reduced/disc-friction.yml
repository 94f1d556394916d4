# Reduced study on the disc basis of phi (packing.phi_basis: disc, docs/packing.md):
# the grains' phi is 0.757 x the listed value. docs/paper-reproduction.md uses it.
#   cdem sweep configs/paper/reduced/disc-friction.yml -o runs/reduced/disc-friction
name: reduced-disc-friction
base: ../../demo.yaml
grid:
  packing.phi: [0.60, 0.70, 0.84]
  packing.phi_basis: [disc]
  contact.mu_pp: [0.0, 0.3, 0.7]
replicates: 1
