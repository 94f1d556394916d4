"""The paper law's cohesion force pass: per interaction against by mirror pairs.

Loads a packed sample, steps it ``--warmup`` steps under the compression's platen (the
state of a loading run), then times the force kernels alone on that state, alternating
call by call so that both see the same machine: ``cohesive_forces`` (every interaction
rotates its own offsets; the reference) and ``cohesive_forces_paper`` (the pass
``cohesion_step`` runs: one rotation per bonded pair, the mirror's offsets negated), on
one thread (the serial twins and the parallel twins on one thread) and on two (the
parallel twins). All compute the same numbers bit for bit
(``tests/unit/test_cohesion_kernel.py``). Printed: the median over ``--repeats`` calls
of each, in ms and ns per interaction.

    python scripts/bench_paper_pass.py --sample runs/benchmark/sample.h5 [--repeats 400]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit  # noqa: E402

from cdem.engine.laws import cohesion as C  # noqa: E402
from cdem.io.sample import read_sample  # noqa: E402
from cdem.prep.sample import scene_from_sample  # noqa: E402
from cdem.spec import load_spec  # noqa: E402

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "paper" / "benchmark.yaml"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=CONFIG)
    ap.add_argument("--sample", type=Path, required=True)
    ap.add_argument("--warmup", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=400)
    args = ap.parse_args()
    spec = load_spec(args.config)
    sample = read_sample(args.sample)
    scene, _, top = scene_from_sample(sample, spec)
    scene.set_velocity(top, (0.0, -spec.compression.velocity))
    scene.step(args.warmup)
    b = scene.engine.bonds
    n_alive = int(np.sum(b.b_state == C.ALIVE))
    step = 0
    mode = scene.engine.iparams[C.I_BOND_MODE]
    old_args = (b.bpk, b.bb, b.bf)
    kernels = [  # (name, kernel, pass by pairs)
        ("per interaction, serial twin", C.cohesive_forces, False),
        ("per interaction, parallel twin", C.cohesive_forces_parallel, False),
        ("by pairs, serial twin", C.cohesive_forces_paper, True),
        ("by pairs, parallel twin (cohesion_step's)", C.cohesive_forces_paper_parallel, True),
    ]
    print(f"cdem at {commit()}; sample {args.sample}; {b.bb.shape[0]} interactions "
          f"({n_alive} alive) after {args.warmup} steps; median of {args.repeats} calls "
          "of each, the kernels alternating call by call")
    print("| pass | threads | ms per call | ns / interaction |")
    print("|---|---|---|---|")
    for threads in (1, 2):
        numba.set_num_threads(threads)
        state = b.b_state.copy()
        event = b.b_event.copy()
        bout = b.bout.copy()
        acc = b.acc.copy()
        runs = [k for k in kernels if threads == 1 or "parallel" in k[0]]
        times = {name: [] for name, _, _ in runs}
        for r in range(args.repeats + 5):
            for name, kernel, pairs in runs:
                t0 = time.perf_counter()
                if pairs:
                    kernel(*old_args, b.units, state, bout, acc, 1.0, step, event)
                else:
                    kernel(*old_args, state, bout, acc, mode, 1.0, step, event)
                if r >= 5:  # the first calls compile and warm the caches
                    times[name].append(time.perf_counter() - t0)
        for name, ts in times.items():
            ms = 1e3 * float(np.median(ts))
            print(f"| {name} | {threads} | {ms:.3f} | {1e6 * ms / b.bb.shape[0]:.1f} |")

if __name__ == "__main__":
    main()
