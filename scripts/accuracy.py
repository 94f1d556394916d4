"""Speed against error: the sweeps of ``configs/accuracy/`` run through ``cdem sweep``,
compared with their reference run, written up as ``docs/accuracy.md``.

Every sweep compresses the one sample of ``configs/accuracy/base.yaml`` (1000 pentagons
at phi = 0.84, the benchmark's settings otherwise, the platen at 1e-4, every run stopped
at strain 0.004; ``packing.dt`` fixes the packing's step so a dt sweep shares the
sample): ``dt.yml`` (dt 0.4 to 0.0125 at tol 1e-4), ``tol.yml`` (tol 1e-2 to 1e-7 at
dt 0.1) and the solver variants at dt 0.1, tol 1e-4 (``relaxation.yml``, ``watch.yml``,
``damping.yml``). The reference (``reference.yml``) is the smallest dt with the tightest
tol. Errors: relative errors of ``E_M``, the peak stress and the peak strain, and the L2
norm over strain of the stress-strain curve's difference (both curves interpolated on
the reference's strains, divided by the reference's norm). Cost: the run's CPU seconds
(``cpu_time_s`` of its summary: one single-threaded worker, so other processes on this
shared machine do not inflate it as they do wall time). Observed orders: slopes of
log(error) against log(dt) between consecutive points. The recommendations are
computed: the cheapest setting of the table within each error budget.

    python scripts/accuracy.py -o docs/accuracy.md     # writes docs/accuracy.md and .png

Runs go to ``--work`` (default ``runs/accuracy/<sweep>``); finished runs are kept, so a
second call only reruns what is missing (``cdem sweep``'s resume).
"""

from __future__ import annotations

import argparse
import math
import platform
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from cdem import __version__, api
from cdem.sweep import load_sweep

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs" / "accuracy"
REFERENCE = "reference"
# (sweep file stem, the key its rows are labelled by)
SWEEPS = (("dt", "solver.dt"), ("tol", "solver.tol"), ("relaxation", "solver.relaxation"),
          ("watch", "solver.watch_distance"), ("damping", "cohesion.damping_treatment"))
METRICS = ("E_M", "peak_stress", "peak_strain", "curve_L2")
BUDGETS = (0.05, 0.02, 0.01, 0.005)


def run_sweep(stem, work, sample_from=None):
    """Run ``configs/accuracy/<stem>.yml`` into ``work/<stem>`` (the sample copied from
    an earlier sweep when it is the same packing); returns (results, out)."""
    plan = load_sweep(CONFIGS / f"{stem}.yml")
    out = work / stem
    if sample_from is not None:
        for pid in {r.packing_id for r in plan.runs}:
            src = sample_from / "samples" / pid / "sample.h5"
            dst = out / "samples" / pid / "sample.h5"
            if src.exists() and not dst.exists():
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, dst)
    try:
        api.sweep(CONFIGS / f"{stem}.yml", out=out, workers=1, quiet=True)
    except api.RunError as err:  # failed runs are recorded in results.csv and reported
        print(f"{stem}: {err}", flush=True)
    return pd.read_csv(out / "results.csv"), out


def curve(out, run_id):
    return pd.read_csv(out / "runs" / run_id / "stress_strain.csv")


