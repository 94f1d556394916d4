# Stable-treatment variant: the bonds' damping explicit (cohesion.damping_treatment)
# against the automatic choice (implicit at dt = 0.1, beyond the explicit limit), and the
# explicit treatment at a step below its limit.
#   cdem sweep configs/accuracy/damping.yml -o runs/accuracy/damping
name: accuracy-damping
base: base.yaml
grid:
  cohesion.damping_treatment: [explicit, implicit]
  solver.dt: [0.1, 0.01]
replicates: 1
