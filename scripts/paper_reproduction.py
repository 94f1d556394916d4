"""docs/paper-reproduction.md: the paper's material and its five studies at full size
(issue 16), each beside the paper's statement, with figures and computed verdicts.

Reads the sweep directories made by ``cdem sweep configs/paper/<study>.yml -o
RUNS/paper/<study>`` (5000 grains) and ``cdem sweep configs/paper/size1000/<study>.yml -o
RUNS/size1000/<study>`` (1000 grains, the four readings of phi and the paste section):

    for s in benchmark-seeds readings phi coordination friction rotation strength; do
        cdem sweep configs/paper/$s.yml -o runs/paper/$s; done
    for s in phi friction rotation strength coordination; do
        cdem sweep configs/paper/size1000/$s.yml -o runs/size1000/$s; done
    python scripts/paper_reproduction.py --runs runs --runs-commit COMMIT

The first pass (``configs/paper/first-pass/``: reduced grids, each study sharing the
benchmark's point, seed 1, through ``--reuse``) is read with ``--first-pass``:

    F=configs/paper/first-pass; R=runs/paper
    cdem sweep $F/bench-s1.yml -o $R/bench-s1
    cdem sweep $F/bench-s02.yml -o $R/bench-s02
    for s in strength coordination readings-dv friction-hi phi; do
        cdem sweep $F/$s.yml -o $R/$s --reuse $R/bench-s1; done
    cdem sweep $F/rotation-radius.yml -o $R/rotation --reuse $R/bench-s1
    cdem sweep $F/friction-lo.yml -o $R/friction-lo --reuse $R/phi
    cdem sweep $F/readings-gr.yml -o $R/readings-gr
    cdem sweep $F/size1000-phi.yml -o runs/size1000/phi
    # the second pass (middle points, rotation on section diameter, strength at V_c
    # scaled with sigma_r, z = 5, 4, 3)
    for s in rotation-diameter strength-qs coordination-z5; do
        cdem sweep $F/$s.yml -o $R/$s --reuse $R/bench-s1; done
    cdem sweep $F/phi-mid.yml -o $R/phi-mid
    cdem sweep $F/coordination-mid.yml -o $R/coordination-mid
    cdem sweep $F/friction-mid.yml -o $R/friction-mid --reuse $R/bench-s1 --reuse $R/phi
    cdem sweep $F/friction-lo-mid.yml -o $R/friction-lo-mid --reuse $R/phi
    python scripts/paper_reproduction.py --runs runs --first-pass --runs-commit COMMIT

A study may also be read from more than one directory (``--extra phi=DIR``: runs of the
same grid run again, say with a larger ``max_steps``); a grid point run more than once
counts once, preferring a run that reached its stop (eps_max or the post-peak stop) to
one stopped at ``max_steps``. Every criterion is computed from the runs; a study with
runs missing says how many. Figures go to ``docs/figures/paper/``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from _git import commit  # noqa: E402

from cdem import __version__
from cdem.analysis.behaviour import (
    breakage_positions,
    curve_behaviour,
    diagonal_concentration,
    localisation,
    run_behaviour,
)
from cdem.plot import curves_figure, metric_figure

ROOT = Path(__file__).resolve().parent.parent
SECTIONS = ("packing", "cohesion", "contact", "solver", "compression")
READING = ["packing.phi_basis", "cohesion.section"]
CHOSEN = ("disc", "diameter")  # the defaults (docs/packing.md)
# The rotation study's other section (its first pass, RUNS/paper/rotation): the evidence
# against it. At R/r = 1 both sections are the same expression, so the benchmark's runs
# (section radius, the first pass) stand for the chosen one there.
OTHER_SECTION = "radius"
# The paper's platen speed [d / t0]; the strength study is also run with it scaled.
PAPER_VC = 2e-5

# The acceptance of issue 16, as numbers.
TOUCH_START, TOUCH_HALF = 0.04, 0.05
PLATEN_PER_D, PLATEN_RATIO = 0.7, 2.0 / 3.0
R2_MIN, BROKEN_HALF_MAX = 0.995, 0.001
NU_RANGE = (0.14, 0.21)
MISMATCH_MAX = 0.02
CV_E_MAX, CV_PEAK_MAX = 0.05, 0.10
PHI_GAIN = (0.20, 0.60)
Z_R2 = 0.95
FRICTION_E_MAX = 0.04
ROTATION_GAIN = (0.10, 0.30)
STRENGTH_E_SPREAD, STRENGTH_PEAK_SPREAD = 0.03, 0.15
# A sharp drop: the stress falls by more than this share of the peak after it.
SHARP_DROP = 0.5
# "Falls to near zero after the peak": the post-peak minimum at most this share of the peak.
NEAR_ZERO = 0.1
# "Diagonal bands": breakages on the diagonals at least this many times as dense as evenly.
DIAGONAL_MIN = 1.5

# The first pass's sweep directories (configs/paper/first-pass/) by study.
FIRST_PASS = (("benchmark-seeds", "bench-s1"), ("benchmark-seeds", "bench-s02"),
              ("friction", "friction-lo"), ("friction", "friction-hi"),
              ("readings", "readings-dv"), ("readings", "readings-gr"),
              # the second pass (2026-12-22, commit 7a4ebde): the middle points, and the
              # rotation study on section diameter (its R/r = 1 is the benchmark's point)
              ("phi", "phi-mid"), ("strength", "strength-qs"), ("friction", "friction-mid"),
              ("friction", "friction-lo-mid"), ("friction", "phi"),
              ("coordination", "coordination-mid"),
              ("coordination", "coordination-z5"),
              ("coordination", "bench-s1"), ("rotation", "rotation-diameter"),
              ("rotation", "bench-s1"))

STUDIES = {  # study: (x key, the paper's statement)
    "phi": ("packing.phi", "E_M grows with phi, by up to 40 % from 0.60 to 0.84"),
    "coordination": ("cohesion.z", "E_M falls linearly with z; the peak falls with z; the "
                     "secondary peaks shrink with z; cracks are more diffuse at small z"),
    "friction": ("contact.mu_pp", "friction changes E_M by less than 4 %, more at higher "
                 "phi; nu_M 0.145-0.2, higher at higher phi and smaller mu; at 0.84, mu = 0 "
                 "falls to near zero after the peak, mu = 0.3 shows secondary peaks"),
    "rotation": ("cohesion.R_over_r", "E_M grows with R/r by about 20 %, levelling off "
                 "above 1"),
    "strength": ("cohesion.sigma_r", "peak stress and strain scale with sigma_r, E_M does "
                 "not change; no secondary peaks at sigma_r = 2e-4"),
}
EXPECTED = {"phi": 6, "coordination": 4, "friction": 15, "rotation": 5, "strength": 5}


# -- reading the sweeps -------------------------------------------------------------------

# Keys that only say how far a run goes: a grid point run again further (a larger
# max_steps, no post-peak stop) is the same point.
RUN_LENGTH_KEYS = ("compression.max_steps", "compression.stop_fraction",
                   "compression.eps_max")


def study_rows(dirs: list[Path]) -> pd.DataFrame:
    """The ok runs of the sweep directories ``dirs`` with a ``run_dir`` column; a grid
    point run more than once (up to :data:`RUN_LENGTH_KEYS`) counts once: a run that
    reached its stop over one stopped at max_steps, then the longest."""
    frames = []
    for d in dirs:
        if not (d / "results.csv").is_file():
            continue
        df = pd.read_csv(d / "results.csv")
        df = df[df.status == "ok"].copy()
        df["run_dir"] = [str(d / "runs" / r) for r in df.run_id]
        frames.append(df)
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    _fill_from_specs(df)
    keys = [c for c in df.columns if "." in c and c.split(".")[0] in SECTIONS
            and c not in RUN_LENGTH_KEYS] + ["seed"]
    keys = [k for k in keys if df[k].notna().all()]
    df["_rank"] = (df.stop_reason != "max_steps").astype(int)
    df = df.sort_values(["_rank", "steps"], kind="stable").drop_duplicates(subset=keys,
                                                                           keep="last")
    return df.drop(columns="_rank").reset_index(drop=True)


# Keys a study's table needs even where a sweep did not grid them (a study read from
# another study's point, e.g. the benchmark's R/r = 1 in the rotation study).
SPEC_KEYS = ("packing.phi", "packing.phi_basis", "cohesion.section", "cohesion.R_over_r",
             "cohesion.z", "cohesion.sigma_r", "contact.mu_pp", "compression.velocity")


def _resolved(run_dir: str) -> dict:
    import h5py

    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        return yaml.safe_load(f["parameters/spec_yaml"][()].decode())


def _fill_from_specs(df: pd.DataFrame) -> None:
    """Fill the :data:`SPEC_KEYS` a row's sweep did not grid from its run's resolved spec
    (``run.h5 /parameters/spec_yaml``), in place."""
    for key in SPEC_KEYS:
        section, name = key.split(".")
        if key not in df.columns:
            df[key] = None
        missing = df[key].isna()
        if missing.any():
            df.loc[missing, key] = [_resolved(r)[section][name] for r in df.run_dir[missing]]
        if name not in ("phi_basis", "section"):  # numbers stay numbers after the fill
            df[key] = pd.to_numeric(df[key])
    # radius at R/r = 1 is the chosen diameter, the same expression (S = 2 r_min / n_pts;
    # tests/regression/test_compress.py): the runs made with it count as diameter's
    same = (df["cohesion.section"] == "radius") & np.isclose(df["cohesion.R_over_r"], 1.0)
    df.loc[same, "cohesion.section"] = CHOSEN[1]


def with_curves(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with the post-peak measures of :func:`curve_behaviour` of each run."""
    rows = []
    for run in df.run_dir:
        table = pd.read_csv(Path(run) / "stress_strain.csv")
        rows.append(curve_behaviour(table))
    extra = pd.DataFrame(rows, index=df.index)
    return pd.concat([df, extra[[c for c in extra.columns if c not in df.columns]]], axis=1)


