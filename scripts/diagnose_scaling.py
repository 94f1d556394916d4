"""Why a grain-step costs more at 20 000 grains than at 5000 (docs/bench_scaling.md,
the reading): the detection's work and its time alone against its time in the step.

For each sample (the benchmark's config with ``packing.n_particles`` = the sample's N,
the platen at V_c, one thread unless ``CDEM_THREADS`` says otherwise), after
``--warmup`` loading steps:

- the work of ``--steps`` more steps: narrow tests per step and per body, Verlet-list
  rebuilds, contact rows, the pairs and their order (median jump of the first body
  index between consecutive pairs);
- the detection called alone ``--repeats`` times on the state reached (its data in
  cache: ``cdem.engine.detect.detect``, and its pair loop ``detect_range`` over every
  pair), the median call, against the detection phase inside the step as
  ``scripts/bench_compress.py``'s timed loop measures it.

    python scripts/diagnose_scaling.py --sample runs/scaling/5000/sample.h5 \\
        --sample runs/scaling/20000/sample.h5

Timings mean something only on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_compress import CONFIG, _timed_steps  # noqa: E402

from cdem.engine import layout as L  # noqa: E402
from cdem.engine.detect import detect, detect_range  # noqa: E402
from cdem.io.sample import read_sample  # noqa: E402
from cdem.prep.sample import scene_from_sample  # noqa: E402
from cdem.spec import load_spec  # noqa: E402


def median_ms(fn, repeats: int) -> float:
    fn()  # compile, warm
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


def one(path: Path, warmup: int, steps: int, repeats: int) -> None:
    sample = read_sample(path)
    n = int(sample.attrs["n_particles"])
    spec = load_spec(CONFIG, [f"packing.n_particles={n}"])
    scene, _, top = scene_from_sample(sample, spec)
    scene.set_velocity(top, (0.0, -spec.compression.velocity))
    scene.step(warmup)
    e = scene.engine
    ist, ps = e.istate, e.pairs
    tests0 = ist[L.S_NARROW_TESTS]
    ref = ps.ref_pos.copy()
    rebuilds, rows = 0, []
    for _ in range(steps):
        scene.step(1)
        if not np.array_equal(ref, ps.ref_pos):
            rebuilds += 1
            ref = ps.ref_pos.copy()
        rows.append(ist[L.S_NCONTACTS])
    tests = (ist[L.S_NARROW_TESTS] - tests0) / steps
    n_pairs = int(ist[L.S_NPAIRS])
    jumps = np.abs(np.diff(ps.pairs[:n_pairs, 0]))
    b, fp, ip = e.bodies, e.fparams, e.iparams
    none = np.empty(0, np.int64)
    zero = np.int64(0)
    alone = median_ms(lambda: detect(b, e.shapes, ps, e.contacts, e.mu, e.e, fp, ist, e.pos_m,
                                     e.ang_m, ip[L.I_NARROW_SKIP], ip[L.I_THREADS],
                                     ip[L.I_SLEEP], ip[L.I_LAZY_WORLD]), repeats)
    loop = median_ms(lambda: detect_range(zero, np.int64(n_pairs), zero, zero, b, e.shapes, ps,
                                          e.contacts, e.mu, e.e, fp, e.pos_m, e.ang_m,
                                          ist[L.S_STEP], ip[L.I_NARROW_SKIP], ip[L.I_SLEEP],
                                          1, none), repeats)
    spent = np.zeros(5)
    _timed_steps(1, e, spent)
    spent[:] = 0.0
    _timed_steps(steps, e, spent)
    in_step = 1e3 * spent / steps
    print(f"| {n} | {n_pairs} | {tests:.0f} | {tests / n:.3f} | {rebuilds} | "
          f"{np.mean(rows):.0f} | {np.median(jumps):.0f} | {alone:.3f} | "
          f"{1e6 * loop / n_pairs:.1f} | {in_step[2]:.3f} | {in_step[1]:.3f} |", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=Path, action="append", required=True)
    ap.add_argument("--warmup", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    print(f"{args.warmup} loading steps, then {args.steps} steps; detection alone: median of "
          f"{args.repeats} calls")
    print("| grains | pairs | narrow tests a step | per body | rebuilds | contact rows | "
          "median pair-order jump | detection alone (ms) | pair loop (ns a pair) | "
          "detection in the step (ms) | cohesion in the step (ms) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for path in args.sample:
        one(path, args.warmup, args.steps, args.repeats)


if __name__ == "__main__":
    main()
