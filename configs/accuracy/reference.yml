# The reference of the speed-against-error study: the smallest dt with the tightest tol.
#   cdem sweep configs/accuracy/reference.yml -o runs/accuracy/reference
name: accuracy-reference
base: base.yaml
grid:
  solver.dt: [0.0125]
  solver.tol: [1.0e-7]
replicates: 1
