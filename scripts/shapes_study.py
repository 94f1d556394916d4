"""docs/shapes.md: every grain shape of ``cdem pack`` packed and compressed (issue 30).

Two measuring steps, each resumable (a finished pack or compression is read back), and
the report, written from the committed tables alone:

    python scripts/shapes_study.py --pack --work runs/shapes       # acceptance 1: 5000 grains
    python scripts/shapes_study.py --compress --work runs/shapes   # acceptance 2: 2000 grains
    python scripts/shapes_study.py                                  # docs/shapes.md from the tables

1. ``--pack``: each shape of :data:`SHAPES` packed at ``--n-pack`` grains (default 5000),
   one ``cdem pack`` after the other on the benchmark's config
   (``configs/paper/benchmark.yaml``) with the shape's keys: the wall time of the whole
   command (the acceptance: at most 15 minutes; run it on the idle machine), the solid
   fraction on the shape's basis against its target (within 0.003), H/W against 1.2
   (within 2 %), the bulk coordination against the full network's 6 (within 0.05; the
   grains farther than 2 d from every side), and the deepest overlap of the finished
   sample against the packing's jam limit (``cdem.prep.packing.STALL_OVERLAP``, 0.02 d).
   Row per shape in ``docs/data/shapes/packs.csv``.
2. ``--compress``: each shape packed at ``--n-compress`` grains (default 2000) and
   compressed with the benchmark's material and loading (``cdem compress``, the
   post-peak stop): R^2 of the linear part (at least 0.995), a brittle peak (the stress
   falls by at least half the peak after it), the platens' interval means within 2 % up
   to 90 % of the peak (``cdem.analysis.behaviour.mismatch_up_to``); E_M, nu_M and the
   peak beside them. Row per shape in ``docs/data/shapes/compress.csv``, and the grains
   drawn (``cdem plot SAMPLE --kind sample``) into ``docs/figures/shapes/``.

3. ``--collect RUNS``: the study sweeps of ``configs/shapes/`` (:data:`STUDIES`, run with
   ``cdem sweep configs/shapes/<study>.yml -o RUNS/shapes/<study> --workers 2``) into
   ``docs/data/shapes/<study>.csv``, a row per run (its grid value, seed, status and
   metrics, the runs' commit from ``RUNS/commit.txt``); the report gives each value's mean
   and spread over the packings, a figure, and the computed verdicts of :data:`STUDIES`.

The report says which rows hold and which miss, with the thresholds above named in this
script; none is tuned to pass.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "paper" / "benchmark.yaml"
DATA = ROOT / "docs" / "data" / "shapes"
FIGURES = ROOT / "docs" / "figures" / "shapes"
REPORT = ROOT / "docs" / "shapes.md"

# name, the packing (and cohesion) keys over the benchmark's config, what it shows.
SHAPES = (
    ("pentagon", {}, "the benchmark's own (phi 0.84 on the disc basis)"),
    ("disc", {"packing.shape": "disc", "packing.phi_basis": "grain", "packing.phi": 0.84},
     "discs at the benchmark's phi"),
    ("hexagon", {"packing.shape": "polygon", "packing.n_vertices": 6,
                 "packing.phi_basis": "grain", "packing.phi": 0.75},
     "regular hexagons (polygon, n_vertices 6)"),
    ("random_convex", {"packing.shape": "random_convex", "packing.n_vertices": 8,
                       "packing.elongation": [1.0, 2.0], "packing.orientation": "random",
                       "packing.phi_basis": "grain", "packing.phi": 0.75},
     "random convex octagons, elongation uniform in 1-2, random orientations"),
    ("mixture", {"packing.shape": "mixture", "packing.phi_basis": "grain",
                 "packing.phi": 0.75,
                 "packing.mixture": [{"shape": "pentagon", "fraction": 0.5},
                                     {"shape": "random_convex", "fraction": 0.5,
                                      "n_vertices": 6, "elongation": 1.5}]},
     "half pentagons, half random convex hexagons of elongation 1.5"),
    ("voronoi-0.95", {"packing.shape": "voronoi", "packing.phi_basis": "grain",
                      "packing.phi": 0.95, "cohesion.section": "edge"},
     "a Voronoi rock at grain phi 0.95, sections the shared edges"),
    ("voronoi-0.98", {"packing.shape": "voronoi", "packing.phi_basis": "grain",
                      "packing.phi": 0.98, "cohesion.section": "edge"},
     "a Voronoi rock at grain phi 0.98, sections the shared edges"),
)

# The study sweeps (configs/shapes/<study>.yml): the grid key varied and what is read.
STUDIES = (
    ("voronoi-phi", "packing.phi", "a Voronoi rock's grain fraction (the cells shrunk by "
     "the gap that gives it)"),
    ("elongation", "packing.elongation", "random convex octagons' elongation at grain phi "
     "0.75"),
    ("ngons", "packing.n_vertices", "regular n-gons of 3 to 12 sides (random orientations) "
     "at grain phi 0.75 and z = 6"),
)
STUDY_COLUMNS = ("run_id", "status", "seed", "E_M", "E_M_r2", "nu_M", "peak_stress",
                 "peak_strain", "final_broken_fraction", "phi_grain", "z_bulk", "steps",
                 "stop_reason", "error")

# Acceptance thresholds (issue 30).
PACK_MINUTES = 15.0
PHI_TOL = 0.003
ASPECT_TOL = 0.02  # relative
Z_TARGET, Z_TOL = 6.0, 0.05
R2_MIN = 0.995
BRITTLE_DROP = 0.5  # the stress falls by at least this share of the peak ...
BRITTLE_STEPS = 2000  # ... within this many steps after it (paper_reproduction's FAST_STEPS:
# the benchmark's release; a drop by the end of the run would pass by construction, the
# post-peak stop firing at 30 % of the peak)
MISMATCH_MAX = 0.02


def shape_config(work: Path, name: str, keys: dict, n: int, extra: dict | None = None) -> Path:
    """The benchmark's config with the shape's keys and ``n`` grains, written to
    ``work/<name>.yaml``."""
    from cdem.spec import read_yaml_mapping

    raw = read_yaml_mapping(CONFIG)
    for k, v in {**keys, "packing.n_particles": n, **(extra or {})}.items():
        *path, last = k.split(".")
        node = raw
        for part in path:
            node = node.setdefault(part, {})
        node[last] = v
    raw["name"] = f"shapes-{name}"
    path = work / f"{name}-{n}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def run(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True)
    return time.perf_counter() - t


def pack_one(work: Path, name: str, keys: dict, n: int) -> dict:
    from cdem.io.sample import read_sample
    from cdem.prep.packing import STALL_OVERLAP

    out = work / f"{name}-{n}"
    record = out / "pack.json"
    if record.is_file():
        row = json.loads(record.read_text())
        if "phi_on_basis" not in row:  # a record from before the column
            row["phi_on_basis"] = phi_on_basis(read_sample(out / "sample.h5").attrs)
            record.write_text(json.dumps(row, indent=1))
        return row
    cfg = shape_config(work, name, keys, n)
    if out.exists():
        shutil.rmtree(out)
    wall = run([sys.executable, "-m", "cdem.cli", "pack", str(cfg), "-o", str(out), "-q"])
    s = read_sample(out / "sample.h5")
    a, st = s.attrs, s.statistics
    target_phi = keys.get("packing.phi", 0.84)
    target_ar = keys.get("packing.aspect_ratio", 1.2)
    row = {"shape": name, "n": int(a["n_particles"]), "wall_s": wall,
           "phi_basis": str(a["phi_basis"]), "phi_target": float(target_phi),
           "phi_on_basis": phi_on_basis(a), "phi_grain": float(a["phi_grain"]),
           "aspect_ratio": float(a["aspect_ratio"]), "aspect_target": float(target_ar),
           "z": float(a["z"]), "z_bulk": float(a["z_bulk"]),
           "n_interactions": int(a["n_interactions"]),
           "final_overlap": float(st.get("final_overlap", np.nan)),
           "overlap_limit": STALL_OVERLAP, "when": time.strftime("%Y-%m-%d %H:%M")}
    record.write_text(json.dumps(row, indent=1))
    return row


def phi_on_basis(attrs) -> float:
    """The sample's solid fraction on the basis it was packed to (``phi_disc`` on the
    disc basis, the grains' area fraction otherwise; the sample's ``phi`` attribute is
    the grains' in either case)."""
    basis = str(attrs["phi_basis"])
    return float(attrs["phi_disc"] if basis == "disc" else attrs["phi_grain"])


