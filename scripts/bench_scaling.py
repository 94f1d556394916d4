"""docs/bench_scaling.md: packing and compression cost against the number of grains.

For each N (default 5000, 20 000, 100 000 bonded pentagons, the benchmark's settings
otherwise: ``configs/paper/benchmark.yaml`` with ``packing.n_particles = N``):

- the packing, ``cdem pack`` in a child process: wall time, CPU time and peak RSS
  (kept in ``WORK/<N>/pack.json``; a sample already there is not packed again);
- the compression: a child process builds the benchmark's scene on that sample
  (platen at V_c), steps ``--warmup`` steps, then times ``--repeats`` chunks of
  ``--steps`` steps; the median chunk gives ms a step and ns a grain-step; peak RSS of
  the child; on one thread and, with ``--threads 1 2``, on two (``CDEM_THREADS``).

Ratios are against the smallest N, timed in the same run. The machine has two cores:
run it alone (say what else ran in the report's header, ``--note``).

    python scripts/bench_scaling.py --work runs/scaling -o docs/bench_scaling.md
    python scripts/bench_scaling.py --work runs/scaling --sizes 100000 --pack-only
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _git import commit  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "paper" / "benchmark.yaml"

CHILD = r"""
import json, resource, sys, time
import numpy as np
from cdem.io.sample import read_sample
from cdem.prep.sample import scene_from_sample
from cdem.spec import load_spec
spec = load_spec(sys.argv[1], [f"packing.n_particles={sys.argv[3]}"])
sample = read_sample(sys.argv[2])
scene, bottom, top = scene_from_sample(sample, spec)
scene.set_velocity(top, (0.0, -spec.compression.velocity))
warmup, steps, repeats = map(int, sys.argv[4:7])
scene.step(warmup)
times = []
for _ in range(repeats):
    t = time.perf_counter()
    scene.step(steps)
    times.append(time.perf_counter() - t)
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
phases = None
if int(sys.argv[7]):  # the phase split of the next steps (bench_compress's timed loop)
    sys.path.insert(0, sys.argv[8])
    from bench_compress import _timed_steps
    spent = np.zeros(5)
    _timed_steps(1, scene.engine, spent)
    spent[:] = 0.0
    _timed_steps(steps, scene.engine, spent)
    phases = list(1e3 * spent / steps)
print(json.dumps({"times": times, "rss_kb": rss, "interactions": scene.n_interactions,
                  "phases": phases}))
