# The paper's study of the rotation resistance R/r at phi = 0.84: E_M grows, levelling off above 1.
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, about 40 min a
# run here at the paper's V_c); runs sharing a packing reuse one sample. For a reduced
# study add e.g. `packing.n_particles: [1000]` to the grid.
#   cdem sweep configs/paper/rotation.yml [--workers N | --scheduler ADDRESS]
name: paper-rotation
base: benchmark.yaml
grid:
  cohesion.R_over_r: [0.0, 0.5, 1.0, 1.5, 2.0]
replicates: 1
