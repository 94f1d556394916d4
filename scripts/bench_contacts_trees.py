"""The contact benchmark (``scripts/bench_contacts.py``, N grains, tol 1e-4) on several
source trees in turn, to find the commit that changed its cost.

Each tree runs its own ``scripts/bench_contacts.py`` (one thread) on one settled sample:
the first tree's ``scripts/.cache`` file is copied into the others' before timing, so
every tree steps the same grains (each tree's own settling could differ). The trees
alternate in the order given, ``--repeats`` times; printed per tree are the medians over
its runs of the step, of detection (prediction, Verlet list, narrow phase, rows) and of
the solve, with the rows, pairs and sweeps as a check that the scenes are the same.
Checkouts come from ``git worktree add``:

    python scripts/bench_contacts_trees.py /tmp/wt_6229661 /tmp/wt_b0cd9da . --repeats 2
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
from _git import commit  # noqa: E402

CACHE = Path("scripts") / ".cache"


def run(tree: Path, n: int, warmup: int, steps: int) -> dict:
    """The figures ``tree``'s ``scripts/bench_contacts.py`` prints for ``n`` grains at
    tolerance 1e-4: step, detection and solve medians [ms], rows, pairs, sweeps."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    res = subprocess.run([sys.executable, "scripts/bench_contacts.py", "--n", str(n), "--tol",
                          "1e-4", "--steps", str(steps), "--warmup", str(warmup), "--repeat",
                          "1"], check=True, capture_output=True, text=True, env=env, cwd=tree)
    for line in res.stdout.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0] == str(n):
            return {"step": float(cells[2]), "detect": float(cells[4]),
                    "solve": float(cells[5]), "scene": (cells[6], cells[7], cells[8])}
    raise RuntimeError(f"{tree}: no row for N = {n} in\n{res.stdout}")


def share_sample(trees: list[Path], n: int) -> None:
    """Settle the first tree's sample (if not yet) and copy it into the other trees."""
    run(trees[0], n, 5, 5)
    name = f"settled_pentagons_n{n}_seed0.npz"
    for t in trees[1:]:
        (t / CACHE).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(trees[0] / CACHE / name, t / CACHE / name)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", type=Path, nargs="+")
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    trees = [t.resolve() for t in args.trees]
    share_sample(trees, args.n)  # runs the first tree once
    for t in trees[1:]:  # compile and cache the other trees' kernels first
        run(t, args.n, 5, 5)
    runs = {t: [] for t in trees}
    for i in range(args.repeats):
        for t in trees:
            runs[t].append(run(t, args.n, args.warmup, args.steps))
            print(f"{i + 1}/{args.repeats} {commit(t)}: {runs[t][-1]['step']:.2f} ms a step",
                  flush=True)
    print("| tree | commit | ms a step | detection | solve | rows, pairs, sweeps | "
          "runs (step) |")
    print("|---|---|---|---|---|---|---|")
    for t in trees:
        med = {k: np.median([r[k] for r in runs[t]]) for k in ("step", "detect", "solve")}
        scenes = {r["scene"] for r in runs[t]}
        print(f"| {t} | {commit(t)} | {med['step']:.2f} | {med['detect']:.2f} | "
              f"{med['solve']:.2f} | {'; '.join(', '.join(s) for s in sorted(scenes))} | "
              + ", ".join(f"{r['step']:.2f}" for r in runs[t]) + " |")


if __name__ == "__main__":
    main()
