# The paper's study of the coordination number at phi = 0.84: E_M falls linearly with z.
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, about 40 min a
# run here at the paper's V_c); runs sharing a packing reuse one sample. For a reduced
# study add e.g. `packing.n_particles: [1000]` to the grid.
#   cdem sweep configs/paper/coordination.yml [--workers N | --scheduler ADDRESS]
name: paper-coordination
base: benchmark.yaml
grid:
  cohesion.z: [6.0, 5.0, 4.0, 3.0]
replicates: 1
