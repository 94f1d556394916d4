# Reduced study on the disc basis of phi (packing.phi_basis: disc, docs/packing.md):
# the grains' phi is 0.757 x the listed value. docs/paper-reproduction.md uses it.
#   cdem sweep configs/paper/reduced/disc-phi.yml -o runs/reduced/disc-phi
name: reduced-disc-phi
base: ../../demo.yaml
grid:
  packing.phi: [0.60, 0.70, 0.80, 0.84]
  packing.phi_basis: [disc]
replicates: 1
