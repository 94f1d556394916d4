"""Step cost of a bonded 3D sphere sample under compression (issue 27, towards point 3).

For each ``--n``: pack spheres (``cdem.prep.packing3d.pack_spheres``, phi ``--phi``,
H/W 2, seed 0; the pack is timed and kept in ``--work``), then for each thread count, in
a child process of its own: the compression scene of ``cdem.experiments.uniaxial3d``
(full Delaunay network, the benchmark's paste: E 1, nu 0.25, sigma_r 5e-3, R/r 1, dt 0.1,
implicit damping, the top platen at 2e-5) stepped ``--warmup`` steps, then ``--rounds``
rounds of ``--steps`` steps, each timed. Printed and written (``-o``): per N and thread
count the median ms a step over the rounds, us per interaction-step, the contact rows,
the Gauss-Seidel sweeps a step, and the ratio of one thread's median to two threads'.

    python scripts/bench_bonded3d.py --n 2000 5000 [--threads 1 2] [--rounds 3]
        [--steps 300] [--warmup 300] [--work /tmp/bench3d] [-o docs/bench_bonded3d.md]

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

CHILD = r"""
import json, sys, time
import numba
import numpy as np
from cdem.engine.laws.cohesion import CohesionParams
from cdem.prep.packing3d import Packed3D, WALL_THICKNESS, platen_box
from cdem.scene3d import Scene3D

path, threads, warmup, steps, rounds = sys.argv[1], *map(int, sys.argv[2:6])
numba.set_num_threads(threads)
z = np.load(path)
box = tuple(z["box"])
scene = Scene3D(dt=0.1, tol=1e-4, max_iter=200, bond_damping="implicit")
scene.set_friction("grain", "grain", 0.3)
scene.set_friction("grain", "platen", 0.5)
for p, r in zip(z["positions"], z["radii"]):
    scene.add_sphere(float(r), position=p, material="grain")
w = box[3]
top = float((z["positions"][:, 2] + z["radii"]).max())
bot = float((z["positions"][:, 2] - z["radii"]).min())
scene.add_polyhedron(platen_box(w), position=(w / 2, w / 2, bot - WALL_THICKNESS / 2),
                     material="platen", driven=True)
lid = scene.add_polyhedron(platen_box(w), position=(w / 2, w / 2, top + WALL_THICKNESS / 2),
                           material="platen", driven=True)
n = len(z["radii"])
scene.bond_delaunay(CohesionParams(E=1.0, nu=0.25, sigma_r=5e-3, R_over_r=1.0),
                    bodies=np.arange(n), section="diameter")
scene.set_velocity(lid, (0.0, 0.0, -2e-5))
scene.step(warmup)
times, rows, iters = [], [], []
for r in range(rounds):
    t0 = time.perf_counter()
    scene.step(steps)
    times.append((time.perf_counter() - t0) / steps)
    st = scene.step_stats
    rows.append(float(st["rows"].mean()))
    iters.append(float(st["iterations"].mean()))
print(json.dumps({"threads": threads, "times": times, "rows": rows, "iterations": iters,
                  "interactions": scene.n_interactions, "n": n,
                  "broken": float(1 - scene.bonds().alive.mean())}))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[2000])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--phi", type=float, default=0.56)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=300)
    ap.add_argument("--work", default="/tmp/bench3d")
    ap.add_argument("--note", default="")
    ap.add_argument("-o", "--out", default=None)
    args = ap.parse_args(argv)
    from cdem.prep.packing3d import pack_spheres

    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    lines = []
    results = []
    for n in args.n:
        path = work / f"spheres{n}_phi{args.phi:g}.npz"
        pack_s = None
        if not path.exists():
            t0 = time.perf_counter()
            p = pack_spheres(n, args.phi, aspect_ratio=2.0, seed=0)
            pack_s = time.perf_counter() - t0
            np.savez(path, positions=p.positions, radii=p.radii, box=np.array(p.box))
        medians = {}
        for t in args.threads:
            env = dict(os.environ, CDEM_THREADS=str(t))
            out = subprocess.run([sys.executable, "-c", CHILD, str(path), str(t),
                                  str(args.warmup), str(args.steps), str(args.rounds)],
                                 capture_output=True, text=True, env=env, check=True)
            got = json.loads(out.stdout.strip().splitlines()[-1])
            med = float(np.median(got["times"]))
            medians[t] = med
            row = {"n": n, "threads": t, "ms_step": 1e3 * med,
                   "us_interaction_step": 1e6 * med / got["interactions"],
                   "interactions": got["interactions"], "rows": float(np.mean(got["rows"])),
                   "iterations": float(np.mean(got["iterations"])),
                   "rounds_ms": [round(1e3 * x, 2) for x in got["times"]],
                   "pack_s": pack_s, "broken": got["broken"]}
            results.append(row)
            print(json.dumps(row), flush=True)
        if 1 in medians and 2 in medians:
            print(f"n {n}: one thread / two threads = {medians[1] / medians[2]:.2f}", flush=True)
    lines += ["# Step cost of a bonded 3D sphere sample", "",
              f"Generated by `python scripts/bench_bonded3d.py --n {' '.join(map(str, args.n))} "
              f"--threads {' '.join(map(str, args.threads))} --rounds {args.rounds} --steps "
              f"{args.steps} --warmup {args.warmup}` at commit {commit()} on "
              f"{time.strftime('%Y-%m-%d %H:%M')}. {args.note}", "",
              "The compression scene of `cdem.experiments.uniaxial3d` on a sample of "
              "`pack_spheres` (phi "
              f"{args.phi:g}, H/W 2, seed 0): full Delaunay network, three interactions a "
              "pair, dt 0.1, implicit damping, the top platen at 2e-5; medians over the "
              "rounds, each in its own process.", "",
              "| N | threads | ms / step | us / interaction-step | interactions | contact rows "
              "| GS sweeps / step | rounds (ms) | pack (s) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        pack = "" if r["pack_s"] is None else f"{r['pack_s']:.0f}"
        lines.append(f"| {r['n']} | {r['threads']} | {r['ms_step']:.2f} | "
                     f"{r['us_interaction_step']:.3f} | {r['interactions']} | {r['rows']:.0f} | "
                     f"{r['iterations']:.1f} | {r['rounds_ms']} | {pack} |")
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