def errors(s, t, ref_s, ref_t):
    eps = ref_t.strain.to_numpy()
    sig = np.interp(eps, t.strain.to_numpy(), t.stress_top.to_numpy())
    ref = ref_t.stress_top.to_numpy()
    l2 = math.sqrt(np.trapezoid((sig - ref) ** 2, eps) / np.trapezoid(ref ** 2, eps))
    rel = {k: abs(s[k] - ref_s[k]) / abs(ref_s[k]) for k in METRICS[:3]}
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
                ax.annotate(f"{r['value']}", (r["cpu_s"], max(r[metric], 1e-16)), fontsize=7)
        for r in rows:
            if r["sweep"] not in ("dt", "tol"):  # a solver variant
                ax.loglog([r["cpu_s"]], [max(r[metric], 1e-16)], "x",
                          label=f"{r['sweep']} {r['value']}" + (
                              f" (dt {r['dt']:g})" if r["dt"] != 0.1 else ""))
        ax.set_xlabel("CPU time of the run [s]")
        ax.set_ylabel(f"relative error of {metric}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


SWEEP_ORDER = {name: k for k, (name, _) in enumerate(SWEEPS)}


def _sort_key(value):
    try:
        return (0, -float(value))
    except ValueError:  # null (watch off) and names come after the numbers
        return (1, value)


def noise_floor(rows):
    """The largest E_M / peak-stress error among the best-resolved runs."""
    fine = [r for r in rows if (r["sweep"] == "dt" and r["dt"] <= 0.025)
            or (r["sweep"] == "tol" and r["tol"] <= 1e-6)
            or (r["sweep"] == "damping" and r["dt"] <= 0.01)]
    return max((max(r["E_M"], r["peak_stress"]) for r in fine), default=0.0)


def reading(rows, ref_s, floor):
    """One line per finding, each from the rows it states."""
    out = []
    default = next((r for r in rows if r["sweep"] == "dt" and r["dt"] == 0.1), None)
    dt_rows = [r for r in rows if r["sweep"] == "dt"]
    tol_rows = [r for r in rows if r["sweep"] == "tol"]
    if dt_rows:
        worst = max(dt_rows, key=lambda r: r["E_M"])
        big = max(dt_rows, key=lambda r: r["dt"])
        out.append(
            f"- **Time step** (tol 1e-4): every dt from {min(r['dt'] for r in dt_rows):g} to "
            f"{max(r['dt'] for r in dt_rows):g} gives E_M within "
            f"{100 * worst['E_M']:.1f} % (worst: dt {worst['dt']:g}) and the peak stress "
            f"within {100 * max(r['peak_stress'] for r in dt_rows):.1f} % of the reference; "
            f"dt {big['dt']:g} costs {big['cpu_s']:.0f} CPU s against {default['cpu_s']:.0f} "
            "at the benchmark's 0.1. "
            + ("No order in dt can be seen: every error is within twice the noise floor."
               if max(max(r["E_M"], r["peak_stress"]) for r in dt_rows) <= 2 * floor
               else "") if default else "")
    if tol_rows:
        parts = ", ".join(f"{r['value']}: {100 * r['E_M']:.1f} % / {100 * r['peak_stress']:.1f} % "
                          f"({r['iters']:.0f} sweeps a step, {r['cpu_s']:.0f} s)" for r in tol_rows)
        out.append(f"- **Tolerance** (dt 0.1), errors of E_M / peak stress: {parts}.")
    if default:
        for r in rows:
            if r["sweep"] in ("dt", "tol"):
                continue
            out.append(
                f"- **{r['sweep']} = {r['value']}** (dt {r['dt']:g}): "
                f"{r['cpu_s'] / default['cpu_s']:.2f} x the default's CPU time "
                f"({r['iters']:.1f} sweeps a step against {default['iters']:.1f}), E_M error "
                f"{100 * r['E_M']:.2f} % against {100 * default['E_M']:.2f} % for the default.")
    out.append(
        "- **Peak strain**: the curve has a plateau with secondary peaks, so which one is "
        "highest can change with any setting: its error is a poor measure of accuracy.")
    return [line for line in out if line]


def _value(v):
    if isinstance(v, float) and math.isnan(v):
        return "null"
    return f"{v:g}" if isinstance(v, float) else str(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=ROOT / "runs" / "accuracy")
    ap.add_argument("-o", "--out", type=Path)
    args = ap.parse_args()
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    ref_df, ref_out = run_sweep(REFERENCE, work)
    ok = ref_df[ref_df.status == "ok"]
    if ok.empty:
        sys.exit(f"the reference run failed: {ref_df.error.iloc[0]}")
    ref_s = ok.iloc[0]
    ref_t = curve(ref_out, ref_s.run_id)
    rows, failures = [], []
    for stem, key in SWEEPS:
        df, out = run_sweep(stem, work, sample_from=ref_out)
        for _, s in df.iterrows():
            label = f"{stem} {key} = {_value(s[key])}"
            dt = float(s.get("solver.dt", 0.1))  # the base's, where the grid leaves it
            if s.status != "ok":
                failures.append(f"- {label}: {str(s.error).split(';')[0]}")
                continue
            if not np.isfinite(s.E_M):  # ran, but nothing to fit: the bonds broke at once
                failures.append(
                    f"- {label} (dt {dt:g}): no elastic part; "
                    f"{100 * s.final_broken_fraction:.0f} % of the interactions broke by "
                    f"step {s.steps} (peak at step {s.peak_step}): beyond this treatment's "
                    "stable step (the run's warning names it)")
                continue
            t = curve(out, s.run_id)
            rows.append({"sweep": stem, "value": _value(s[key]), "dt": dt,
                         "tol": float(s.get("solver.tol", 1e-4)),
                         "cpu_s": float(s.cpu_time_s), "steps": int(s.steps),
                         "iters": float(t.solver_iterations.mean()),
                         **errors(s, t, ref_s, ref_t), "E": s.E_M, "peak": s.peak_stress})
            print(rows[-1], flush=True)
    # Each sweep's rows from the largest value to the smallest (results.csv is in the
    # order the runs finished).
    rows.sort(key=lambda r: (SWEEP_ORDER[r["sweep"]], _sort_key(r["value"])))
    lines = [
        "# Speed against error (reduced benchmark)",
        "",
        f"Generated by `python scripts/accuracy.py {' '.join(sys.argv[1:])}` on "
        f"{platform.machine()} ({platform.python_version()}), cdem {__version__}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}, from the sweeps of `configs/accuracy/` "
        "(each run through `cdem sweep`, one worker). The sample and loading are "
        "`configs/accuracy/base.yaml`: 1000 pentagons at phi = 0.84 (the benchmark's "
        "settings otherwise), platen at 1e-4 (the paper: 2e-5), every run stopped at "
        f"strain 0.004. Reference: dt = {ref_s['solver.dt']:g}, tol = "
        f"{ref_s['solver.tol']:g} ({ref_s.steps} steps, {ref_s.cpu_time_s:.0f} CPU s): "
        f"E_M {ref_s.E_M:.4g}, peak {ref_s.peak_stress:.4g} at strain "
        f"{ref_s.peak_strain:.4g}.",
        "",
        "![work-precision](accuracy.png)",
        "",
        "| sweep | value | dt | tol | steps | sweeps/step | CPU s | E_M | err E_M "
        "| err peak stress | err peak strain | curve L2 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['sweep']} | {r['value']} | {r['dt']:g} | {r['tol']:g} | "
                     f"{r['steps']} | {r['iters']:.1f} | {r['cpu_s']:.0f} | {r['E']:.4g} | "
                     f"{r['E_M']:.2e} | {r['peak_stress']:.2e} | {r['peak_strain']:.2e} | "
                     f"{r['curve_L2']:.2e} |")
    if failures:
        lines += ["", "Runs that did not give a result:", "", *failures]
    dt_rows = [r for r in rows if r["sweep"] == "dt"]
    tol_rows = [r for r in rows if r["sweep"] == "tol"]
    floor = noise_floor(rows)
    lines += ["", "Observed orders (consecutive pairs, large to small):", ""]
    for name, sub, x in (("dt", dt_rows, "dt"), ("tol", tol_rows, "tol")):
        for metric in ("E_M", "peak_stress", "curve_L2"):
            o = orders([r[x] for r in sub], [r[metric] for r in sub])
            lines.append(f"- {metric} in {name}: " + ", ".join(f"{v:.2f}" for v in o))
    lines += ["", "## Recommended settings (computed: the cheapest row within each budget)",
              "", "| budget on E_M and peak stress | setting | CPU s | err E_M | err peak |",
              "|---|---|---|---|---|"]
    for b in BUDGETS:
        fits = [r for r in rows if r["E_M"] <= b and r["peak_stress"] <= b]
        if b < floor:
            lines.append(f"| {100 * b:g} % | below the noise floor ({100 * floor:.2f} %): "
                         "no setting can be told apart | | | |")
            continue
        if not fits:
            lines.append(f"| {100 * b:g} % | none of the table | | | |")
            continue
        r = min(fits, key=lambda r: r["cpu_s"])
        lines.append(f"| {100 * b:g} % | {r['sweep']} = {r['value']} (dt {r['dt']:g}, tol "
                     f"{r['tol']:g}) | {r['cpu_s']:.0f} | {r['E_M']:.1e} | "
                     f"{r['peak_stress']:.1e} |")
    lines += ["", f"Noise floor: {100 * floor:.2f} %, the largest E_M or peak-stress error "
              "among the runs that resolve the reference's settings best (dt <= 0.025 at "
              "tol 1e-4, tol <= 1e-6 at dt 0.1, and the dt 0.01 damping runs): errors below "
              "it do not rank settings.", "", "## Reading (computed from the table)", "",
              *reading(rows, ref_s, floor)]
    lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.out:
        tmp = args.out.with_suffix(".md.tmp")
        tmp.write_text(text)
        figure(rows, args.out.with_suffix(".png"))
        tmp.replace(args.out)


if __name__ == "__main__":
    main()