def compress_one(work: Path, name: str, keys: dict, n: int) -> dict:
    from cdem.analysis.behaviour import curve_behaviour, mismatch_up_to

    sample = work / f"{name}-{n}"
    pack_one(work, name, keys, n)
    out = work / f"{name}-{n}-run"
    record = out / "reading.json"
    if record.is_file():
        row = json.loads(record.read_text())
        if "inclined_share_post" not in row:  # a reading from before the direction columns
            row.update(crack_direction(out, row))
        if "mismatch_stress_over_peak" not in row:  # ... or the mismatch's place
            row.update(mismatch_place(out))
        if "steps_to_half" not in row:  # ... or the drop's speed
            row.update(drop_fast(out))
        record.write_text(json.dumps(row, indent=1))
        return row
    cfg = work / f"{name}-{n}.yaml"
    if out.exists():
        shutil.rmtree(out)
    wall = run([sys.executable, "-m", "cdem.cli", "compress", str(cfg), "--sample",
                str(sample / "sample.h5"), "-o", str(out), "-q"])
    summary = json.loads((out / "summary.json").read_text())
    table = pd.read_csv(out / "stress_strain.csv")
    b = curve_behaviour(table)
    m = mismatch_up_to(table)
    row = {"shape": name, "n": n, "wall_s": wall, "steps": summary["steps"],
           "stop_reason": summary["stop_reason"], "E_M": summary.get("E_M"),
           "E_M_r2": summary.get("E_M_r2"), "nu_M": summary.get("nu_M"),
           "peak_stress": summary.get("peak_stress"), "peak_strain": summary.get("peak_strain"),
           "drop_after_peak": b["drop_after_peak"],
           "final_stress_over_peak": b["final_stress_over_peak"],
           "mismatch_to_90": m["mismatch"], "phi_grain": summary.get("phi_grain"),
           "final_broken_fraction": summary.get("final_broken_fraction")}
    row.update(crack_direction(out, row))
    row.update(mismatch_place(out))
    row.update(drop_fast(out))
    record.write_text(json.dumps(row, indent=1))
    FIGURES.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "cdem.cli", "plot", str(out), "--kind", "broken-map",
                    "-o", str(FIGURES / f"{name}-broken.png")], check=True)
    subprocess.run([sys.executable, "-m", "cdem.cli", "plot", str(sample / "sample.h5"),
                    "--kind", "sample", "-o", str(FIGURES / f"{name}-sample.png")], check=True)
    for kind in ("broken", "sample"):
        shrink(FIGURES / f"{name}-{kind}.png")
    return row


