# The two readings of phi and the two paste sections on the benchmark (docs/packing.md).
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, V_c = 2e-5,
# dt = 0.1; 5-15 minutes a run on one thread here); runs sharing a packing reuse one
# sample. docs/paper-reproduction.md reads the results (scripts/paper_reproduction.py).
#   cdem sweep configs/paper/readings.yml -o runs/paper/readings [--workers N | --scheduler ADDRESS]
name: paper-readings
base: benchmark.yaml
grid:
  packing.phi_basis: [disc, grain]
  cohesion.section: [radius, voronoi]
replicates: 1
