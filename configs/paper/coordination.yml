# The coordination study at phi 0.84: E_M linear in z, secondary peaks fall with z, cracks
# diffuse at small z: run to the paper's final strain 0.009.
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, V_c = 2e-5,
# dt = 0.1; 5-15 minutes a run on one thread here); runs sharing a packing reuse one
# sample. docs/paper-reproduction.md reads the results (scripts/paper_reproduction.py).
#   cdem sweep configs/paper/coordination.yml -o runs/paper/coordination [--workers N | --scheduler ADDRESS]
name: paper-coordination
base: benchmark.yaml
grid:
  cohesion.z: [6.0, 5.0, 4.0, 3.0]
  compression.eps_max: [0.009]
  compression.stop_fraction: [0.0]
replicates: 1
