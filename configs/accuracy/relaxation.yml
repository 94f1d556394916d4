# Solver variant: under- and over-relaxed Gauss-Seidel (solver.relaxation, 1 = plain)
# at the benchmark's dt = 0.1 and tol = 1e-4.
#   cdem sweep configs/accuracy/relaxation.yml -o runs/accuracy/relaxation
name: accuracy-relaxation
base: base.yaml
grid:
  solver.relaxation: [0.8, 1.2, 1.4]
replicates: 1