# -- verdicts --------------------------------------------------------------------------------

def _all(oks) -> bool | None:
    """False if any is False, else None if any is unknown, else True."""
    if any(ok is False for ok in oks):
        return False
    return None if any(ok is None for ok in oks) else True


def mark(ok: bool | None | str) -> str:
    if ok == "info":  # a measured reading beside the criteria, not one of them
        return "-"
    return "pending" if ok is None else ("**holds**" if ok else "**misses**")


def pct(v: float) -> str:
    return f"{100 * v:+.1f} %"


def gain(df, x, y="E_M"):
    d = df.sort_values(x)
    return float(d[y].iloc[-1] / d[y].iloc[0] - 1.0)


def monotonic(values) -> bool:
    v = np.asarray(values, float)
    return bool(np.all(np.diff(v) > 0) or np.all(np.diff(v) < 0))


def spread(values) -> float:
    v = np.asarray(values, float)
    return float((v.max() - v.min()) / v.mean())


def secondary(run, expected: int) -> tuple[str, bool | None]:
    """(measured, holds) of "secondary peaks" (``expected`` 1: some, 0: none) for one
    run; not observed (None) when the post-peak stop ended the run."""
    n, amp = int(run.secondary_peaks), float(run.secondary_amplitude)
    if run.stop_reason == "post_peak":
        return f"not observed: the run stopped at the post-peak stop ({n} before)", None
    return f"{n} (largest rise {amp:.1%} of the peak)", (n >= 1) if expected else (n == 0)


