# Speed against error, solver tolerance: tol from 1e-2 down to 1e-7 at dt = 0.1.
#   cdem sweep configs/accuracy/tol.yml -o runs/accuracy/tol
#   cdem plot runs/accuracy/tol --kind work-precision --y E_M
name: accuracy-tol
base: base.yaml
grid:
  solver.tol: [1.0e-2, 1.0e-3, 1.0e-4, 1.0e-5, 1.0e-6, 1.0e-7]
replicates: 1
