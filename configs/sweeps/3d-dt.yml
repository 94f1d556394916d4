# The time step's error in 3D: 2000 bonded spheres (the 3d-directions base case: phi 0.56,
# H/W 2, the benchmark's paste, the paper's displacement form, the platen at 2e-4 d/t0,
# its speed rising over 60 t0: about the platen ringing's period on these samples, 51 t0
# measured, docs/model.md)
# compressed at dt 0.025 to 0.4 on the same two packings (packing.dt fixed at 0.1, so that
# every dt of a seed shares its packing). E_M, the peak and its strain against dt 0.025,
# per packing: the error a coarser step costs, and the step the YADE comparison may take.
#   cdem sweep configs/sweeps/3d-dt.yml -o runs/3d-dt --workers 2
#   python scripts/study_3d_dt.py --results runs/3d-dt/results.csv
name: 3d-dt
base:
  name: 3d-dt
  dimension: 3
  seed: 0
  solver: {dt: 0.1, tol: 1.0e-4, max_iter: 200}
  contact: {mu_pp: 0.3, mu_pw: 0.5}
  packing: {n_particles: 2000, shape: sphere, phi: 0.56, aspect_ratio: 2.0, dt: 0.1}
  cohesion: {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, section: diameter, displacement: paper}
  compression: {velocity: 2.0e-4, ramp_time: 60.0, eps_max: 0.02, stop_fraction: 0.3,
                record_every: 100, snapshot_every: 1000000, checkpoint_every: 1000000}
# A row every 10 t0 at every dt (record_every linked to dt), so that the peak is sampled
# alike and the differences are the step's.
grid:
  solver.dt, compression.record_every:
    - [0.025, 400]
    - [0.05, 200]
    - [0.1, 100]
    - [0.2, 50]
    - [0.4, 25]
replicates: 2
