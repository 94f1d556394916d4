# Paste strength and interparticle friction on the demo compression (configs/demo.yaml,
# about a minute a run): 3 x 2 grid x 2 seeds = 12 runs, 4 packed samples (the seed and
# mu_pp, which the deposit uses, make a packing; sigma_r does not).
#   cdem sweep configs/sweeps/demo-strength.yml [--workers N | --scheduler ADDRESS]
#   cdem plot runs/demo-strength --kind sweep --x cohesion.sigma_r --y peak_stress --hue contact.mu_pp
name: demo-strength
base: ../demo.yaml
grid:
  cohesion.sigma_r: [2.5e-3, 5.0e-3, 1.0e-2]
  contact.mu_pp: [0.0, 0.3]
replicates: 2
