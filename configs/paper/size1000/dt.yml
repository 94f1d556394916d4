# The time step against a dt = 0.0125 reference at 1000 grains (issue 18, solver.dt: auto):
# E_M and the peak stress at dt 0.025 to 0.8 on one sample (packed at dt 0.1), to strain
# 0.006; scripts/auto_calibration.py reads it and gives AUTO_CALIBRATION. The sweep of
# first-pass/size1000-dt.yml (removed in 4a84c7d, which docs/auto-calibration.md was made
# from at c7948d4, under the objective law and the 3 d press) on the current defaults
# (benchmark.yaml: the paper's law, the 1 d press); not run yet at these defaults.
#   cdem sweep configs/paper/size1000/dt.yml -o runs/size1000/dt
name: size1000-dt
base: ../benchmark.yaml
grid:
  packing.n_particles: [1000]
  packing.dt: [0.1]
  solver.dt: [0.0125, 0.025, 0.05, 0.1, 0.2, 0.4, 0.8]
  compression.eps_max: [0.006]
  compression.max_steps: [2000000]
replicates: 1