def drop_fast(run: Path) -> dict:
    """The stress's fall within BRITTLE_STEPS steps after the peak, over the peak."""
    table = pd.read_csv(run / "stress_strain.csv")
    k = int(table.stress_top.idxmax())
    peak = float(table.stress_top[k])
    after = table[(table.step >= table.step[k]) & (table.step <= table.step[k] + BRITTLE_STEPS)]
    rest = table[(table.step >= table.step[k]) & (table.stress_top <= 0.5 * peak)]
    return {"drop_fast": float((peak - after.stress_top.min()) / peak),
            "steps_to_half": int(rest.step.iloc[0] - table.step[k]) if len(rest) else None}


def mismatch_place(run: Path) -> dict:
    """Where the platens' largest interval-mean mismatch up to 90 % of the peak lies: its
    stress over the peak and the broken share of the interactions then."""
    from cdem.analysis.behaviour import mismatch_up_to

    table = pd.read_csv(run / "stress_strain.csv")
    m = mismatch_up_to(table)
    if m["step"] is None:
        return {"mismatch_stress_over_peak": None, "broken_at_mismatch": None}
    at = table[table.step == m["step"]]
    return {"mismatch_stress_over_peak": m["stress_over_peak"],
            "broken_at_mismatch": float(at.broken_fraction.iloc[0])}