def verdicts(study: str, df: pd.DataFrame) -> list[tuple[str, str, bool | None]]:
    """(criterion, measured, holds) rows of one study's runs."""
    x = STUDIES[study][0]
    if df.empty:
        return [("runs", "none finished", None)]
    d = df.sort_values(x)
    out = []
    complete = len(d) >= EXPECTED[study]
    if not complete:
        out.append(("runs", f"{len(d)} of {EXPECTED[study]} finished", None))
    if study == "phi":
        g = gain(d, x)
        out.append(("E_M grows monotonically", ", ".join(f"{v:.3f}" for v in d.E_M),
                    bool(np.all(np.diff(d.E_M) > 0)) if len(d) >= 2 else None))
        out.append((f"gain 0.60 -> 0.84 in {PHI_GAIN[0]:.0%}-{PHI_GAIN[1]:.0%}", pct(g),
                    PHI_GAIN[0] <= g <= PHI_GAIN[1] if complete else None))
    elif study == "coordination":
        z, e = d[x].to_numpy(float), d.E_M.to_numpy(float)
        if len(d) >= 3:
            a, b = np.polyfit(z, e, 1)
            r2 = 1 - np.sum((e - (a * z + b)) ** 2) / np.sum((e - e.mean()) ** 2)
            out.append((f"E_M linear in z, R^2 >= {Z_R2}", f"slope {a:.3f} per unit z, "
                        f"R^2 {r2:.3f}", bool(r2 >= Z_R2) if complete else None))
        out.append(("the peak lower at lower z", ", ".join(f"{v:.2e}" for v in d.peak_stress),
                    bool(np.all(np.diff(d.peak_stress) > 0))))
        out.append(("secondary-peak amplitude falls with z",
                    ", ".join(f"{v:.3f}" for v in d.secondary_amplitude),
                    bool(np.all(np.diff(d.secondary_amplitude) > 0))))
        out.append(("less localised cracks at small z (densest 10 % of cells' share)",
                    ", ".join(f"{v:.2f}" for v in d.localisation),
                    bool(np.all(np.diff(d.localisation) > 0))))
    elif study == "friction":
        for phi, g in d.groupby("packing.phi"):
            g = g.sort_values(x)
            base = g[g[x] == 0.0]
            if base.empty:
                out.append((f"phi {phi:g}: E_M / E_M(mu 0) within {FRICTION_E_MAX:.0%}",
                            "no mu = 0 run yet", None))
                continue
            r = g.E_M.to_numpy() / float(base.E_M.iloc[0])
            dev = float(np.max(np.abs(r - 1)))
            out.append((f"phi {phi:g}: E_M / E_M(mu 0) within {FRICTION_E_MAX:.0%}",
                        ", ".join(f"{v:.3f}" for v in r), dev <= FRICTION_E_MAX))
        devs = [float(np.max(np.abs(g.E_M / g[g[x] == 0].E_M.iloc[0] - 1)))
                for _, g in d.groupby("packing.phi") if (g[x] == 0).any()]
        if len(devs) >= 2:
            out.append(("the friction effect larger at higher phi",
                        ", ".join(f"{v:.1%}" for v in devs), monotonic(devs) and
                        devs[-1] > devs[0]))
        nu = d.nu_M.to_numpy(float)
        out.append((f"nu_M within {NU_RANGE[0]}-{NU_RANGE[1]}",
                    f"{nu.min():.3f}-{nu.max():.3f}",
                    bool(np.all((nu >= NU_RANGE[0]) & (nu <= NU_RANGE[1])))))
        means = d.groupby("packing.phi").nu_M.mean()
        out.append(("nu_M higher at higher phi (mean over mu)",
                    ", ".join(f"{p:g}: {v:.3f}" for p, v in means.items()),
                    bool(np.all(np.diff(means.to_numpy()) > 0))))
        slopes = {p: np.polyfit(g[x], g.nu_M, 1)[0] for p, g in d.groupby("packing.phi")
                  if len(g) >= 2}
        out.append(("nu_M higher at smaller mu (slope of nu_M in mu, per phi)",
                    ", ".join(f"{p:g}: {v:+.3f}" for p, v in slopes.items()),
                    bool(all(v < 0 for v in slopes.values()))))
        dense = d[np.isclose(d["packing.phi"], 0.84)]
        for mu, check in ((0.0, "near_zero"), (0.3, "secondary")):
            r = dense[np.isclose(dense[x], mu)]
            if r.empty:
                name = (f"phi 0.84, mu 0: the stress falls near zero after the peak (its "
                        f"minimum / peak <= {NEAR_ZERO})" if check == "near_zero"
                        else "phi 0.84, mu 0.3: secondary peaks")
                out.append((name, "not run yet", None))
            elif check == "near_zero":
                v = 1.0 - float(r.drop_after_peak.iloc[0])
                out.append((f"phi 0.84, mu 0: the stress falls near zero after the peak "
                            f"(its minimum / peak <= {NEAR_ZERO})", f"{v:.3f}", v <= NEAR_ZERO))
            else:
                out.append(("phi 0.84, mu 0.3: secondary peaks", *secondary(r.iloc[0], 1)))
    elif study == "rotation":
        e = d.set_index(x).E_M
        g = gain(d, x)
        first = float(e.index.min())
        out.append((f"E_M gain R/r {first:g} -> {float(e.index.max()):g} in "
                    f"{ROTATION_GAIN[0]:.0%}-{ROTATION_GAIN[1]:.0%} (the paper's from 0 to 2)",
                    pct(g), ROTATION_GAIN[0] <= g <= ROTATION_GAIN[1] if complete else None))
        if first < 1.0 and {1.0, 2.0} <= set(e.index):
            lo, hi = e[1.0] - e[first], e[2.0] - e[1.0]
            out.append(("most of it below R/r = 1", f"{first:g} -> 1: {lo:+.3f}, 1 -> 2: "
                        f"{hi:+.3f}", bool(lo > hi)))
        if 1.0 in e.index:
            out.append(("reading: E_M / E_M(R/r = 1) against R/r",
                        ", ".join(f"{v:g}: {e[v] / e[1.0]:.2f}" for v in e.index), "info"))
    elif study == "strength":
        s = spread(d.E_M)
        out.append((f"E_M the same within {STRENGTH_E_SPREAD:.0%} ((max - min) / mean)",
                    f"{s:.1%}", s <= STRENGTH_E_SPREAD))
        ratio = d.peak_stress / d[x]
        s = spread(ratio)
        out.append((f"peak / sigma_r constant within {STRENGTH_PEAK_SPREAD:.0%}",
                    ", ".join(f"{v:.3f}" for v in ratio) + f" (spread {s:.1%})",
                    s <= STRENGTH_PEAK_SPREAD))
        low = d[np.isclose(d[x], 2e-4)]
        if len(low):
            out.append(("no secondary peaks at 2e-4", *secondary(low.iloc[0], 0)))
        # Why E_M can differ: the platen starts at V_c at once and the top platen reads
        # the elastic wave's stress (rho c V_c) before the bottom feels anything; the
        # fit's rows (10-50 % of the peak) hold it when that is a sizeable share.
        jumps = [start_jump(Path(r)) for r in d.run_dir]
        out.append(("reading: the top platen's stress at the first row, the bottom's 0: "
                    "the start's elastic wave, as a share of the peak",
                    ", ".join(f"{v:g}: {j:.1%}" for v, j in zip(d[x], jumps, strict=True)),
                    "info"))
        transits = [transits_to_peak(Path(r), e) for r, e in zip(d.run_dir, d.E_M, strict=True)]
        out.append(("reading: the loading time to the peak in elastic-wave transits of the "
                    "sample's height (t_peak sqrt(E_M / rho) / H0; a few is a dynamic test)",
                    ", ".join(f"{v:g}: {n:.1f}" for v, n in zip(d[x], transits, strict=True)),
                    "info"))
        # Contacts add stiffness as gaps close; a weaker paste peaks at a smaller strain,
        # before they close.
        touch = [run_behaviour(Path(r))["touching_half_peak"] for r in d.run_dir]
        out.append(("reading: pairs touching (gap < 1e-4 d) at half the peak, share of the "
                    "interactions", ", ".join(f"{v:g}: {t:.2%}" for v, t in
                                              zip(d[x], touch, strict=True)), "info"))
    return out


