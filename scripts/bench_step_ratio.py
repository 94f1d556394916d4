"""The whole step against the bare cohesion pass, timed in the same run (issue 29, point 2).

For each sample and thread count (``CDEM_THREADS``, each in a child process of its own):
build the benchmark's compression scene on the sample (``configs/paper/benchmark.yaml``,
the platen at V_c), step ``--warmup`` steps of loading, then alternate ``--rounds`` times

- ``--steps`` whole steps through ``Scene.step`` (predict, cohesion, detection, contact
  solve, update: what a compression runs), and
- ``--steps`` calls of the scene's own cohesion pass alone on the state reached
  (``cohesion_step``'s variant for the scene's threads and law, called in a compiled
  loop: the bodies' packing, the interactions' forces and breakage test, the sum per
  body). Repeated at the same positions it computes the same forces and breaks nothing
  new, so it leaves the run's state as it was.

Printed, per sample and thread count: the median over the rounds of each (ms a step,
ms a pass) and the median of the per-round ratio step / pass. Issue 29's target: the
ratio at most 1.5 on the 2000- and 5000-grain benchmark samples.

    python scripts/bench_step_ratio.py --sample S2000 --sample S5000 [--threads 1 2]
        [--warmup 1000] [--steps 200] [--rounds 5] [-o docs/bench_step_ratio.md]

Timings mean something only on an otherwise idle machine (two cores): say what else ran
(``--note``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "paper" / "benchmark.yaml"

CHILD = r"""
import json, sys, time
import numpy as np
from numba import njit
from cdem.engine import layout as L
from cdem.engine.laws.cohesion import COHESION_STEPS, MODE_OBJECTIVE
from cdem.io.sample import read_sample
from cdem.prep.sample import scene_from_sample
from cdem.spec import load_spec

config, sample_path = sys.argv[1], sys.argv[2]
warmup, steps, rounds = map(int, sys.argv[3:6])
spec = load_spec(config)
sample = read_sample(sample_path)
scene, bottom, top = scene_from_sample(sample, spec)
scene.set_velocity(top, (0.0, -spec.compression.velocity))
e = scene.engine
scene.step(max(warmup, 1))  # sets iparams[I_THREADS] from the thread's count
threaded = bool(e.iparams[L.I_THREADS] > 1)
objective = bool(e.iparams[L.I_BOND_MODE] == MODE_OBJECTIVE)
pass_ = COHESION_STEPS[threaded, objective]

@njit
def passes(n, bonds, invm, fp, ip, ist, pos_m, ang_m, vel):
    broke = 0
    for _ in range(n):
        broke += pass_(bonds, invm, fp, ip, ist, pos_m, ang_m, vel)
    return broke

b = e.bodies
passes(1, e.bonds, b.invm, e.fparams, e.iparams, e.istate, e.pos_m, e.ang_m, b.vel)
step_s, pass_s, broke = [], [], 0
for _ in range(rounds):
    t = time.perf_counter()
    scene.step(steps)
    step_s.append((time.perf_counter() - t) / steps)
    t = time.perf_counter()
    broke += passes(steps, e.bonds, b.invm, e.fparams, e.iparams, e.istate, e.pos_m,
                    e.ang_m, b.vel)
    pass_s.append((time.perf_counter() - t) / steps)
print(json.dumps({"step_s": step_s, "pass_s": pass_s, "broke_in_passes": int(broke),
                  "n_interactions": int(e.bonds.bb.shape[0]),
                  "n_grains": int(sample.attrs["n_particles"]), "threaded": threaded,
                  "objective": objective}))
"""


def run(config: Path, sample: Path, threads: int, warmup: int, steps: int, rounds: int) -> dict:
    env = {**os.environ, "CDEM_THREADS": str(threads)}
    res = subprocess.run([sys.executable, "-c", CHILD, str(config), str(sample), str(warmup),
                          str(steps), str(rounds)], check=True, capture_output=True,
                         text=True, env=env)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=CONFIG)
    ap.add_argument("--sample", type=Path, action="append", required=True)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--warmup", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--note", default="nothing else ran")
    ap.add_argument("-o", "--out", type=Path)
    args = ap.parse_args()
    rows = []
    for sample in args.sample:
        for t in args.threads:
            d = run(args.config, sample, t, args.warmup, args.steps, args.rounds)
            step = 1e3 * np.array(d["step_s"])
            pas = 1e3 * np.array(d["pass_s"])
            ratio = step / pas
            if d["threaded"] != (t > 1):
                raise RuntimeError(f"the child stepped threaded={d['threaded']} at {t} threads")
            rows.append((d["n_grains"], d["n_interactions"], t, float(np.median(step)),
                         float(np.median(pas)), float(np.median(ratio)), float(ratio.min()),
                         float(ratio.max()), d["broke_in_passes"]))
            print(f"{d['n_grains']} grains x{t}: step {rows[-1][3]:.3f} ms, cohesion pass "
                  f"{rows[-1][4]:.3f} ms, ratio {rows[-1][5]:.2f} "
                  f"({rows[-1][6]:.2f}-{rows[-1][7]:.2f})", flush=True)
    lines = ["# The whole step against the bare cohesion pass", "",
             "Generated by `python scripts/bench_step_ratio.py "
             + " ".join(f"--sample {s}" for s in args.sample)
             + f" --threads {' '.join(map(str, args.threads))} --warmup {args.warmup} "
             f"--steps {args.steps} --rounds {args.rounds}` at cdem commit {commit()}, "
             f"{time.strftime('%Y-%m-%d %H:%M')}; meanwhile: {args.note}.", "",
             f"Each sample and thread count in a child process: {args.warmup} steps of the "
             "benchmark's loading, then, alternating, "
             f"{args.steps} whole steps (`Scene.step`) and {args.steps} calls of the scene's "
             "cohesion pass alone on the state reached (`cohesion_step`, its variant for the "
             f"scene's threads and law), {args.rounds} rounds; medians over the rounds. "
             "Issue 29's target: step / pass at most 1.5.", "",
             "| grains | interactions | threads | whole step (ms) | cohesion pass (ms) | "
             "step / pass, median | range over the rounds | breakages in the passes |",
             "|---|---|---|---|---|---|---|---|"]
    for n, ni, t, s, p, r, lo, hi, br in rows:
        lines.append(f"| {n} | {ni} | {t} | {s:.3f} | {p:.3f} | {r:.2f} | {lo:.2f}-{hi:.2f} "
                     f"| {br} |")
    if args.out:
        args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"wrote {args.out}")
    else:
        print("\n".join(lines))


if __name__ == "__main__":
    main()