def crack_direction(run: Path, row: dict) -> dict:
    """The post-peak breakages' local direction (``cdem.analysis.behaviour.local_axes``):
    the median angle from the horizontal and the share inclined 30-70 degrees (0.44 for an
    even spread), and the whole crack's axis (``crack_axis``)."""
    import h5py

    from cdem.analysis.behaviour import crack_axis, inclined_share, local_axes

    summary = json.loads((run / "summary.json").read_text())
    with h5py.File(run / "run.h5", "r") as f:
        b = f["breakages"]
        xy = np.column_stack((b["x"][()], b["y"][()]))
        post = xy[b["step"][()] > summary["peak_step"]]
    a = local_axes(post)
    return {"local_direction_post": float(np.median(a)) if len(a) else None,
            "inclined_share_post": inclined_share(a),
            "crack_angle_post": crack_axis(post)[0]}


def shrink(path: Path, width: int = 1400, colours: int = 64) -> None:
    """The figure at most ``width`` pixels wide in ``colours`` colours (cdem plot's full
    resolution is about 1.8 MB a figure; this keeps the committed ones near 0.2 MB)."""
    from PIL import Image

    im = Image.open(path).convert("RGB")
    if im.width > width:
        im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
    im.quantize(colours).save(path, optimize=True)


def collect(runs: Path) -> None:
    """The study sweeps under ``runs/shapes/`` into ``docs/data/shapes/<study>.csv``."""
    note = runs / "commit.txt"
    runs_commit = note.read_text().strip() if note.is_file() else "unknown"
    for study, key, _ in STUDIES:
        res = runs / "shapes" / study / "results.csv"
        if not res.is_file():
            print(f"{study}: no {res}")
            continue
        t = pd.read_csv(res, dtype={"run_id": str})
        cols = [c for c in (key, *STUDY_COLUMNS) if c in t]
        out = t[cols].copy()
        out["runs_commit"] = runs_commit
        out.to_csv(DATA / f"{study}.csv", index=False)
        print(f"{study}: {int((out.status == 'ok').sum())} ok of {len(out)}")


def study_section() -> list[str]:
    """Each study's mean and spread per value, its figure and its verdicts."""
    from matplotlib.figure import Figure

    lines = []
    for study, key, what in STUDIES:
        path = DATA / f"{study}.csv"
        if not path.is_file():
            lines += [f"### {study}", "", "No runs yet.", ""]
            continue
        t = pd.read_csv(path)
        ok = t[t.status == "ok"]
        failed = t[t.status != "ok"]
        g = ok.groupby(key)
        rows = []
        for v, grp in g:
            rows.append([f"{v:g}", len(grp), f"{grp.E_M.mean():.4f} +- {grp.E_M.std():.4f}",
                         f"{grp.nu_M.mean():.3f} +- {grp.nu_M.std():.3f}",
                         f"{grp.peak_stress.mean():.5f} +- {grp.peak_stress.std():.5f}",
                         f"{grp.E_M_r2.min():.5f}", f"{grp.phi_grain.mean():.3f}"])
        lines += [f"### {study}: {what}", "",
                  f"`configs/shapes/{study}.yml`, runs at {t.runs_commit.iloc[0]} "
                  f"({len(ok)} ok, {len(failed)} failed); mean +- sd over the packings "
                  "(seeds 0-2):", "",
                  *md_table([key, "runs", "E_M", "nu_M", "peak", "least R^2", "grain phi"],
                            rows)]
        for _, r in failed.iterrows():
            lines += [f"- failed: {key} {r[key]:g}, seed {int(r.seed)}: {r.error}"]
        if len(failed):
            lines += [""]
        if ok[key].nunique() >= 3:
            rho = {c: ok[key].corr(ok[c], method="spearman")
                   for c in ("E_M", "nu_M", "peak_stress")}
            lines += [f"Rank correlation with {key} over the {len(ok)} runs (Spearman): "
                      f"E_M {rho['E_M']:+.2f}, nu_M {rho['nu_M']:+.2f}, peak "
                      f"{rho['peak_stress']:+.2f}.", ""]
        means = g.E_M.mean()
        spread = float(g.E_M.std().max())
        if len(means) >= 2:
            change = float(means.iloc[-1] / means.iloc[0] - 1)
            lines += [f"E_M from {key} {means.index[0]:g} to {means.index[-1]:g}: "
                      f"{change:+.1%} (the largest sd over packings of one value "
                      f"{spread / float(means.mean()):.1%} of the mean): "
                      + ("a change beyond the spread." if abs(change) * float(means.mean())
                         > 2 * spread else "within twice the spread."), ""]
        fig = Figure(figsize=(10.5, 3.2), layout="constrained")
        axes = fig.subplots(1, 3)
        for ax, col, label in zip(axes, ("E_M", "nu_M", "peak_stress"),
                                  ("E_M (E_mu)", "nu_M (-)", "peak stress (E_mu)"),
                                  strict=True):
            ax.scatter(ok[key], ok[col], s=12, color="0.5", label="one packing")
            ax.errorbar(g[col].mean().index, g[col].mean(), yerr=g[col].std(), color="k",
                        marker="o", capsize=3, label="mean +- sd")
            ax.set_xlabel(key)
            ax.set_ylabel(label)
        axes[0].legend(fontsize="x-small")
        fig.suptitle(f"{study}: {what} (2000 grains, the benchmark's material)",
                     fontsize="small")
        FIGURES.mkdir(parents=True, exist_ok=True)
        fig.savefig(FIGURES / f"{study}.png", dpi=110)
        lines += [f"![{study}](figures/shapes/{study}.png)", ""]
    return lines