def transits_to_peak(run_dir: Path, e_m: float) -> float:
    """The loading time to the peak over the time an elastic wave takes to cross the
    sample's height, ``t_peak sqrt(E_M / rho) / H0``: a few transits is a dynamic
    loading, whatever the platen's speed looks like against the grains.

    ``rho`` is the bulk density (the grains' density times their area fraction), ``H0``
    the initial height (the top platen moves at ``V_c``, the bottom one is fixed:
    ``H0 = V_c t / strain``)."""
    from cdem.io.sample import read_sample

    t = pd.read_csv(run_dir / "stress_strain.csv")
    smp = read_sample(run_dir / "sample.h5")
    spec = _resolved(str(run_dir))
    moving = t[t.strain > 0]
    h0 = float(spec["compression"]["velocity"] * moving.time.iloc[-1] / moving.strain.iloc[-1])
    rho = float(smp.density) * float(smp.attrs["phi"])
    mean = 0.5 * (t.stress_top + t.stress_bottom)
    t_peak = float(t.time[mean.idxmax()])
    return t_peak * np.sqrt(e_m / rho) / h0


def start_jump(run_dir: Path) -> float:
    """The top platen's stress at the first recorded row after the start, over the
    peak stress (mean of both platens) of the run."""
    t = pd.read_csv(run_dir / "stress_strain.csv")
    first = t[t.step > 0].iloc[0]
    peak = (0.5 * (t.stress_top + t.stress_bottom)).max()
    return float(first.stress_top / peak)


