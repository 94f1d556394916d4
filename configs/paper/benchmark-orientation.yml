# Issue 24 (the fracture pattern): do the grains' common orientation set the crack's
# direction? The paper deposits its pentagons "with the same arbitrary orientation"; the
# benchmark's is pi/2 (a vertex up, a flat face down: every grain has horizontal faces).
# The benchmark with random orientations (packing.orientation: random) on seeds 0-2: new
# packings (the orientation changes the deposit), to strain 0.006 as benchmark-seeds. An
# experiment on the cause, not the paper's model: benchmark.yaml keeps orientation same.
#   cdem sweep configs/paper/benchmark-orientation.yml -o runs/paper/benchmark-orientation \
#       --workers 2
name: paper-benchmark-orientation
base: benchmark.yaml
grid:
  seed: [0, 1, 2]
  packing.orientation: [random]
  compression.eps_max: [0.006]
  compression.stop_fraction: [0.0]
replicates: 1
