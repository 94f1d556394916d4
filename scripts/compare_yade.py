"""cdem against YADE's concrete model (CpmMat) on the same uniaxial compression of the same
bonded sphere packing (issue 27, acceptance 3): ms a step, steps to the peak, wall time
to the peak, E_M and the peak of both.

    python scripts/compare_yade.py [--n 5000] [--seed 0] [--threads 2] [--velocity 2e-4]
        [--dt 0.1 0.2] [--ramp-time 0] [-o docs/compare_yade.md]
                                           # packs, runs both, writes data and report
    python scripts/compare_yade.py --report   # the report from docs/data/yade/compare.json

Installs nothing: YADE is Debian's package (``apt-get install yade``), run as ``yade -n
-x -j THREADS scripts/yade_cpm.py`` with its input and output in JSON files. Time it on
an idle machine: the two codes run one after the other, each on ``--threads`` threads.

The experiment: ``cdem.prep.packing3d.pack_spheres`` (n spheres, phi 0.56, H/W 2, the
seed), then
- cdem: ``compress3d`` (the 2D benchmark's paste: E 1, nu 0.25, sigma_r 5e-3, R/r 1, the
  diameter section, the full Delaunay network; friction 0.3 / 0.5, at each ``--dt``
  (default 0.1) one after the other, the top platen at ``--velocity``, its speed rising
  over ``--ramp-time``; the first dt is the reference the others' E_M and peak are
  compared with, on the same packing);
- YADE: the same spheres (density 1, the unit of cdem's masses), CpmMat with young 1,
  poisson 0.25, ``sigmaT`` 5e-3, ``epsCrackOnset`` 5e-3 (cdem's breaking strain sigma_r /
  E), ``relDuctility`` 1, friction 0.3, its own bonding (spheres within 1.5 times their
  radii sum at the first step), ``UniaxialStrainer`` on both end layers at the same strain
  rate (``velocity / H``), its explicit step (0.8 x the P-wave step), damping 0.4.
The laws differ (cdem: three spring-dashpots a pair that break in tension or shear,
rigid contacts under NSCD; CpmMat: one damage law a link, explicit penalty contacts), so
the moduli and strengths need not agree: the report says why they differ. ``E_M`` of
both here: the secant slope between 10 % and 50 % of the peak (cdem's own fit, in its
summary, is also given).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "data" / "yade" / "compare.json"
PHI, ASPECT = 0.56, 2.0
RATIO_MAX = 0.2   # issue 27: cdem's wall time to the peak at most 1/5 of YADE's
CPM = {"young": 1.0, "poisson": 0.25, "sigma_t": 5e-3, "eps_crack_onset": 5e-3,
       "rel_ductility": 1.0, "friction": 0.3, "density": 1.0, "damping": 0.4,
       "dt_safety": 0.8, "int_radius": 1.5, "stop_fraction": 0.3}


def peak_row(stress, bottom=None):
    """The peak's row: the largest stress over the rows where the bottom platen carries at
    least half the top's load (2D's quasi-static rows: the top platen's start-up load is
    no peak), all rows when there is no bottom column (YADE's strainer: one mean)."""
    from cdem.experiments.uniaxial import QUASI_STATIC_SHARE

    stress = np.asarray(stress)
    if bottom is None:
        return int(np.argmax(stress))
    ok = np.asarray(bottom) >= QUASI_STATIC_SHARE * stress
    return int(np.flatnonzero(ok)[np.argmax(stress[ok])]) if ok.any() else int(np.argmax(stress))


def secant_modulus(strain, stress, k):
    """The slope of the stress against the strain between 10 % and 50 % of the peak at
    row ``k`` (the rows up to it)."""
    strain, stress = np.asarray(strain), np.asarray(stress)
    s, e = stress[:k + 1], strain[:k + 1]
    m = (s >= 0.1 * stress[k]) & (s <= 0.5 * stress[k])
    if m.sum() < 2:
        return float("nan")
    return float(np.polyfit(e[m], s[m], 1)[0])


def run_cdem(packed, velocity, threads, record_every, dt=0.1, ramp_time=0.0):
    import numba

    from cdem.engine.laws.cohesion import CohesionParams
    from cdem.experiments.uniaxial3d import compress3d

    numba.set_num_threads(threads)
    stamps = []
    start = {}

    def snap(scene, step):   # the first call: bonded, the loading starts
        start.setdefault("t", time.perf_counter())

    rows, s = compress3d(packed, CohesionParams(E=1.0, nu=0.25, sigma_r=5e-3, R_over_r=1.0),
                         velocity=velocity, seed=0, displacement="paper",
                         record_every=record_every, dt=dt, ramp_time=ramp_time,
                         progress=lambda row: stamps.append(time.perf_counter()),
                         on_snapshot=snap, snapshot_every=10 ** 9)
    k = peak_row(rows.stress_top, rows.stress_bottom)
    wall = [t - start["t"] for t in stamps]
    return {"threads": threads, "steps": int(rows.step.iloc[-1]),
            "ms_per_step": 1e3 * wall[-1] / int(rows.step.iloc[-1]),
            "steps_to_peak": int(rows.step.iloc[k]), "wall_to_peak_s": wall[k],
            "peak": float(rows.stress_top.iloc[k]), "peak_strain": float(rows.strain.iloc[k]),
            "E_M_secant": secant_modulus(rows.strain, rows.stress_top, k),
            "E_M_fit": s["E_M"], "interactions": s["n_interactions"],
            "dt": dt, "ramp_time": ramp_time,
            "curve": rows[["step", "strain", "stress_top"]].to_numpy().tolist()}


def run_yade(packed, velocity, threads, record_every, eps_max):
    yade = shutil.which("yade")
    if yade is None:
        raise SystemExit("compare_yade: no `yade` on PATH (Debian: apt-get install yade)")
    height = packed.box[5]
    params = {**CPM, "centres": packed.positions.tolist(), "radii": packed.radii.tolist(),
              "strain_rate": velocity / height, "record_every": record_every,
              "eps_max": eps_max}
    with tempfile.TemporaryDirectory() as d:
        src, dst = Path(d) / "in.json", Path(d) / "out.json"
        src.write_text(json.dumps(params))
        env = {**os.environ, "CDEM_YADE_IN": str(src), "CDEM_YADE_OUT": str(dst),
               "OMP_NUM_THREADS": str(threads)}
        done = subprocess.run([yade, "-n", "-x", "-j", str(threads),
                               str(ROOT / "scripts" / "yade_cpm.py")], env=env,
                              capture_output=True, text=True)
        if done.returncode != 0 or not dst.exists():
            raise SystemExit(f"compare_yade: yade failed:\n{done.stdout[-2000:]}"
                             f"\n{done.stderr[-2000:]}")
        out = json.loads(dst.read_text())
        version = subprocess.run([yade, "-v"], capture_output=True, text=True).stdout.strip()
    rows = np.array(out["rows"])
    k = peak_row(rows[:, 2])
    wall = np.cumsum(out["chunk_s"])
    steps = int(rows[-1, 0])
    return {"threads": threads, "version": version.splitlines()[-1] if version else "",
            "steps": steps, "ms_per_step": 1e3 * float(wall[-1]) / steps,
            "steps_to_peak": int(rows[k, 0]), "wall_to_peak_s": float(wall[k]),
            "peak": float(rows[k, 2]), "peak_strain": float(rows[k, 1]),
            "E_M_secant": secant_modulus(rows[:, 1], rows[:, 2], k), "bonds": out["bonds"],
            "dt": out["dt"], "reached_eps_max": bool(k == len(rows) - 1),
            "curve": rows.tolist()}


def repeats_section(folder: Path) -> list[str]:
    """The report's lines on every committed run in ``folder`` (``compare.json`` and its
    repeats ``compare-*.json``, each a whole run of both codes on the idle machine): a row
    per run, and the median over them of cdem's wall time to the peak over YADE's at each
    dt (the runs' spread is the machine's: the same packing and steps in each)."""
    def order(f):
        tail = f.stem.removeprefix("compare").lstrip("-")
        return int(tail) if tail.isdigit() else (0 if not tail else 10 ** 9)

    runs = [(f.name, json.loads(f.read_text())) for f in sorted(folder.glob("compare*.json"),
                                                               key=order)]
    for _, d in runs:
        d["cdem"] = d["cdem"] if isinstance(d["cdem"], list) else [d["cdem"]]
    if len(runs) < 2:
        return []
    dts = sorted({r["dt"] for _, d in runs for r in d["cdem"]})
    where = folder.resolve()
    where = where.relative_to(ROOT) if where.is_relative_to(ROOT) else where
    lines = [f"Every run of both codes (`{where}/compare*.json`, {len(runs)} runs, the "
             "two codes one after the other in each):", "",
             "| run | commit | date | YADE wall to the peak (s) | " + " | ".join(
                 f"cdem at dt {dt:g} (s) | over YADE's" for dt in dts) + " |",
             "|---|---|---|---|" + "---|---|" * len(dts)]
    ratios = {dt: [] for dt in dts}
    yw = [d["yade"]["wall_to_peak_s"] for _, d in runs]
    for name, d in runs:
        y = d["yade"]["wall_to_peak_s"]
        cells = []
        for dt in dts:
            r = [c for c in d["cdem"] if c["dt"] == dt]
            if r:
                ratios[dt].append(r[0]["wall_to_peak_s"] / y)
                cells.append(f"{r[0]['wall_to_peak_s']:.1f} | {ratios[dt][-1]:.3f}")
            else:
                cells.append("- | -")
        lines.append(f"| {name} | {d['commit']} | {d['date']} | {y:.1f} | "
                     + " | ".join(cells) + " |")
    lines += ["", "The median over the runs of cdem's wall time to the peak over YADE's: "
              + ", ".join(f"{np.median(v):.3f} at dt {dt:g} ({len(v)} runs, "
                          f"{min(v):.3f}-{max(v):.3f})" for dt, v in ratios.items() if v)
              + f"; the acceptance's {RATIO_MAX:g} " + ", ".join(
                  f"{'holds' if np.median(v) <= RATIO_MAX else 'misses'} at dt {dt:g} "
                  f"({sum(x > RATIO_MAX for x in v)} run(s) above it)"
                  for dt, v in ratios.items() if v)
              + f". YADE's wall time on the same steps varies by {max(yw) / min(yw):.2f}x "
              f"between runs ({min(yw):.0f}-{max(yw):.0f} s: the host's speed); the ratio "
              + ", ".join(f"by {max(v) / min(v):.2f}x at dt {dt:g}" for dt, v in ratios.items()
                          if v) + ".", "", "The runs' commands:", ""]
    lines += [f"- {name}: `{d.get('command', '?')}`" for name, d in runs] + [""]
    return lines


def report(data: dict, path: Path, folder: Path = DATA.parent) -> None:
    runs = data["cdem"] if isinstance(data["cdem"], list) else [data["cdem"]]
    c, y = runs[0], data["yade"]
    ramps = sorted({r.get("ramp_time", 0.0) for r in runs})
    ramp = ("at full speed from the first step" if ramps == [0.0] else
            "its speed rising linearly over the first " + " / ".join(f"{v:g}" for v in ramps)
            + " t0")
    lines = [
        "# cdem against YADE (CpmMat) on a uniaxial compression of bonded spheres", "",
        f"Generated by `python scripts/compare_yade.py --report` at commit {commit()} from "
        f"`docs/data/yade/compare.json` (the runs: `{data['command']}` at commit "
        f"{data['commit']}, {data['date']}; {data['machine']}). {data['n']} spheres "
        f"(`pack_spheres`, phi {PHI}, H/W {ASPECT}, seed {data['seed']}), the same strain "
        f"rate {data['strain_rate']:.3g} / t0 (cdem's top platen at {data['velocity']:g} "
        f"d/t0, {ramp}; YADE's strainer gives the grains the strain's linear velocity profile "
        f"at its start, `setSpeeds`), all on "
        f"{c['threads']} thread(s), one after the other. {y['version']}.",
        "",
        "| code | links | dt (t0) | ms / step | steps to the peak | wall time to the peak (s) "
        "| E_M (secant, 10-50 % of the peak) | peak | peak strain | wall time to the peak "
        "over YADE's |",
        "|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(
            f"| cdem | {r['interactions']} interactions ({r['interactions'] // 3} pairs) | "
            f"{r['dt']:g} | {r['ms_per_step']:.2f} | {r['steps_to_peak']} | "
            f"{r['wall_to_peak_s']:.1f} | {r['E_M_secant']:.3f} (its fit: {r['E_M_fit']:.3f}) "
            f"| {r['peak']:.5f} | {r['peak_strain']:.5f} | "
            f"{r['wall_to_peak_s'] / y['wall_to_peak_s']:.3f} |")
    lines += [
        f"| YADE CpmMat | {y['bonds']} links | {y['dt']:.3g} | {y['ms_per_step']:.2f} | "
        f"{y['steps_to_peak']} | {y['wall_to_peak_s']:.1f} | {y['E_M_secant']:.3f} | "
        f"{y['peak']:.5f} | {y['peak_strain']:.5f} | 1 |", ""]
    for r in runs[1:]:
        lines.append(f"cdem at dt {r['dt']:g} against dt {c['dt']:g} on the same packing: "
                     f"E_M (its fit) {r['E_M_fit'] / c['E_M_fit'] - 1:+.2%}, the peak "
                     f"{r['peak'] / c['peak'] - 1:+.2%}, its strain "
                     f"{r['peak_strain'] / c['peak_strain'] - 1:+.2%}; the time step's "
                     "error over two packings of 2000 spheres is in docs/study-3d-dt.md.")
    if len(runs) > 1:
        lines.append("")
    lines += [
        "Wall time to the peak, cdem over YADE (the acceptance: at most 0.2): " + ", ".join(
            f"{r['wall_to_peak_s'] / y['wall_to_peak_s']:.3f} at dt {r['dt']:g}"
            for r in runs) + ". Per link and step: cdem " + ", ".join(
            f"{1e3 * r['ms_per_step'] / r['interactions']:.3f} us an interaction at dt "
            f"{r['dt']:g}" for r in runs) + f"; YADE "
        f"{1e3 * y['ms_per_step'] / y['bonds']:.3f} us a link.", ""]
    lines += repeats_section(folder)
    if y["reached_eps_max"]:
        lines += [f"YADE's stress still rose at its strain limit ({y['peak_strain']:.4f}): "
                  "its 'peak' is the last row, not a failure.", ""]
    lines += [
        "Why the numbers differ: cdem's pairs carry three springs at the cohesion points "
        "with k_n = E S / l0 over the diameter section, break at the paper's tension and "
        "shear thresholds and leave rigid frictional contacts solved by Gauss-Seidel; "
        "CpmMat's links are one central-and-shear spring a pair (its stiffness from young "
        "and the contact area), soften by a damage law in tension and keep a frictional "
        "plasticity in compression, so that its compressive strength is many times its "
        "tensile strength; YADE's step is explicit (its P-wave limit), cdem's is "
        "implicit in the bonds and non-smooth in the contacts.", ""]
    path.write_text("\n".join(lines))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--velocity", type=float, default=2e-4)
    ap.add_argument("--record-every", type=int, default=100)
    ap.add_argument("--dt", type=float, nargs="+", default=[0.1],
                    help="cdem's steps, one run each; the first is the reference")
    ap.add_argument("--ramp-time", type=float, default=0.0,
                    help="cdem's platen speed rises linearly over this time [t0]")
    ap.add_argument("--yade-eps-max", type=float, default=0.1)
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("-o", "--out", default=str(ROOT / "docs" / "compare_yade.md"))
    args = ap.parse_args(argv)
    data_path = Path(args.data)
    if not args.report:
        from cdem.prep.packing3d import pack_spheres

        packed = pack_spheres(args.n, PHI, aspect_ratio=ASPECT, seed=args.seed)
        c = []
        for dt in args.dt:
            c.append(run_cdem(packed, args.velocity, args.threads, args.record_every, dt,
                              args.ramp_time))
            print(f"cdem at dt {dt:g}: {c[-1]['ms_per_step']:.2f} ms a step, peak at step "
                  f"{c[-1]['steps_to_peak']} after {c[-1]['wall_to_peak_s']:.1f} s",
                  flush=True)
        y = run_yade(packed, args.velocity, args.threads, args.record_every,
                     args.yade_eps_max)
        print(f"yade: {y['ms_per_step']:.2f} ms a step, peak at step {y['steps_to_peak']} "
              f"after {y['wall_to_peak_s']:.1f} s", flush=True)
        data = {"n": args.n, "seed": args.seed, "velocity": args.velocity,
                "strain_rate": args.velocity / packed.box[5], "cdem": c, "yade": y,
                "commit": commit(), "date": time.strftime("%Y-%m-%d"),
                "machine": f"{os.cpu_count()} cores",
                "command": "python scripts/compare_yade.py " + " ".join(argv or sys.argv[1:])}
        data_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = data_path.with_suffix(".json.part")
        tmp.write_text(json.dumps(data, indent=1))
        tmp.replace(data_path)
    report(json.loads(data_path.read_text()), Path(args.out), data_path.parent)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
