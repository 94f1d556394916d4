"""The paper's benchmark compression: wall time, steps per second, phase breakdown.

Runs ``cdem.api.compress`` on ``configs/paper/benchmark.yaml`` (5000 pentagons,
phi = 0.84) to post-peak and reports the total wall time, steps, steps per second,
the time spent in output (rows, snapshots, checkpoints), and the split of a step
into its phases (predict, cohesion, detection, contact solve, update) measured by
calling the step's kernels one by one for ``--profile-steps`` steps on the same
sample. Then the paper's behaviour (issue 5): R^2 of the E_M fit, breakages before
the peak, the drop after it, secondary peaks, the platens' stress mismatch up to
the peak (% of the peak), nu_M.

    python scripts/bench_compress.py --sample runs/benchmark/sample.h5 -o docs/bench_compress.md
    python scripts/bench_compress.py --set compression.velocity=1e-4 ...   # a faster platen
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit  # noqa: E402
from _timing import clock  # noqa: E402

import cdem
from cdem import __version__, api
from cdem.analysis.behaviour import curve_behaviour
from cdem.engine import layout as L
from cdem.engine.detect import detect
from cdem.engine.laws.cohesion import cohesion_step
from cdem.engine.solve import settle_watch, solve
from cdem.engine.step import predict, update
from cdem.io.sample import read_sample
from cdem.prep.sample import scene_from_sample
from cdem.spec import load_spec

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "paper" / "benchmark.yaml"


@njit
def _timed_steps(n_steps, engine, spent):
    """``engine.step.run_chunk``'s step, with the wall time of each phase added to
    ``spent`` (a clock read through objmode, about a microsecond, between phases)."""
    bodies, fp, ip, ist = engine.bodies, engine.fparams, engine.iparams, engine.istate
    pos_m, ang_m = engine.pos_m, engine.ang_m
    h = fp[L.P_DT]
    theta = fp[L.P_THETA]
    row = np.empty(3)
    for _ in range(n_steps):
        t0 = clock()
        predict(bodies.pos, bodies.ang, bodies.vel, h, theta, pos_m, ang_m)
        t1 = clock()
        cohesion_step(engine.bonds, bodies.invm, fp, ip, ist, pos_m, ang_m, bodies.vel)
        t2 = clock()
        status = detect(bodies, engine.shapes, engine.pairs, engine.contacts, engine.mu,
                        engine.e, fp, ist, pos_m, ang_m, ip[L.I_NARROW_SKIP], ip[L.I_THREADS],
                        ip[L.I_SLEEP], ip[L.I_LAZY_WORLD])
        t3 = clock()
        if status != L.STATUS_OK:
            return False
        solve(bodies, engine.contacts, engine.bonds, fp, ip, ist, row)
        settle_watch(bodies, engine.shapes, engine.pairs, engine.contacts, engine.bonds,
                     engine.mu, engine.e, fp, ip, ist, pos_m, ang_m, row)
        t4 = clock()
        update(bodies, engine.pairs, engine.contacts, engine.bonds, fp, ist, pos_m, ang_m)
        ist[L.S_STEP] += 1
        t5 = clock()
        spent[0] += t1 - t0
        spent[1] += t2 - t1
        spent[2] += t3 - t2
        spent[3] += t4 - t3
        spent[4] += t5 - t4
    return True


def phase_split(spec, sample, n_steps, warmup):
    """Mean wall time [ms] per phase of a step after ``warmup`` steps of loading (the
    warm start of a running compression), timed inside compiled code, and the mean
    ``Scene.step`` of the next ``n_steps`` steps for comparison."""
    scene, bottom, top = scene_from_sample(sample, spec)
    scene.set_velocity(top, (0.0, -spec.compression.velocity))
    scene.step(max(warmup, 1))  # compile, build the lists, warm the impulses
    spent = np.zeros(5)
    _timed_steps(1, scene.engine, spent)  # compile the timed loop
    spent[:] = 0.0
    if not _timed_steps(n_steps, scene.engine, spent):
        raise RuntimeError("pair overflow while profiling: rerun")
    t0 = time.perf_counter()
    scene.step(n_steps)
    whole = 1e3 * (time.perf_counter() - t0) / n_steps
    names = ("predict", "cohesion", "detection", "contact solve", "update")
    return {k: 1e3 * v / n_steps for k, v in zip(names, spent, strict=True)}, whole


def behaviour(table, summary):
    b = curve_behaviour(table)
    return {**b, "E_M_r2": summary["E_M_r2"], "nu_M": summary["nu_M"],
            "breakage_before_peak": bool(b["first_breakage_step"] is not None
                                         and b["first_breakage_step"] < b["peak_step"])}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=CONFIG)
    ap.add_argument("--sample", type=Path, help="packed sample [default: pack first]")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--profile-steps", type=int, default=200)
    ap.add_argument("--warmup", type=int, default=1000, help="loading steps before profiling")
    ap.add_argument("--reuse", type=Path, help="report on this finished run directory")
    ap.add_argument("--keep", type=Path, help="keep the run directory here")
    ap.add_argument("-o", "--out", type=Path)
    args = ap.parse_args()
    spec = load_spec(args.config, args.overrides)
    with tempfile.TemporaryDirectory() as work:
        run_dir = args.reuse or args.keep or Path(work) / "run"
        if args.reuse is None:
            api.compress(spec, out=run_dir, sample=args.sample, quiet=False)
        summary = json.loads((run_dir / "summary.json").read_text())
        wall = summary["wall_time_s"]
        table = pd.read_csv(run_dir / "stress_strain.csv")
        sample = read_sample(run_dir / "sample.h5")
        split, whole_step = phase_split(spec, sample, args.profile_steps, args.warmup)
    b = behaviour(table, summary)
    timing = summary["timing_s"]
    step_ms = 1e3 * timing["steps"] / summary["steps"]
    total_split = sum(split.values())
    lines = [
        "# Benchmark compression (`cdem compress`)",
        "",
        f"Generated by `python scripts/bench_compress.py {' '.join(sys.argv[1:])}` on "
        f"{platform.machine()} ({platform.python_version()}), cdem {__version__} at commit "
        f"{commit(Path(cdem.__file__).resolve().parent.parent)}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}; {numba.get_num_threads()} thread(s) "
        f"(`CDEM_THREADS`), one run.",
        "",
        f"Spec: `{args.config.name}` with {args.overrides or 'no overrides'}; "
        f"{summary['n_particles']} grains, phi {summary['phi']:.4f}, "
        f"{summary['n_interactions']} cohesive interactions.",
        "",
        "## Time",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| steps | {summary['steps']} (stop: {summary['stop_reason']}) |",
        f"| wall time, whole command [s] | {wall:.1f} |",
        f"| wall time in steps [s] | {timing['steps']:.1f} |",
        f"| mean step [ms] | {step_ms:.2f} |",
        f"| steps per second | {summary['steps'] / timing['steps']:.1f} |",
        f"| output: rows / snapshots / checkpoints [s] | {timing['record']:.1f} / "
        f"{timing['snapshot']:.1f} / {timing['checkpoint']:.1f} |",
        "",
        f"Phase split of a step ({args.profile_steps} steps after {args.warmup} steps of "
        "loading, timed inside compiled code; the whole run's split differs by the solver's "
        "sweeps and the contacts, which are in `stress_strain.csv`). The same state's next "
        f"{args.profile_steps} steps through `Scene.step`: {whole_step:.3f} ms per step.",
        "",
        "| phase | ms per step | share |",
        "|---|---|---|",
    ]
    for k, v in split.items():
        lines.append(f"| {k} | {v:.3f} | {100 * v / total_split:.1f} % |")
    lines += [
        "",
        "## Behaviour (issue 5 acceptance)",
        "",
        "| check | value | target |",
        "|---|---|---|",
        f"| R^2 of the E_M fit | {b['E_M_r2']:.5f} | > 0.99 |",
        f"| E_M | {summary['E_M']:.4g} | - |",
        f"| peak stress, strain | {summary['peak_stress']:.4g}, {summary['peak_strain']:.4g} | - |",
        f"| breakages before the peak | {b['breakage_before_peak']} (first at step "
        f"{b['first_breakage_step']}, peak at {b['peak_step']}) | yes |",
        f"| stress drop after the peak | {100 * b['drop_after_peak']:.0f} % of the peak | sharp |",
        f"| secondary peaks (> 5 % rises) | {b['secondary_peaks']} | some, with mu_pp = 0.3 |",
        f"| platen mismatch up to the peak, at the rows' steps | "
        f"{100 * b['platen_mismatch_pre_peak']:.2f} % | <= 2 % |",
        f"| platen mismatch up to the peak, means over the rows' intervals | "
        f"{100 * b['platen_mismatch_mean_pre_peak']:.2f} % | <= 2 % |",
        f"| nu_M | {b['nu_M']:.3f} | 0.1-0.3 |",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
