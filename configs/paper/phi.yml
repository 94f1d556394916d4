# The paper's study of the solid fraction (SPEC section 10): E_M grows with phi.
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, about 40 min a
# run here at the paper's V_c); runs sharing a packing reuse one sample. For a reduced
# study add e.g. `packing.n_particles: [1000]` to the grid.
#   cdem sweep configs/paper/phi.yml [--workers N | --scheduler ADDRESS]
name: paper-phi
base: benchmark.yaml
grid:
  packing.phi: [0.60, 0.65, 0.70, 0.75, 0.80, 0.84]
replicates: 1