"""


def pack(n: int, work: Path) -> dict:
    out = work / str(n)
    record = out / "pack.json"
    if record.is_file():
        return json.loads(record.read_text())
    out.mkdir(parents=True, exist_ok=True)
    usage = out / "pack.time"  # GNU time: peak RSS (kB), wall, user and system seconds
    cmd = ["/usr/bin/time", "-o", str(usage), "-f", "%M %e %U %S", sys.executable, "-m",
           "cdem.cli", "pack", str(CONFIG), "-o", str(out), "-q",
           "--set", f"packing.n_particles={n}"]
    subprocess.run(cmd, check=True)
    rss, wall, user, system = map(float, usage.read_text().split()[-4:])
    data = {"n": n, "wall_s": wall, "cpu_s": user + system, "rss_kb": rss,
            "when": time.strftime("%Y-%m-%d %H:%M")}
    record.write_text(json.dumps(data, indent=1))
    return data


PHASES = ("predict", "cohesion", "detection", "contact solve", "update")


def compress(n: int, work: Path, threads: int, warmup: int, steps: int, repeats: int,
             phases: bool = False) -> dict:
    env = {**os.environ, "CDEM_THREADS": str(threads)}
    cmd = [sys.executable, "-c", CHILD, str(CONFIG), str(work / str(n) / "sample.h5"), str(n),
           str(warmup), str(steps), str(repeats), str(int(phases)),
           str(Path(__file__).resolve().parent)]
    res = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    data = json.loads(res.stdout.strip().splitlines()[-1])
    ms = 1e3 * float(np.median(data["times"])) / steps
    return {"ms_per_step": ms, "ns_per_grain_step": 1e6 * ms / n, "rss_kb": data["rss_kb"],
            "interactions": data["interactions"], "times": data["times"],
            "phases": data["phases"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[5000, 20000, 100000])
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--warmup", type=int, default=300)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=1,
                    help="child processes per (N, threads), run alternating over the "
                         "thread counts; the figures are the median over the rounds")
    ap.add_argument("--pack-only", action="store_true")
    ap.add_argument("--note", default="nothing else ran", help="what else ran meanwhile")
    ap.add_argument("-o", "--out", type=Path)
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    packs = {n: pack(n, args.work) for n in args.sizes}
    for n, p in packs.items():
        print(f"pack {n}: {p['wall_s']:.0f} s wall, {p['cpu_s']:.0f} s CPU, "
              f"{p['rss_kb'] / 1024:.0f} MB", flush=True)
    if args.pack_only:
        return
    runs, rounds = {}, {}
    for n in args.sizes:
        for k in range(args.rounds):
            for t in args.threads:
                r = compress(n, args.work, t, args.warmup, args.steps, args.repeats,
                             phases=t == 1)
                rounds.setdefault((n, t), []).append(r)
                print(f"compress {n} x{t} (round {k + 1}): {r['ms_per_step']:.3f} ms/step, "
                      f"{r['ns_per_grain_step']:.0f} ns/grain-step, "
                      f"{r['rss_kb'] / 1024:.0f} MB", flush=True)
        for t in args.threads:
            rs = rounds[n, t]
            runs[n, t] = {"ms_per_step": float(np.median([r["ms_per_step"] for r in rs])),
                          "ns_per_grain_step": float(np.median(
                              [r["ns_per_grain_step"] for r in rs])),
                          "rss_kb": max(r["rss_kb"] for r in rs),
                          "interactions": rs[0]["interactions"],
                          "all_ms": [r["ms_per_step"] for r in rs],
                          "phases": (np.median([r["phases"] for r in rs], axis=0)
                                     if rs[0]["phases"] is not None else None)}
    if args.out is None:
        return
    base = min(args.sizes)
    lines = ["# Scaling with the number of grains", "",
             f"Generated by `python scripts/bench_scaling.py --sizes "
             f"{' '.join(map(str, args.sizes))} --threads {' '.join(map(str, args.threads))} "
             f"--warmup {args.warmup} --steps {args.steps} --repeats {args.repeats} "
             f"--rounds {args.rounds} --work {args.work}` at "
             "cdem commit "
             f"{commit()}, {platform.machine()}, {time.strftime('%Y-%m-%d %H:%M')}; "
             f"meanwhile: {args.note}. Each compression figure is the median of "
             f"{args.repeats} chunks of {args.steps} steps after {args.warmup} warm-up "
             f"steps, in a child process of its own, and the median of {args.rounds} such "
             "processes (rounds alternating over the thread counts); ratios against N = "
             f"{base}, timed in this run. Packing: `cdem pack` (dates in the table; a "
             "sample packed earlier is reused).", "",
             "| N | interactions | pack wall (s) | pack CPU (s) | pack peak RSS (MB) | "
             + " | ".join(f"ms/step x{t} | ns/grain-step x{t}" for t in args.threads)
             + " | compress peak RSS (MB) | RSS per grain (kB) | cost per grain-step vs "
             f"{base} | RSS per grain vs {base} |",
             "|" + "---|" * (9 + 2 * len(args.threads))]
    t1 = args.threads[0]
    for n in args.sizes:
        p, r = packs[n], runs[n, t1]
        rb = runs[base, t1]
        cells = [f"{runs[n, t]['ms_per_step']:.3f} | {runs[n, t]['ns_per_grain_step']:.0f}"
                 for t in args.threads]
        lines.append(
            f"| {n} | {r['interactions']} | {p['wall_s']:.0f} ({p['when']}) | {p['cpu_s']:.0f} | "
            f"{p['rss_kb'] / 1024:.0f} | " + " | ".join(cells)
            + f" | {r['rss_kb'] / 1024:.0f} | {r['rss_kb'] / n:.1f} | "
            f"{r['ns_per_grain_step'] / rb['ns_per_grain_step']:.2f} | "
            f"{(r['rss_kb'] / n) / (rb['rss_kb'] / base):.2f} |")
    if len(args.threads) > 1:
        one, two = args.threads[0], args.threads[-1]
        lines += ["", f"{two} threads against {one} (ratio of the medians; per round, "
                  "one-thread over two-thread ms in the same round): " + "; ".join(
            f"N = {n}: {runs[n, one]['ms_per_step'] / runs[n, two]['ms_per_step']:.2f}x ("
            + ", ".join(f"{a / b:.2f}" for a, b in zip(runs[n, one]["all_ms"],
                                                        runs[n, two]["all_ms"], strict=True)) + ")"
            for n in args.sizes) + "."]
    one = args.threads[0]
    if runs[base, one]["phases"] is not None:
        lines += ["", f"Phase split on {one} thread (ms a step, timed inside compiled code over "
                  f"the {args.steps} steps after the timed chunks, the median over the "
                  "rounds; `scripts/bench_compress.py`'s loop) and each phase's cost per "
                  f"grain-step against N = {base}:", "",
                  "| N | " + " | ".join(PHASES) + " | " + " | ".join(
                      f"{p} vs {base}" for p in PHASES) + " |",
                  "|---|" + "---|" * (2 * len(PHASES))]
        pb = np.asarray(runs[base, one]["phases"])
        for n in args.sizes:
            ph = np.asarray(runs[n, one]["phases"])
            rel = (ph / n) / (pb / base)
            lines.append(f"| {n} | " + " | ".join(f"{v:.3f}" for v in ph) + " | "
                         + " | ".join(f"{v:.2f}" for v in rel) + " |")
    args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")



if __name__ == "__main__":
    main()
