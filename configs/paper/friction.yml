# The paper's study of the interparticle friction at three solid fractions: small effect on E_M, nu_M 0.15-0.2.
# Each run is the benchmark compression (benchmark.yaml: 5000 pentagons, about 40 min a
# run here at the paper's V_c); runs sharing a packing reuse one sample. For a reduced
# study add e.g. `packing.n_particles: [1000]` to the grid.
#   cdem sweep configs/paper/friction.yml [--workers N | --scheduler ADDRESS]
name: paper-friction
base: benchmark.yaml
grid:
  contact.mu_pp: [0.0, 0.1, 0.3, 0.5, 0.7]
  packing.phi: [0.60, 0.70, 0.84]
replicates: 1
