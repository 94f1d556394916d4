# The rotation-resistance study at phi 0.84: E_M grows with R/r by about 20 %, levelling
# off above 1.
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, V_c = 2e-5,
# dt = 0.1; 5-15 minutes a run on one thread here); runs sharing a packing reuse one
# sample. docs/paper-reproduction.md reads the results (scripts/paper_reproduction.py).
#   cdem sweep configs/paper/rotation.yml -o runs/paper/rotation [--workers N | --scheduler ADDRESS]
name: paper-rotation
base: benchmark.yaml
# section: diameter (S = 2 min(r_i, r_j) / n_pts) keeps the paste's section as R moves, so
# R/r changes only the resistance to rotation, and R/r = 0 has paste ("no resistance to
# rotation"). section: radius (S = 2 R / n_pts) is the same at R/r = 1 but has no paste at
# R/r = 0. See docs/packing.md and docs/paper-reproduction.md, rotation.
grid:
  cohesion.R_over_r: [0.0, 0.5, 1.0, 1.5, 2.0]
replicates: 1
