# Issue 24 (the fracture pattern): is the benchmark's crack across the loading axis a band
# of collapsing pores? The benchmark's main crack compacts (its grain-centre triangles lose
# 3-4 % of their area after the peak, the whole interior 0.1-0.15 %), where a shear
# band in a dense material dilates. The same compression on samples packed to a grain
# area fraction of 0.82 (`phi_basis: grain`; the benchmark's disc reading gives grains
# 0.636): less pore space to collapse. Three packings (seeds 0-2), to strain 0.006 as
# benchmark-seeds. An experiment on the cause, not the paper's model: benchmark.yaml
# keeps the disc reading (docs/packing.md gives why). Measured (3 runs from 4a84c7d): the
# band dilates (+15 to +64 %) and the cracks still run 6-17 degrees from the horizontal
# (docs/model-choices.md section 5).
#   cdem sweep configs/paper/benchmark-dense.yml -o runs/paper/benchmark-dense --workers 2
name: paper-benchmark-dense
base: benchmark.yaml
grid:
  seed: [0, 1, 2]
  packing.phi_basis: [grain]
  packing.phi: [0.82]
  compression.eps_max: [0.006]
  compression.stop_fraction: [0.0]
replicates: 1
