# Solver variant: the watch list (solver.watch_distance, default 1e-4 d) off and wider,
# at dt = 0.1 and tol = 1e-4.
#   cdem sweep configs/accuracy/watch.yml -o runs/accuracy/watch
name: accuracy-watch
base: base.yaml
grid:
  solver.watch_distance: [null, 1.0e-3]
replicates: 1
