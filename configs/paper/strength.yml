# The paper's study of the paste strength: peak stress and strain scale with sigma_r, slope unchanged.
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, about 40 min a
# run here at the paper's V_c); runs sharing a packing reuse one sample. For a reduced
# study add e.g. `packing.n_particles: [1000]` to the grid.
#   cdem sweep configs/paper/strength.yml [--workers N | --scheduler ADDRESS]
name: paper-strength
base: benchmark.yaml
grid:
  cohesion.sigma_r: [2.0e-4, 5.0e-4, 1.0e-3, 2.0e-3, 5.0e-3]
replicates: 1
