# Speed against error, time step: dt from 0.4 down to 0.0125 at tol 1e-4
# (the reference, configs/accuracy/reference.yml, adds tol 1e-7 at the smallest dt).
#   cdem sweep configs/accuracy/dt.yml -o runs/accuracy/dt
#   cdem plot runs/accuracy/dt --kind work-precision --y E_M
name: accuracy-dt
base: base.yaml
grid:
  solver.dt: [0.4, 0.2, 0.1, 0.05, 0.025, 0.0125]
replicates: 1
