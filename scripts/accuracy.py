"""Speed against error: the compression's results as the time step and the solver
tolerance change, on a reduced benchmark, against a reference run.

One sample (``--n`` pentagons at phi = 0.84, the benchmark's other settings) is packed
once; every run compresses it with the benchmark spec at a platen speed of
``--velocity`` (default 1e-4, 5x the paper's, so a run reaches the post-peak in about
16 000 steps at dt = 0.1). The time step is swept at fixed ``tol`` and the tolerance at
fixed ``dt``; the reference is the smallest ``dt`` with the tightest ``tol``. Errors:
relative errors of ``E_M``, the peak stress and the peak strain, and the L2 norm over
strain of the stress-strain curve's difference (both curves interpolated on the
reference's strains up to the reference's stop, divided by the reference's norm).
Cost: CPU seconds of the run (one thread), which the other processes on this shared
machine do not inflate as they do wall time. Observed orders: slopes of log(error)
against log(dt) between consecutive points.

    python scripts/accuracy.py -o docs/accuracy.md     # writes docs/accuracy.md and .png
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

from cdem import __version__, api
from cdem.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "paper" / "benchmark.yaml"
DTS = (0.4, 0.2, 0.1, 0.05, 0.025)
TOLS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
REF_DT, REF_TOL = 0.0125, 1e-7
# Every run stops at this strain (past the peak, about 0.0008 here): the comparison
# covers the elastic part, the peak and the first softening.
EPS_END = 0.004
VARIANTS = (("watch off", ["solver.watch_distance=null"], "-nowatch"),
            ("watch 1e-3", ["solver.watch_distance=1e-3"], "-watch1e-3"),
            ("explicit damping", ["cohesion.damping_treatment=explicit"], "-explicit"))


def run(work, sample, base, dt, tol, velocity, extra=(), tag=""):
    name = f"dt{dt:g}-tol{tol:g}{tag}"
    out = work / name
    if not (out / "summary.json").exists() and not (out / "stress_strain.csv").exists():
        # Same physical loading at every dt: steps between records scale as 1 / dt.
        every = max(1, round(10.0 / dt))
        spec = load_spec(CONFIG, base + [f"solver.dt={dt}", f"solver.tol={tol}",
                                         f"compression.velocity={velocity}",
                                         f"compression.record_every={every}",
                                         f"compression.snapshot_every={every * 1000}",
                                         f"compression.checkpoint_every={every * 1000}",
                                         f"compression.max_steps={int(8000 / dt)}",
                                         f"compression.eps_max={EPS_END}",
                                         f"name={name}", *extra])
        t0 = time.process_time()
        try:
            api.compress(spec, out=out, sample=sample, quiet=True)
        except api.RunError as err:  # an unstable setting: reported as such
            return {"error": str(err)}, None
        cpu = time.process_time() - t0
        (out / "cpu.json").write_text(json.dumps({"cpu_s": cpu}))
    table = pd.read_csv(out / "stress_strain.csv")
    if (out / "summary.json").exists():
        summary = json.loads((out / "summary.json").read_text())
        summary["cpu_s"] = json.loads((out / "cpu.json").read_text())["cpu_s"]
    else:  # a run stopped by hand past EPS_END (the first reference): its table is enough
        from cdem.analysis.stress_strain import macroscopic

        table = table[table.strain <= EPS_END]
        summary = {**macroscopic(table), "steps": int(table.step.iloc[-1]), "cpu_s": math.nan}
    return summary, table


def errors(s, t, ref_s, ref_t):
    eps = ref_t.strain.to_numpy()
    sig = np.interp(eps, t.strain.to_numpy(), t.stress_top.to_numpy())
    ref = ref_t.stress_top.to_numpy()
    l2 = math.sqrt(np.trapezoid((sig - ref) ** 2, eps) / np.trapezoid(ref ** 2, eps))
    rel = {k: abs(s[k] - ref_s[k]) / abs(ref_s[k]) for k in ("E_M", "peak_stress", "peak_strain")}
    return {**rel, "curve_L2": l2}


def orders(xs, es):
    return [math.log(es[k] / es[k + 1]) / math.log(xs[k] / xs[k + 1])
            if es[k] > 0 and es[k + 1] > 0 else math.nan for k in range(len(xs) - 1)]


def figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2))
    for ax, metric in zip(fig.subplots(1, 3), ("curve_L2", "E_M", "peak_stress"), strict=True):
        for sweep, marker in (("dt", "o-"), ("tol", "s--")):
            sub = [r for r in rows if r["sweep"] == sweep]
            ax.loglog([r["cpu_s"] for r in sub], [max(r[metric], 1e-16) for r in sub], marker,
                      label=f"{sweep} sweep")
            for r in sub:
                ax.annotate(f"{r[sweep]:g}", (r["cpu_s"], max(r[metric], 1e-16)), fontsize=7)
        for r in rows:
            if r["sweep"] not in ("dt", "tol"):  # a solver variant at dt 0.1, tol 1e-4
                ax.loglog([r["cpu_s"]], [max(r[metric], 1e-16)], "x", label=r["sweep"])
        ax.set_xlabel("CPU time of the run [s]")
        ax.set_ylabel(f"relative error of {metric}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    import sys

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--velocity", type=float, default=1e-4)
    ap.add_argument("--work", type=Path, default=ROOT / "runs" / "accuracy")
    ap.add_argument("-o", "--out", type=Path)
    args = ap.parse_args()
    base = [f"packing.n_particles={args.n}"]
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    sample = work / "sample" / "sample.h5"
    if not sample.exists():
        api.pack(load_spec(CONFIG, base + ["name=sample"]), out=work / "sample", quiet=True)
    ref_s, ref_t = run(work, sample, base, REF_DT, REF_TOL, args.velocity)
    rows = []
    for sweep, values in (("dt", DTS), ("tol", TOLS)):
        for v in values:
            dt, tol = (v, 1e-4) if sweep == "dt" else (0.1, v)
            s, t = run(work, sample, base, dt, tol, args.velocity)
            if t is None:
                print(f"{sweep} = {v:g}: failed: {s['error']}", flush=True)
                continue
            rows.append({"sweep": sweep, "dt": dt, "tol": tol, "cpu_s": s["cpu_s"],
                         "steps": s["steps"], **errors(s, t, ref_s, ref_t),
                         "E": s["E_M"], "peak": s["peak_stress"]})
            print(rows[-1], flush=True)
    failures = []
    # Solver variants at the benchmark's dt and tol: the watch list (solver.watch_distance,
    # default 1e-4) off and wider; the default is the dt = 0.1 row above.
    for label, extra, tag in VARIANTS:
        s, t = run(work, sample, base, 0.1, 1e-4, args.velocity, extra, tag)
        if t is None:
            print(f"{label}: failed: {s['error']}", flush=True)
            failures.append(f"- {label} (dt 0.1, tol 1e-4): {s['error'].split(';')[0]}")
            continue
        if s["E_M"] is None:  # ran, but nothing to fit: the bonds broke at once (blow-up)
            failures.append(
                f"- {label} (dt 0.1, tol 1e-4): no elastic part; "
                f"{100 * s['final_broken_fraction']:.0f} % of the interactions broke by step "
                f"{s['steps']} (peak at step {s['peak_step']}): the step is beyond this "
                "treatment's stable limit (the run's warning names it)")
            continue
        rows.append({"sweep": label, "dt": 0.1, "tol": 1e-4, "cpu_s": s["cpu_s"],
                     "steps": s["steps"], **errors(s, t, ref_s, ref_t), "E": s["E_M"],
                     "peak": s["peak_stress"]})
        print(rows[-1], flush=True)
    lines = [
        "# Speed against error (reduced benchmark)",
        "",
        f"Generated by `python scripts/accuracy.py {' '.join(sys.argv[1:])}` on "
        f"{platform.machine()} ({platform.python_version()}), cdem {__version__}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}. {args.n} pentagons at phi = 0.84 (the "
        f"benchmark spec otherwise), platen at {args.velocity:g} (the paper: 2e-5). "
        f"Reference: dt = {REF_DT}, tol = {REF_TOL:g} ({ref_s['steps']} steps to strain "
        f"{EPS_END}, {ref_s['cpu_s']:.0f} CPU s): E_M {ref_s['E_M']:.4g}, peak "
        f"{ref_s['peak_stress']:.4g} at strain {ref_s['peak_strain']:.4g}. Every run stops "
        f"at strain {EPS_END}.",
        "",
        "![work-precision](accuracy.png)",
        "",
        "| sweep | dt | tol | steps | CPU s | E_M | err E_M | err peak stress "
        "| err peak strain | curve L2 |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['sweep']} | {r['dt']:g} | {r['tol']:g} | {r['steps']} | "
                     f"{r['cpu_s']:.0f} | {r['E']:.4g} | {r['E_M']:.2e} | {r['peak_stress']:.2e} | "
                     f"{r['peak_strain']:.2e} | {r['curve_L2']:.2e} |")
    if failures:
        lines += ["", "Variants that did not run to the end:", "", *failures]
    dt_rows = [r for r in rows if r["sweep"] == "dt"]
    lines += ["", "Observed orders in dt (consecutive pairs, large to small dt):", ""]
    for metric in ("E_M", "peak_stress", "curve_L2"):
        o = orders([r["dt"] for r in dt_rows], [r[metric] for r in dt_rows])
        lines.append(f"- {metric}: " + ", ".join(f"{x:.2f}" for x in o))
    lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text)
        figure(rows, args.out.with_suffix(".png"))


if __name__ == "__main__":
    main()
