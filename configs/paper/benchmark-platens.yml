# Issue 24 (the fracture pattern): do the platens' friction turn the crack across the load?
# The benchmark (benchmark.yaml: mu_pw 0.5) on its three packings (seeds 0-2 of
# benchmark-seeds, the same samples) with frictionless platens (mu_pw 0): the platens
# can no longer hold the sample's ends from spreading, which a cone from each platen needs
# and a crack across the load may feed on. To strain 0.006 as benchmark-seeds. An
# experiment on the cause, not the paper's model: mu_pw stays 0.5 in benchmark.yaml.
#   cdem sweep configs/paper/benchmark-platens.yml -o runs/paper/benchmark-platens \
#       --workers 2 --reuse runs/paper/benchmark-seeds
name: paper-benchmark-platens
base: benchmark.yaml
grid:
  seed: [0, 1, 2]
  contact.mu_pw: [0.0]
  compression.eps_max: [0.006]
  compression.stop_fraction: [0.0]
replicates: 1
