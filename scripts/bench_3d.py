"""3D contact-engine benchmark: a pile of N random convex polyhedra (8-20 vertices,
bounding radius 0.5) settling under gravity (g = 1) in a box of five planes, and the
same pile of spheres (radius 0.5); h = 2e-3, tol 1e-4 (LMGC90's "Quad" norm), at most
500 sweeps, friction 0.3 (the scene of ``validation.cases_3d.pile_scene``).

Each shape runs in its own process: the pile is built and stepped ``--settle`` steps
on the most threads (compilation included; its wall time and the kinetic energy's peak
and end are reported), then timed in windows of ``--steps`` steps, alternating one and
two threads ``--rounds`` times (1, 2, 1, 2, ...), so that both thread counts see the same
pile and the same host load. Printed and written to the report, per thread count, the
median over its windows of: ms per step, contact rows per step, Gauss-Seidel sweeps per
step, ns per contact-step (step time / rows) and ns per contact update (step time /
(rows x sweeps)); the Coulomb residual reached; and the one-to-two-thread ratio of each
adjacent pair of windows.

Usage: python scripts/bench_3d.py [--n 10000] [--settle 3000] [--steps 50] [--rounds 3]
       [--shapes polyhedra spheres] [-o docs/bench_3d.md]
Timings mean something only on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # validation/, not installed
sys.path.insert(0, str(Path(__file__).resolve().parent))


def worker(n, shape, settle, steps, rounds, seed):
    """One shape in this process: a JSON line of its figures on stdout."""
    import numba
    import numpy as np

    from validation.cases_3d import pile_scene

    most = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(min(2, most))
    t0 = time.perf_counter()
    scene = pile_scene(n=n, seed=seed, spheres=shape == "spheres")
    scene.steps_per_chunk = 100
    peak_ke = 0.0
    done = 0
    while done < settle:
        k = min(100, settle - done)
        scene.step(k)
        done += k
        peak_ke = max(peak_ke, scene.kinetic_energy())
        print(f"{shape} settle {done}/{settle}: {time.perf_counter() - t0:.0f} s, "
              f"{scene.step_stats.rows.mean():.0f} rows", file=sys.stderr, flush=True)
    settle_s = time.perf_counter() - t0
    end_ke = scene.kinetic_energy()
    windows = []
    for r in range(rounds):
        for threads in (1, 2):
            if threads > most:
                continue
            numba.set_num_threads(threads)
            scene.step(1)  # the thread count's kernels compiled, outside the window
            t0 = time.perf_counter()
            scene.step(steps)
            wall = time.perf_counter() - t0
            st = scene.step_stats
            rows = float(st.rows.mean())
            sweeps = float(st.iterations.mean())
            ms = wall / steps * 1e3
            windows.append({"threads": threads, "ms": ms, "rows": rows, "sweeps": sweeps,
                            "active": float(st.active.mean()),
                            "residual": float(np.median(st.residual))})
            print(f"{shape} round {r} threads {threads}: {ms:.1f} ms/step", file=sys.stderr,
                  flush=True)
    out = []
    for threads in sorted({w["threads"] for w in windows}):
        ws = [w for w in windows if w["threads"] == threads]
        ms = statistics.median(w["ms"] for w in ws)
        rows = statistics.median(w["rows"] for w in ws)
        sweeps = statistics.median(w["sweeps"] for w in ws)
        out.append({"shape": shape, "n": n, "threads": threads, "ms_per_step": ms,
                    "ms_range": [min(w["ms"] for w in ws), max(w["ms"] for w in ws)],
                    "rows": rows, "active": statistics.median(w["active"] for w in ws),
                    "sweeps": sweeps, "ns_per_contact_step": ms * 1e6 / max(rows, 1.0),
                    "ns_per_contact_update": ms * 1e6 / max(rows * sweeps, 1.0),
                    "residual": statistics.median(w["residual"] for w in ws),
                    "windows": len(ws)})
    ratios = [windows[k]["ms"] / windows[k + 1]["ms"] for k in range(0, len(windows) - 1, 2)
              if windows[k]["threads"] == 1 and windows[k + 1]["threads"] == 2]
    print(json.dumps({"rows": out, "ratios": ratios, "settle_s": settle_s,
                      "peak_ke": peak_ke, "end_ke": end_ke}))


DATA = ROOT / "docs" / "data" / "bench3d"
# pile_scene's solver settings (the JSON of a run may name its own)
MAX_ITER, TOL = 500, 1e-4
SHAPE_ORDER = ("polyhedra", "spheres")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--settle", type=int, default=3000)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--shapes", nargs="+", default=list(SHAPE_ORDER))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--report", action="store_true",
                    help="only rebuild the report from the data directory")
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("-o", "--out", default=str(ROOT / "docs" / "bench_3d.md"))
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.n, args.worker, args.settle, args.steps, args.rounds, args.seed)
        return 0
    from _git import commit

    data = Path(args.data)
    command = "python scripts/bench_3d.py " + " ".join(
        a for a in (argv if argv is not None else sys.argv[1:]))
    if not args.report:
        data.mkdir(parents=True, exist_ok=True)
        for shape in args.shapes:
            env = dict(os.environ, NUMBA_NUM_THREADS="2")
            env.pop("CDEM_THREADS", None)
            cmd = [sys.executable, __file__, "--worker", shape, "--n", str(args.n),
                   "--settle", str(args.settle), "--steps", str(args.steps), "--rounds",
                   str(args.rounds), "--seed", str(args.seed)]
            out = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, text=True, check=True)
            res = json.loads(out.stdout.strip().splitlines()[-1])
            for row in res["rows"]:
                print(f"{shape:9s} threads {row['threads']}: {row['ms_per_step']:.2f} "
                      f"ms/step, {row['rows']:.0f} rows, {row['sweeps']:.1f} sweeps, "
                      f"{row['ns_per_contact_step']:.0f} ns/contact-step, "
                      f"{row['ns_per_contact_update']:.1f} ns/contact update", file=sys.stderr)
            res.update(shape=shape, commit=commit(), date=str(date.today()),
                       command=command.strip(), n=args.n, settle=args.settle,
                       steps=args.steps, rounds=args.rounds, seed=args.seed)
            tmp = data / f".{shape}.json.tmp"
            tmp.write_text(json.dumps(res, indent=1) + "\n")
            os.replace(tmp, data / f"{shape}.json")
    write_report(data, Path(args.out), commit())
    return 0


def write_report(data: Path, out: Path, head: str) -> None:
    """docs/bench_3d.md from every shape's JSON in ``data`` (each names its run)."""
    results = [json.loads((data / f"{s}.json").read_text()) for s in SHAPE_ORDER
               if (data / f"{s}.json").exists()]
    lines = ["# 3D contact-engine benchmark", "",
             f"Rebuilt by `python scripts/bench_3d.py --report` at commit {head} from "
             f"`docs/data/bench3d/` (one JSON a shape). The scene "
             "(`validation.cases_3d.pile_scene`): a pile of random convex polyhedra (8-20 "
             "vertices, bounding radius 0.5) or of spheres (radius 0.5, started off the "
             "grid's columns) settling in a box of five planes, g = 1, h = 2e-3, tol 1e-4, at "
             "most 500 sweeps, friction 0.3. Each shape in its own process: its settling "
             "steps on two threads, then rounds of timed steps on one thread and on two, "
             "alternating on the same pile; each figure the median over a thread count's "
             "windows. The runs:", ""]
    for r in results:
        note = f" {r['note']}" if r.get("note") else ""
        lines.append(f"- {r['shape']}: `{r['command']}` on {r['date']} at commit "
                     f"{r['commit']}, {r['n']} bodies, {r['settle']} settling steps, "
                     f"{r['rounds']} rounds of {r['steps']} steps.{note}")
    lines += ["", "| shape | threads | ms / step (range) | rows | active | sweeps | "
              "ns / contact-step | ns / contact update | residual |",
              "|---|---|---|---|---|---|---|---|---|"]
    for res in results:
        for r in res["rows"]:
            lo, hi = r["ms_range"]
            lines.append(f"| {r['shape']} | {r['threads']} | {r['ms_per_step']:.1f} "
                         f"({lo:.1f}-{hi:.1f}) | {r['rows']:.0f} | {r['active']:.0f} | "
                         f"{r['sweeps']:.1f} | {r['ns_per_contact_step']:.0f} | "
                         f"{r['ns_per_contact_update']:.1f} | {r['residual']:.2g} |")
    lines += ["", "| shape | settling wall (s) | kinetic energy peak | at the end of settling "
              "| end / peak | one / two threads, pair by pair |", "|---|---|---|---|---|---|"]
    for res in results:
        ratios = ", ".join(f"{x:.2f}" for x in res["ratios"])
        lines.append(f"| {res['shape']} | {res['settle_s']:.0f} | {res['peak_ke']:.3g} | "
                     f"{res['end_ke']:.3g} | {res['end_ke'] / res['peak_ke']:.2g} | "
                     f"{ratios} |")
    lines += ["", "Rows: contact points within the alert distance; active: the rows the "
              "solve kept (the others could not close in the step); sweeps: Gauss-Seidel "
              "sweeps a step; ns / contact update: the step over rows x sweeps. "
              "Residual: the Coulomb residual reached (relative).", ""]
    if results:
        lines += _readings(results)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}", file=sys.stderr)


def _readings(results) -> list[str]:
    """What the table says, computed from it (no number written by hand)."""
    out = []
    for res in results:
        by = {r["threads"]: r for r in res["rows"]}
        one, two = by.get(1), by.get(2)
        cap, tol = res.get("max_iter", MAX_ITER), res.get("tol", TOL)
        sweeps = max(r["sweeps"] for r in res["rows"])
        residual = max(r["residual"] for r in res["rows"])
        ke = res["end_ke"] / res["peak_ke"]
        text = (f"- {res['shape']}: {'still settling' if ke > 1e-3 else 'settled'} after "
                f"{res['settle']} steps (kinetic energy {ke:.2g} of its peak)")
        if one and two:
            text += (f"; two threads take 1 / {one['ms_per_step'] / two['ms_per_step']:.2f} "
                     "of one thread's time (medians; one thread runs the serial kernels, "
                     "two the parallel ones)")
        text += (f"; up to {sweeps:.0f} Gauss-Seidel sweeps a step of the cap {cap}, the "
                 f"median residual {residual:.2g} "
                 f"{'within' if residual <= tol * (1 + 1e-9) else 'above'} tol {tol:g}")
        out.append(text + ".")
    return out


if __name__ == "__main__":
    sys.exit(main())
