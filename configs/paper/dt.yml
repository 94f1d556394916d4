# The benchmark's time step against a dt = 0.0125 reference (issue 18, solver.dt: auto):
# E_M and the peak stress at dt 0.05 to 0.8, one sample (packed at dt 0.1).
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, V_c = 2e-5);
# the reference takes 1.5 million steps. scripts/accuracy.py --paper reads the results.
#   cdem sweep configs/paper/dt.yml -o runs/paper/dt [--workers N | --scheduler ADDRESS]
name: paper-dt
base: benchmark.yaml
grid:
  packing.dt: [0.1]
  solver.dt: [0.0125, 0.05, 0.1, 0.2, 0.4, 0.8]
  compression.max_steps: [2000000]
replicates: 1