# -- the benchmark ------------------------------------------------------------------------

def benchmark_rows(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for rec in df.sort_values("seed").to_dict("records"):
        b = run_behaviour(Path(rec["run_dir"]))
        b["seed"] = int(rec["seed"])
        b["diagonal"] = fracture(Path(rec["run_dir"]))[0]
        b["run_dir"] = rec["run_dir"]
        rows.append(b)
    return pd.DataFrame(rows)


def fracture(run_dir: Path, up_to_step: int | None = None) -> tuple[float, float]:
    """(diagonal concentration, localisation) of the run's breakages."""
    from cdem.io.sample import read_sample

    box = read_sample(run_dir / "sample.h5").box
    xy = breakage_positions(run_dir, up_to_step)
    return diagonal_concentration(xy, box), localisation(xy, box)


def benchmark_section(b: pd.DataFrame, figures: Path) -> list[str]:
    if b.empty:
        return ["No benchmark run has finished.", ""]
    lines = ["| seed | touching at the first row | at half the peak | platens (per d) "
             "bottom / top | E_M | R^2 | broken at half peak | nu_M | platen interval "
             "means, up to the peak | drop after the peak | secondary peaks | peak stress "
             "| breakages on the diagonals |", "|" + "---|" * 13]
    for r in b.to_dict("records"):
        lines.append(
            f"| {r['seed']} | {r['touching_start']:.2%} (step {r['touching_start_step']}) | "
            f"{r['touching_half_peak']:.2%} (step {r['touching_half_peak_step']}) | "
            f"{r['platen_bottom_per_d']:.2f} / {r['platen_top_per_d']:.2f} | "
            f"{r['E_M']:.4f} | {r['E_M_r2']:.5f} | {r['broken_fraction_half_peak']:.3%} | "
            f"{r['nu_M']:.3f} | {r['platen_mismatch_mean_pre_peak']:.2%} | "
            f"{r['drop_after_peak']:.0%} | {r['secondary_peaks']} | {r['peak_stress']:.5f} | "
            f"{r['diagonal']:.2f} x |")
    cv_e = float(b.E_M.std(ddof=1) / b.E_M.mean()) if len(b) > 1 else np.nan
    cv_p = float(b.peak_stress.std(ddof=1) / b.peak_stress.mean()) if len(b) > 1 else np.nan
    n3 = len(b) >= 3
    low = np.minimum(b.platen_bottom_per_d, b.platen_top_per_d)
    ratio = low / np.maximum(b.platen_bottom_per_d, b.platen_top_per_d)
    checks = [
        ("1. touching pairs <= 4 % of the interactions at the first row, <= 5 % at half "
         "the peak", f"{b.touching_start.max():.2%}, {b.touching_half_peak.max():.2%} "
         "(worst seed)", bool((b.touching_start <= TOUCH_START).all()
                              and (b.touching_half_peak <= TOUCH_HALF).all())),
        ("2. each platen on >= 0.7 grains per d, neither < 2/3 of the other",
         f"{low.min():.2f} per d, ratio {ratio.min():.2f} (worst)",
         bool((low >= PLATEN_PER_D).all() and (ratio >= PLATEN_RATIO).all())),
        ("3. R^2 >= 0.995", f"{b.E_M_r2.min():.5f} (lowest)", bool((b.E_M_r2 >= R2_MIN).all())),
        ("3. < 0.1 % broken at half the peak", f"{b.broken_fraction_half_peak.max():.3%}",
         bool((b.broken_fraction_half_peak < BROKEN_HALF_MAX).all())),
        ("3. nu_M within 0.14-0.21", f"{b.nu_M.min():.3f}-{b.nu_M.max():.3f}",
         bool(b.nu_M.between(*NU_RANGE).all())),
        ("3. platen interval means within 2 % of the peak, up to the peak",
         "; ".join(f"seed {r['seed']}: {r['platen_mismatch_mean_pre_peak']:.2%} at step "
                   f"{r['mismatch_step']} ({r['mismatch_stress_over_peak']:.0%} of the peak, "
                   f"{r['mismatch_broken_fraction']:.2%} broken)" for r in b.to_dict("records")),
         bool((b.platen_mismatch_mean_pre_peak <= MISMATCH_MAX).all())),
        ("3. a sharp drop after the peak (> 50 % of the peak), then secondary peaks",
         "; ".join(f"seed {r['seed']}: drop {r['drop_after_peak']:.0%}, then "
                   f"{secondary(pd.Series(r), 1)[0]}" for r in b.to_dict("records")),
         _all([(r["drop_after_peak"] > SHARP_DROP) and ok if ok is not None else None
               for r in b.to_dict("records") for ok in [secondary(pd.Series(r), 1)[1]]])),
        ("4. E_M coefficient of variation <= 5 %", f"{cv_e:.2%}",
         bool(cv_e <= CV_E_MAX) if n3 else None),
        ("4. peak stress coefficient of variation <= 10 %", f"{cv_p:.2%}",
         bool(cv_p <= CV_PEAK_MAX) if n3 else None),
        ("5. fracture: breakages on the diagonals >= 1.5 x as dense as evenly spread",
         ", ".join(f"{v:.2f} x" for v in b.diagonal), bool((b.diagonal >= DIAGONAL_MIN).all())),
    ]
    lines += ["", "| acceptance | measured | verdict |", "|---|---|---|"]
    lines += [f"| {c} | {m} | {mark(ok)} |" for c, m, ok in checks]
    fig = curves_figure(pd.DataFrame({"run_dir": b.run_dir, "run_id": b.seed.astype(str),
                                      "status": "ok", "seed": b.seed}))
    _save(fig, figures / "benchmark-curves.png")
    _save(breakage_figure(b.run_dir, [f"seed {s}" for s in b.seed], diagonals=True),
          figures / "benchmark-fracture.png")
    lines += ["", "![benchmark curves](figures/paper/benchmark-curves.png)", "",
              "![benchmark fracture](figures/paper/benchmark-fracture.png)", ""]
    return lines


def breakage_figure(run_dirs, titles, diagonals=False, up_to_step=None):
    """Where the interactions broke, one panel a run (the sample box drawn; its
    diagonals with ``diagonals``)."""
    from matplotlib.figure import Figure

    from cdem.io.sample import read_sample

    run_dirs = [Path(r) for r in run_dirs]
    fig = Figure(figsize=(3.2 * len(run_dirs), 4.2), layout="constrained")
    for k, (run, title) in enumerate(zip(run_dirs, titles, strict=True)):
        ax = fig.add_subplot(1, len(run_dirs), k + 1)
        x0, y0, x1, y1 = read_sample(run / "sample.h5").box
        xy = breakage_positions(run, up_to_step)
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.5", lw=0.8)
        if diagonals:
            ax.plot([x0, x1], [y0, y1], [x0, x1], [y1, y0], color="0.7", lw=0.6, ls="--")
        ax.scatter(xy[:, 0], xy[:, 1], s=0.5, color="tab:red")
        ax.set_title(f"{title}: {len(xy)} broken", fontsize="small")
        ax.set_aspect("equal")
        ax.set_xlim(x0 - 2, x1 + 2)
        ax.set_ylim(y0 - 2, y1 + 2)
        ax.set_xlabel("x (d)")
        ax.set_ylabel("y (d)")
    return fig


def _save(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


# -- the studies ------------------------------------------------------------------------------

def study_section(study: str, df: pd.DataFrame, figures: Path,
                  variant: str | None = None) -> list[str]:
    """A study's table, verdicts and figures; ``variant`` names a section other than the
    chosen one (its heading and figure names carry it)."""
    x, claim = STUDIES[study]
    name = study if variant is None else f"{study}-{variant}"
    heading = {None: study, "qs": f"{study}, V_c scaled with sigma_r (quasi-static)"}.get(
        variant, f"{study}, section {variant} (not chosen)")
    lines = [f"### {heading}", "", f"The paper: {claim}.", ""]
    if variant == "qs":
        lines += ["V_c = 2e-5 sigma_r / 5e-3 and eps_max = 0.008 sigma_r / 5e-3 "
                  "(`configs/paper/first-pass/strength-qs.yml`): every run takes the "
                  "benchmark's steps to its peak, and as many elastic-wave transits of the "
                  "sample. The paper's protocol, V_c = 2e-5 for every sigma_r, is the table "
                  "above.", ""]
    if variant == "radius":
        lines += ["Section radius takes S = 2 R / n_pts: the paste's section, so the bonds' "
                  "stiffness, grows in proportion to R, and R/r = 0 has no paste at all "
                  "(refused). The chosen section, diameter, is the same expression at "
                  "R/r = 1 and keeps S as R moves.", ""]
    if df.empty:
        return lines + ["No run has finished.", ""]
    df = with_curves(df)
    if study == "coordination":
        df["localisation"] = [fracture(Path(r))[1] for r in df.run_dir]
    cols = [x] + (["packing.phi"] if study == "friction" else []) + [
        "E_M", "E_M_r2", "nu_M", "peak_stress", "peak_strain", "secondary_peaks",
        "secondary_amplitude", "final_stress_over_peak", "steps", "stop_reason"]
    if study == "coordination":
        cols.insert(-2, "localisation")
    d = df.sort_values([c for c in ("packing.phi", x) if c in df.columns])
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in d[cols].to_dict("records"):
        lines.append("| " + " | ".join(_cell(r[c]) for c in cols) + " |")
    lines += ["", "| criterion | measured | verdict |", "|---|---|---|"]
    lines += [f"| {c} | {m} | {mark(ok)} |" for c, m, ok in verdicts(study, df)]
    hue = "packing.phi" if study == "friction" else None
    _save(metric_figure(df, x, "E_M", hue), figures / f"{name}-E_M.png")
    # friction: one colour a run, labelled by phi and mu (a hue would hide one of them)
    _save(curves_figure(df, hue=None if study == "friction" else x),
          figures / f"{name}-curves.png")
    lines += ["", f"![{name} E_M](figures/paper/{name}-E_M.png) "
              f"![{name} curves](figures/paper/{name}-curves.png)", ""]
    if study == "strength":  # curves an order of magnitude apart: each over its own peak
        fig = curves_figure(df, hue=x, normalise=True)
        fig.axes[0].set_xlim(0.0, 3.0)  # the loading, the peak and the drop
        _save(fig, figures / f"{name}-normalised.png")
        lines += [f"![{name} normalised curves](figures/paper/{name}-normalised.png)", ""]
    if study == "coordination":
        _save(breakage_figure(d.run_dir, [f"z = {v:g}" for v in d[x]]),
              figures / "coordination-broken.png")
        lines += ["![coordination broken maps](figures/paper/coordination-broken.png)", ""]
    return lines


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def readings_section(df5000: pd.DataFrame, small: dict[str, pd.DataFrame]) -> list[str]:
    lines = ["## The readings of phi and the paste section", ""]
    if not df5000.empty:
        cols = READING + ["E_M", "E_M_r2", "nu_M", "peak_stress", "peak_step", "steps",
                          "stop_reason"]
        lines += ["At 5000 grains, the benchmark's settings otherwise:", "",
                  "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for r in df5000.sort_values(READING)[cols].to_dict("records"):
            lines.append("| " + " | ".join(_cell(r[c]) for c in cols) + " |")
        lines.append("")
    for study, df in small.items():
        if df.empty or not set(READING) <= set(df.columns):
            continue
        rows = {}
        for reading, g in sorted(df.groupby(READING), key=lambda kv: kv[0] != CHOSEN):
            g = with_curves(g)
            if study == "coordination":
                g["localisation"] = [fracture(Path(r))[1] for r in g.run_dir]
            rows[reading] = {c: f"{m} {mark(ok)}" for c, m, ok in verdicts(study, g)}
        names = list(dict.fromkeys(c for v in rows.values() for c in v))
        lines += [f"At 1000 grains, the {study} study for each reading (the chosen one "
                  "first; the criteria as at 5000 grains):", "",
                  "| reading | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for (basis, section), v in rows.items():
            lines.append(f"| {basis} / {section} | " + " | ".join(v.get(c, "") for c in names)
                         + " |")
        lines.append("")
    return lines


def samples_section(root: Path) -> list[str]:
    """The 5000-grain samples of the studies: phi, platens, touching pairs, packing
    time (the packing phases' wall times in the sample's statistics)."""
    from cdem.io.sample import read_sample

    seen, rows = set(), []
    for path in sorted(root.glob("*/samples/*/sample.h5")):
        if path.parent.name in seen:
            continue
        seen.add(path.parent.name)
        smp = read_sample(path)
        a, st = smp.attrs, smp.statistics
        spec = yaml.safe_load(smp.spec_yaml)
        w = float(a["width"])
        rows.append({
            "phi": spec["packing"]["phi"], "basis": spec["packing"]["phi_basis"],
            "z": spec.get("cohesion", {}).get("z"), "seed": int(a["seed"]),
            "grain phi": float(a["phi"]), "bottom / d": st["n_bottom_platen"] / w,
            "top / d": st["n_top_platen"] / w,
            "touching": st["pairs_within_1e-04"] / a["n_interactions"],
            "within 1e-3": st["pairs_within_1e-03"] / a["n_interactions"],
            "pack s": sum(float(v) for k, v in st.items() if k.endswith("wall_time_s"))})
    if not rows:
        return []
    # a sample packed again by another sweep (the same packing spec) counts once
    df = (pd.DataFrame(rows).sort_values(["basis", "phi", "z", "seed"], na_position="first")
          .drop_duplicates(subset=["basis", "phi", "z", "seed", "grain phi"]))
    lines = ["## The samples (5000 grains)", "",
             "Every sample the 5000-grain studies packed: grains per d of width on each "
             "platen, pairs within 1e-4 d (touching) and 1e-3 d as a share of the cohesive "
             "interactions, and the packing's wall time (its phases; each packed while "
             "another run used the second core).", "",
             "| phi | basis | z | seed | grain phi | bottom platen / d | top platen / d | "
             "touching | within 1e-3 d | packing (s) |", "|" + "---|" * 10]
    for r in df.to_dict("records"):
        lines.append(f"| {r['phi']} | {r['basis']} | {r['z']} | {r['seed']} | "
                     f"{r['grain phi']:.3f} | {r['bottom / d']:.2f} | {r['top / d']:.2f} | "
                     f"{r['touching']:.2%} | {r['within 1e-3']:.2%} | {r['pack s']:.0f} |")
    low = np.minimum(df["bottom / d"], df["top / d"])
    ratio = low / np.maximum(df["bottom / d"], df["top / d"])
    lines += ["", f"Platens: at least {low.min():.2f} grains per d, the two within a ratio "
              f"of {ratio.min():.2f} (acceptance: 0.7 and 2/3) "
              f"{mark(bool((low >= PLATEN_PER_D).all() and (ratio >= PLATEN_RATIO).all()))}. "
              f"Packing: at most {df['pack s'].max():.0f} s (acceptance: 15 min) "
              f"{mark(bool(df['pack s'].max() <= 900))}.", ""]
    return lines



def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=ROOT / "runs",
                    help="holds paper/<study> and size1000/<study> sweep directories")
    ap.add_argument("--extra", action="append", default=[], metavar="STUDY=DIR",
                    help="another sweep directory of a study (repeatable)")
    ap.add_argument("--runs-commit", default="unknown",
                    help="the commit the sweeps ran from (recorded in the report)")
    ap.add_argument("--first-pass", action="store_true",
                    help="read the sweeps of configs/paper/first-pass/ (RUNS/paper/<name>)")
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "docs" / "paper-reproduction.md")
    args = ap.parse_args()
    given = list(args.extra)
    if args.first_pass:
        args.extra += [f"{study}={args.runs / 'paper' / name}" for study, name in FIRST_PASS]
    figures = args.out.parent / "figures" / "paper"
    extra: dict[str, list[Path]] = {}
    for item in args.extra:
        study, _, d = item.partition("=")
        extra.setdefault(study, []).append(Path(d))

    def dirs(kind, study):
        return [args.runs / kind / study] + (extra.get(study, []) if kind == "paper" else [])

    t0 = time.time()
    lines = ["# The paper's material and its five studies at full size", "",
             "Generated by `" + " ".join(
                 ["python scripts/paper_reproduction.py", f"--runs {args.runs}"]
                 + ["--first-pass"] * args.first_pass + [f"--extra {e}" for e in given]
                 + [f"--runs-commit {args.runs_commit}"])
             + f"` at commit {commit()} (cdem "
             f"{__version__}, {platform.machine()}, {time.strftime('%Y-%m-%d %H:%M')}). The "
             f"runs ran from commit {args.runs_commit} through `cdem sweep` "
             + ("(the reduced grids of `configs/paper/first-pass/*.yml`, to strain 0.008, "
                "the commands in the script's docstring; " if args.first_pass else
                "(`configs/paper/*.yml`; ")
             + "5000 pentagons, V_c = 2e-5, dt = 0.1, the paper's "
             "parameters; `configs/paper/size1000/*.yml` at 1000 grains). Defaults: "
             f"`packing.phi_basis: {CHOSEN[0]}`, `cohesion.section: {CHOSEN[1]}` "
             "(docs/packing.md). Every verdict below is computed from the runs against the "
             "thresholds of issue 16, written in this script.", ""]
    bench = study_rows(dirs("paper", "benchmark-seeds"))
    lines += ["## The benchmark on three packings (seeds 0, 1, 2)", ""]
    lines += benchmark_section(benchmark_rows(bench) if not bench.empty else pd.DataFrame(),
                               figures)
    lines += samples_section(args.runs / "paper")
    lines += ["## The five studies (5000 grains)", ""]
    for study in STUDIES:
        df = study_rows(dirs("paper", study))
        if study == "rotation" and not df.empty:
            section, one = df["cohesion.section"], np.isclose(df["cohesion.R_over_r"], 1.0)
            other = df[(section == OTHER_SECTION) | one].reset_index(drop=True)
            df = df[section == CHOSEN[1]].reset_index(drop=True)
            lines += study_section(study, df, figures)
            lines += study_section(study, other, figures, variant=OTHER_SECTION)
            continue
        if study == "strength" and not df.empty:
            # V_c = 2e-5 for all (the paper's protocol) against V_c scaled with sigma_r
            # (strength-qs.yml); the benchmark's point (5e-3 at 2e-5) is in both
            paper = np.isclose(df["compression.velocity"], PAPER_VC)
            bench = paper & np.isclose(df["cohesion.sigma_r"], 5e-3)
            lines += study_section(study, df[paper].reset_index(drop=True), figures)
            lines += study_section(study, df[~paper | bench].reset_index(drop=True), figures,
                                   variant="qs")
            continue
        lines += study_section(study, df, figures)
    small = {s: study_rows(dirs("size1000", s)) for s in STUDIES}
    lines += readings_section(study_rows(dirs("paper", "readings")), small)
    lines += [f"(Report computed in {time.time() - t0:.0f} s.)", ""]
    args.out.write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {args.out}")
    print(json.dumps({"figures": str(figures)}))


if __name__ == "__main__":
    main()
