# The strength study at phi 0.84: peak stress and strain scale with sigma_r, E_M unchanged,
# secondary peaks vanish at 2e-4 (run past the peak).
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, V_c = 2e-5,
# dt = 0.1; 5-15 minutes a run on one thread here); runs sharing a packing reuse one
# sample. docs/paper-reproduction.md reads the results (scripts/paper_reproduction.py).
#   cdem sweep configs/paper/strength.yml -o runs/paper/strength [--workers N | --scheduler ADDRESS]
name: paper-strength
base: benchmark.yaml
grid:
  cohesion.sigma_r: [2.0e-4, 5.0e-4, 1.0e-3, 2.0e-3, 5.0e-3]
  compression.eps_max: [0.008]
  compression.stop_fraction: [0.0]
replicates: 1
