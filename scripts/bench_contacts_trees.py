"""The contact benchmark (``scripts/bench_contacts.py``, N grains, tol 1e-4) on several
source trees in turn, to find the commit that changed its cost.

Each tree runs its own ``scripts/bench_contacts.py`` (one thread); the trees alternate
in the order given, ``--repeats`` times, and each tree's median step time (the median of
its runs' medians) is printed. Checkouts come from ``git worktree add``:

    python scripts/bench_contacts_trees.py /tmp/wt_6229661 /tmp/wt_b0cd9da . --repeats 2
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from _git import commit  # noqa: E402
from bench_alternate import run_contacts  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", type=Path, nargs="+")
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    trees = [t.resolve() for t in args.trees]
    for t in trees:  # compile and cache each tree's kernels first
        run_contacts(t, args.n, 5, 5)
    times = {t: [] for t in trees}
    for i in range(args.repeats):
        for t in trees:
            times[t].append(1e3 * run_contacts(t, args.n, args.warmup, args.steps))
            print(f"{i + 1}/{args.repeats} {commit(t)}: {times[t][-1]:.2f} ms a step",
                  flush=True)
    print("| tree | commit | ms a step (median of runs) | runs |")
    print("|---|---|---|---|")
    for t in trees:
        print(f"| {t} | {commit(t)} | {np.median(times[t]):.2f} | "
              + ", ".join(f"{v:.2f}" for v in times[t]) + " |")


if __name__ == "__main__":
    main()