def measured(title: str, step: str, meta: dict, what: str) -> list[str]:
    """A measured section's heading and the line naming its command, commit, date and what
    else ran (``meta.json``)."""
    m = meta.get(step, {})
    return [f"## {title}", "",
            f"`python scripts/shapes_study.py --{step}` at commit {m.get('commit', '?')}, "
            f"{m.get('when', '?')}; meanwhile: {m.get('note', '?')}. {what}", ""]


def md_table(head: list[str], rows: list[list]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
            *("| " + " | ".join(str(c) for c in r) + " |" for r in rows), ""]


def yes(ok: bool) -> str:
    return "yes" if ok else "**no**"


def report() -> None:
    packs = pd.read_csv(DATA / "packs.csv") if (DATA / "packs.csv").is_file() else None
    comp = pd.read_csv(DATA / "compress.csv") if (DATA / "compress.csv").is_file() else None
    meta = json.loads((DATA / "meta.json").read_text()) if (DATA / "meta.json").is_file() else {}
    what = {name: text for name, _, text in SHAPES}
    lines = ["# Grain shapes", "",
             f"Generated by `python scripts/shapes_study.py` at commit {commit()} from "
             "`docs/data/shapes/` (the measuring steps' commits and dates below). Every shape "
             "goes through the benchmark's config (`configs/paper/benchmark.yaml`: 5000 grains, "
             "H/W 1.2, the full network, the paper's law) with the keys of "
             "`scripts/shapes_study.py`'s SHAPES; thresholds are issue 30's, named there.", ""]
    lines += ["| shape | what |", "|---|---|",
              *(f"| {n} | {t} |" for n, t in what.items()), ""]
    if packs is None:
        lines += ["## Packing", "", "Not measured yet (`--pack`).", ""]
    else:
        lines += measured("Packing (acceptance 1)", "pack", meta,
                          "One `cdem pack` after the other, each its whole command's wall "
                          "time.")
        rows = []
        for _, r in packs.iterrows():
            ok = [r.wall_s <= 60 * PACK_MINUTES, abs(r.phi_on_basis - r.phi_target) <= PHI_TOL,
                  abs(r.aspect_ratio / r.aspect_target - 1) <= ASPECT_TOL,
                  abs(r.z_bulk - Z_TARGET) <= Z_TOL, r.final_overlap <= r.overlap_limit]
            rows.append([r["shape"], r.n, f"{r.wall_s / 60:.1f}",
                         f"{r.phi_on_basis:.4f} ({r.phi_basis}; "
                         f"target {r.phi_target:g})", f"{r.phi_grain:.4f}",
                         f"{r.aspect_ratio:.4f}", f"{r.z_bulk:.3f}", f"{r.final_overlap:.1e}",
                         "all" if all(ok) else ", ".join(
                             k for k, o in zip(("time", "phi", "H/W", "z", "overlap"), ok,
                                              strict=True)
                             if not o) + " miss"])
        lines += md_table(["shape", "grains", "wall (min)", "phi", "grain phi", "H/W",
                           "bulk z", "deepest overlap (d)", "within the limits"], rows)
        lines += [f"Limits: {PACK_MINUTES:g} minutes, phi within {PHI_TOL} of its target on "
                  f"its basis, H/W within {ASPECT_TOL:.0%} of 1.2, bulk z within {Z_TOL} of "
                  f"{Z_TARGET:g} (the full network), the deepest overlap at most the packing's "
                  "jam limit (0.02 d).", ""]
    if comp is None:
        lines += ["## Compression", "", "Not measured yet (`--compress`).", ""]
    else:
        lines += measured("Compression at 2000 grains (acceptance 2)", "compress", meta,
                          "The benchmark's material and loading (V_c 2e-5, dt 0.1, the "
                          "post-peak stop).")
        rows = []
        for _, r in comp.iterrows():
            ok = [r.E_M_r2 >= R2_MIN, r.drop_fast >= BRITTLE_DROP,
                  r.mismatch_to_90 <= MISMATCH_MAX]
            rows.append([r["shape"], f"{r.phi_grain:.3f}", f"{r.E_M:.4f}", f"{r.E_M_r2:.5f}",
                         f"{r.nu_M:.3f}", f"{r.peak_stress:.5f}",
                         f"{r.drop_fast:.0%} / {r.drop_after_peak:.0%}",
                         "never" if pd.isna(r.steps_to_half) else f"{int(r.steps_to_half):,}",
                         f"{r.mismatch_to_90:.2%}", f"{r.steps:,} ({r.stop_reason})",
                         "all" if all(ok) else ", ".join(
                             k for k, o in zip(("R^2", "brittle", "platens"), ok, strict=True)
                             if not o) + " miss"])
        lines += md_table(["shape", "grain phi", "E_M", "R^2", "nu_M", "peak", "drop within "
                           f"{BRITTLE_STEPS:,} steps / by the end",
                           "steps from the peak to half of it", "platens up to 90 %",
                           "steps", "within the limits"], rows)
        if "inclined_share_post" in comp:
            lines += ["Which way the cracks run (the post-peak breakages; "
                      "`cdem.analysis.behaviour.local_axes`, as in "
                      "docs/paper-reproduction.md: the share of the local directions 30-70 "
                      "degrees from the horizontal, 0.44 for an even spread, and the whole "
                      "crack's principal axis):", "",
                      *md_table(["shape", "median local direction (deg)",
                                 "share 30-70 deg", "whole crack's axis (deg)"],
                                [[r["shape"], f"{r.local_direction_post:.0f}",
                                  f"{r.inclined_share_post:.2f}",
                                  f"{r.crack_angle_post:.0f}"] for _, r in comp.iterrows()])]
        lines += [f"Limits: R^2 at least {R2_MIN}, the stress falling by at least "
                  f"{BRITTLE_DROP:.0%} of the peak within {BRITTLE_STEPS:,} steps after it "
                  "(by the end of the run it passes by construction: the post-peak stop "
                  "fires at 30 % of the peak), the platens' interval means within "
                  f"{MISMATCH_MAX:.0%} of the peak up to 90 % of it.", ""]
        off = comp[comp.mismatch_to_90 > MISMATCH_MAX]
        if len(off) and "mismatch_stress_over_peak" in comp:
            lines += [f"Platens apart by more than {MISMATCH_MAX:.0%}: "
                      + ", ".join(f"{r['shape']} ({r.mismatch_to_90:.1%} at "
                                  f"{r.mismatch_stress_over_peak:.0%} of the peak, "
                                  f"{r.broken_at_mismatch:.1%} of the interactions broken)"
                                  for _, r in off.iterrows())
                      + (". On each, the largest mismatch comes after breakage has begun, "
                         "at 75 % of the peak or more, not in the start-up transient; a "
                         "likely cause, not checked here, is the breakages' released energy "
                         "reaching one platen before the other"
                         if ((off.broken_at_mismatch > 0)
                             & (off.mismatch_stress_over_peak >= 0.75)).all() else "")
                      + ". On the shapes within the limit it is "
                      + ", ".join(f"{r['shape']} {r.mismatch_to_90:.1%}"
                                  for _, r in comp[comp.mismatch_to_90 <= MISMATCH_MAX]
                                  .iterrows()) + ".", ""]
        ductile = comp[comp.drop_fast < BRITTLE_DROP]
        if len(ductile):
            lines += ["Not brittle: " + "; ".join(
                f"{r['shape']} (falls by {r.drop_fast:.0%} within {BRITTLE_STEPS:,} steps, "
                f"{r.drop_after_peak:.0%} by the end; stops at {r.stop_reason} with "
                f"{r.final_stress_over_peak:.0%} of the peak)" for _, r in ductile.iterrows())
                + ". Why they hold the load after the peak is not measured here (a guess: "
                "grains that touch their neighbours carry it by friction once the bonds "
                "break).", ""]
        wild = comp[comp.nu_M > 0.5]
        if len(wild):
            rest = comp[comp.nu_M <= 0.5]
            lines += [f"nu_M above 0.5: {', '.join(wild['shape'])} "
                      f"({', '.join(f'{v:.2f}' for v in wild.nu_M)}), with E_M "
                      f"{', '.join(f'{v:.1f}' for v in wild.E_M)} against "
                      f"{rest.E_M.min():.2f}-{rest.E_M.max():.2f} for the other shapes, at "
                      f"grain phi {', '.join(f'{v:.2f}' for v in wild.phi_grain)}. Not "
                      "measured here: a guess is that the grains touch their neighbours "
                      "there, so rigid contacts carry the load and the sample widens as the "
                      "grains slide over each other.", ""]
        for _, r in comp.iterrows():
            name = r["shape"]
            lines += [f"![{name}: the grains](figures/shapes/{name}-sample.png) "
                      f"![{name}: breakages](figures/shapes/{name}-broken.png)", ""]
    lines += ["## The shape studies (acceptance 3)", "", *study_section()]
    REPORT.write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {REPORT}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pack", action="store_true")
    ap.add_argument("--compress", action="store_true")
    ap.add_argument("--work", type=Path, default=ROOT / "runs" / "shapes")
    ap.add_argument("--n-pack", type=int, default=5000)
    ap.add_argument("--n-compress", type=int, default=2000)
    ap.add_argument("--only", nargs="+", help="these shapes only")
    ap.add_argument("--note", default="nothing else ran")
    ap.add_argument("--collect", type=Path, help="the study sweeps under RUNS/shapes/")
    args = ap.parse_args()
    shapes = [s for s in SHAPES if not args.only or s[0] in args.only]
    args.work.mkdir(parents=True, exist_ok=True)
    DATA.mkdir(parents=True, exist_ok=True)
    if args.collect:
        collect(args.collect)
    meta_path = DATA / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    for step, n, fn, table in (("pack", args.n_pack, pack_one, "packs.csv"),
                               ("compress", args.n_compress, compress_one, "compress.csv")):
        if not getattr(args, step):
            continue
        rows = []
        record = "pack.json" if step == "pack" else "reading.json"
        suffix = "" if step == "pack" else "-run"
        fresh = any(not (args.work / f"{name}-{n}{suffix}" / record).is_file()
                    for name, _, _ in shapes)
        for name, keys, _ in shapes:
            r = fn(args.work, name, keys, n)
            print(json.dumps(r), flush=True)
            rows.append(r)
        new = pd.DataFrame(rows)
        if (DATA / table).is_file():  # keep the rows of the shapes not run now (--only)
            old = pd.read_csv(DATA / table)
            new = pd.concat([old[~old["shape"].isin(new["shape"])], new], ignore_index=True)
        order = {name: i for i, (name, _, _) in enumerate(SHAPES)}
        new = new.sort_values("shape", key=lambda c: c.map(order)).reset_index(drop=True)
        new.to_csv(DATA / table, index=False)
        if fresh or step not in meta:  # a re-reading of finished runs keeps their record
            meta[step] = {"commit": commit(), "when": time.strftime("%Y-%m-%d %H:%M"),
                          "note": args.note}
        meta_path.write_text(json.dumps(meta, indent=1))
    report()


if __name__ == "__main__":
    main()
