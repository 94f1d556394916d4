# The friction study at phi 0.6, 0.7, 0.84: E_M changes by < 4 %, nu_M 0.145-0.2; at 0.84
# mu 0 falls to near zero after the peak, mu 0.3 shows secondary peaks (run past them).
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, V_c = 2e-5,
# dt = 0.1; 5-15 minutes a run on one thread here); runs sharing a packing reuse one
# sample. docs/paper-reproduction.md reads the results (scripts/paper_reproduction.py).
#   cdem sweep configs/paper/friction.yml -o runs/paper/friction [--workers N | --scheduler ADDRESS]
name: paper-friction
base: benchmark.yaml
grid:
  packing.phi: [0.60, 0.70, 0.84]
  contact.mu_pp: [0.0, 0.1, 0.3, 0.5, 0.7]
  compression.eps_max: [0.008]
  compression.stop_fraction: [0.0]
replicates: 1
