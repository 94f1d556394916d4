# Issue 24 (the paper's model as written): every run is the benchmark compression
# (benchmark.yaml: 5000 pentagons, the paper's law, V_c = 2e-5, dt = 0.1), to strain 0.006
# (1.4 x the peak strain: the drop and the secondary peaks) unless the grid says otherwise;
# runs sharing a packing reuse one sample, and a study sharing points with another takes
# them over (cdem sweep --reuse). docs/paper-reproduction.md is built from the tables that
# scripts/paper_reproduction.py --collect makes of these sweeps (its docstring has the
# commands).
# Friction mu_pp 0, 0.3 and 0.7 at phi 0.6, 0.7 and 0.84 (disc basis) on three packings
# each: the paper finds E_M changed by < 4 %, more at higher phi; nu_M 0.145-0.2, higher at
# higher phi and at smaller mu, saturating above mu 0.3; at 0.84 mu 0 falls to near zero
# after the peak, mu 0.3 shows secondary peaks.
# Runs at phi 0.6 and 0.7, and mu 0.7 at 0.84, stop after the peak (stop_fraction 0.3):
# E_M and nu_M are what they give; mu 0 and 0.3 at 0.84 run to 0.006 (the post-peak of the
# paper's Fig. 7). The grid lists the points by priority; `cdem sweep` runs them in its own
# order (grouped by packing). On 2026-12-24 they ran one point at a time, by priority, as
# one-point sweeps into the same directory (the same run ids); 17 of the 24 finished that
# day, the other 7 the next session (all 24, from the same commit). mu 0.7 at phi 0.6 (the
# last line) was added on 2026-12-24 (three runs, from the same commit 4a84c7d).
#   cdem sweep configs/paper/friction.yml -o runs/paper/friction --workers 1 \
#       --reuse runs/paper/benchmark-seeds
name: paper-friction
base: benchmark.yaml
grid:
  packing.phi, contact.mu_pp, compression.stop_fraction:
    - [0.84, 0.3, 0.0]
    - [0.60, 0.0, 0.3]
    - [0.60, 0.3, 0.3]
    - [0.70, 0.0, 0.3]
    - [0.70, 0.3, 0.3]
    - [0.84, 0.7, 0.3]
    - [0.70, 0.7, 0.3]
    - [0.84, 0.0, 0.0]
    - [0.60, 0.7, 0.3]
  seed: [0, 1, 2]
  compression.eps_max: [0.006]
replicates: 1
