"""docs/paper-reproduction.md: the paper's benchmark and its studies at 5000 grains
(issues 16 and 24), each beside the paper's statement, with figures and computed
verdicts, rebuilt from the committed tables of ``docs/data/paper/``.

Two commands:

    python scripts/paper_reproduction.py --collect RUNS [--runs-commit C]
    python scripts/paper_reproduction.py

The first reads the sweep directories ``RUNS/paper/<study>`` (``results.csv``, each
run's ``summary.json``, ``stress_strain.csv``, ``run.h5`` and ``sample.h5``) and writes
the tables of ``docs/data/paper/`` (listed below). It is the only step that reads run
files. ``--runs-commit`` names the commit the runs came from (default: a
``commit.txt`` in RUNS or its parent, else "unknown"). A study whose sweep directory is
not found keeps the table it has. The second command writes
``docs/paper-reproduction.md`` and ``docs/figures/paper/*.png`` from those tables alone,
in a few seconds.

The sweeps (``configs/paper/``: 5000 pentagons, the benchmark's settings; each runs
unattended and resumes; a study sharing points with another takes them over):

    C=configs/paper; R=runs/paper
    cdem sweep $C/benchmark-seeds.yml -o $R/benchmark-seeds --workers 2
    cdem sweep $C/rotation.yml -o $R/rotation --workers 1 --reuse $R/benchmark-seeds
    cdem sweep $C/coordination.yml -o $R/coordination --workers 1 --reuse $R/benchmark-seeds
    cdem sweep $C/strength-qs.yml -o $R/strength-qs --workers 1 --reuse $R/benchmark-seeds
    cdem sweep $C/strength.yml -o $R/strength --workers 1 --reuse $R/benchmark-seeds
    cdem sweep $C/friction.yml -o $R/friction --workers 1 --reuse $R/benchmark-seeds
    cdem sweep $C/phi.yml -o $R/phi --workers 1 --reuse $R/friction \\
        --reuse $R/benchmark-seeds
    cdem sweep $C/rotation-contacts.yml -o $R/rotation-contacts --workers 1  # 1000 grains
    python scripts/paper_reproduction.py --collect runs --runs-commit COMMIT
    python scripts/paper_reproduction.py

The tables (``docs/data/paper/``):

- ``<study>.csv``, one row per run of ``configs/paper/<study>.yml``: ``run_id``,
  ``status``, the grid keys by their dotted names, ``seed``, every ``summary.json``
  field (flattened as in ``results.csv``: ``timing_s.steps``), ``runs_commit``,
  ``packing_id``, the resolved spec's :data:`SPEC_KEYS`, and the readings of the run
  files in :data:`RUN_COLUMNS` (:func:`run_metrics`, with ``cdem.analysis.behaviour``):
  ``touching_start`` and ``touching_half_peak`` the grain pairs within 1e-4 d at the
  snapshot nearest the first row and half the peak over the cohesive interactions;
  ``platen_bottom_per_d``, ``platen_top_per_d`` the grains on each platen per d;
  ``drop_after_peak``, ``secondary_peaks``, ``secondary_amplitude``,
  ``final_stress_over_peak`` the post-peak; ``platen_mismatch_mean_pre_peak`` the
  largest platen interval-mean mismatch up to the peak and ``mismatch_mean_to_90`` the
  same up to 90 % of it (both over the peak, among the rows at a tenth of the peak or
  more); ``diagonal_*``, ``localisation_*``, ``top_fifth_*``, ``bottom_fifth_*`` the
  breakages' diagonal concentration, localisation and shares in the top and bottom
  fifths of the height, up to the ``peak`` and the ``stop``; ``n_pre_peak``,
  ``n_third``, ``events_early``, ``events_late``, ``clustering_early``,
  ``clustering_late``, ``stage1_step`` the breakage sequence (its first and last thirds
  before the peak, grouped in events within ``EVENT_LINK`` mean grain diameters);
  ``crack_angle_post``, ``crack_elongation_post`` the principal axis of the post-peak
  breakages (degrees from the x axis, 0 across the loading axis) and its elongation
  (``cdem.analysis.behaviour.crack_axis``); ``band_area_strain``, ``band_shear``,
  ``band_triangles``, ``sample_area_strain``, ``band_from_step``, ``band_to_step`` how
  the crack deforms: the area strain and median shear strain of the grain-centre
  triangles that the post-peak broken pairs border, and the interior's area strain,
  from the last snapshot before the peak to the stop
  (``cdem.analysis.behaviour.post_peak_band``; below 0 the band compacts);
  ``residual_stiffness`` (E_mu), ``residual_stress`` (over the peak), ``residual_rows``
  what the rows from the post-peak minimum carry; ``start_jump`` and ``transits_to_peak``
  the loading's dynamics; ``fabric_contacts``, ``fabric_bonds``, ``sample_n_contacts``,
  ``z``, ``z_bulk`` the sample's;
- ``curves.csv.gz``: ``run_id`` and :data:`CURVE_COLUMNS`, every recorded row of every
  run (a run shared by several studies once);
- ``breakages.csv.gz``: ``run_id`` and :data:`BREAKAGE_COLUMNS`, every breakage (the
  strain at its step interpolated from the curve);
- ``samples.csv``: one row per packed sample (``packing_id``): its solid fraction on
  both bases, seed, coordination, platen grains, gaps, fabric, box and packing time;
- ``studies.csv``: one row per study: runs planned (from its config), ok and failed,
  the commit the runs came from, when and at which commit they were collected.

Every verdict is computed from these tables against a threshold named below; none is
tuned to pass, and a miss is reported with its size.
"""

from __future__ import annotations

import argparse
import gzip
import io
import json
import os
import platform
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit, commit_columns  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "data" / "paper"
REPORT = ROOT / "docs" / "paper-reproduction.md"
CONFIGS = ROOT / "configs" / "paper"
LINEAR = ROOT / "docs" / "data" / "rotation" / "linear.csv"

# The studies, in the report's order: the sweep configs/paper/<study>.yml, its table.
STUDIES = ("benchmark-seeds", "rotation", "friction", "phi", "coordination", "strength",
           "strength-qs", "rotation-contacts", "benchmark-damping", "benchmark-dense",
           "benchmark-platens", "benchmark-long", "benchmark-orientation")
# The resolved spec's keys every study table carries (a grid key is not repeated).
SPEC_KEYS = ("cohesion.displacement", "cohesion.section", "packing.phi_basis",
             "cohesion.R_over_r", "cohesion.n_pts", "packing.phi", "packing.n_particles",
             "cohesion.z", "cohesion.sigma_r", "contact.mu_pp", "compression.velocity",
             "compression.eps_max", "compression.stop_fraction")
CURVE_COLUMNS = ("step", "strain", "stress_top", "stress_bottom", "stress_top_mean",
                 "stress_bottom_mean", "broken_fraction", "n_contacts", "lateral_strain")
BREAKAGE_COLUMNS = ("step", "strain", "x", "y", "mode")
# The readings of the run files each study table adds (run_metrics).
RUN_COLUMNS = (
    "half_peak_step", "broken_fraction_half_peak", "first_breakage_step",
    "touching_start", "touching_start_step", "touching_half_peak", "touching_half_peak_step",
    "active_contacts_start", "platen_bottom_per_d", "platen_top_per_d", "width", "height",
    "drop_after_peak", "secondary_peaks", "secondary_amplitude", "final_stress_over_peak",
    "platen_mismatch_pre_peak", "platen_mismatch_mean_pre_peak", "mismatch_step",
    "mismatch_stress_over_peak", "mismatch_broken_fraction",
    "mismatch_mean_to_90", "mismatch_to_90_step", "mismatch_to_90_stress_over_peak",
    "n_breakages", "n_breakages_peak", "diagonal_stop", "diagonal_peak",
    "localisation_stop", "localisation_peak", "top_fifth_stop", "bottom_fifth_stop",
    "top_fifth_peak", "bottom_fifth_peak", "n_pre_peak", "n_third", "events_early",
    "events_late", "clustering_early", "clustering_late", "stage1_step",
    "residual_stiffness", "residual_stress", "residual_rows", "start_jump", "transits_to_peak",
    "shear_share", "post_peak_fast", "stress_fast_min", "crack_angle_post",
    "crack_elongation_post", "band_area_strain", "band_shear", "band_triangles",
    "sample_area_strain", "band_from_step", "band_to_step", "fabric_contacts", "fabric_bonds",
    "sample_n_contacts", "z", "z_bulk")
# Curves and breakages: six significant digits (stresses to 1e-6 of their scale,
# positions to 1e-4 d) keep the ~70 runs under ~20 MB gzipped.
FLOAT_FORMAT = "%.6g"

# -- thresholds -------------------------------------------------------------------------
# Issue 16's acceptance of the benchmark.
TOUCH_START, TOUCH_HALF = 0.04, 0.05
PLATEN_PER_D, PLATEN_RATIO = 0.7, 2.0 / 3.0
R2_MIN, BROKEN_HALF_MAX = 0.995, 0.001
NU_RANGE = (0.14, 0.21)
MISMATCH_MAX = 0.02  # the platens' interval means, share of the peak (up to 90 % of it)
CV_E_MAX, CV_PEAK_MAX = 0.05, 0.10
SHARP_DROP = 0.5  # the stress falls by more than this share of the peak after it
# A run's post-peak breakages lie along one line when their principal variances differ
# by this factor (a 70 d crack 3 d wide: ~45; a round cloud: 1).
CRACK_LINE = 5.0
DIAGONAL_MIN = 1.5  # breakages on the diagonals at least this many times as dense
PACK_MAX_S = 900.0  # a 5000-grain packing within 15 minutes
# Issue 24's acceptance and the claims it lists.
FIFTHS_MAX = 1.5  # breakage in the top and bottom fifths within this factor
# The breakage sequence, read on events (cdem.analysis.behaviour.breakage_events):
# "random at first" when the events of the first third of the pre-peak breakages lie at
# most RANDOM_WITHIN times as close to one another as as many points spread at random;
# "localising before the peak" when the last third's breakages gather in at least
# LOCALISING times fewer events than the first's. (Both factors date from before the
# event reading: not set on these runs.)
RANDOM_WITHIN, LOCALISING = 1.25, 1.25
SEQUENCE_MIN = 10  # fewer breakages in a third cannot show a pattern: not judged
STEPS_TO_PEAK = (50_000, 100_000)  # the paper's steps to rupture
FABRIC_MAX = 0.1  # isotropic normals: fabric anisotropy a = 2 (F1 - F2) below this
Z_BULK_TOL = 0.05  # z = 6 at every phi: the bulk grains' coordination within this of 6
ROTATION_RATIO = (1.10, 1.30)  # E_M(R/r = 2) / E_M(R/r = 0)
ROTATION_BELOW_ONE = 2.0 / 3.0  # the share of that gain reached at R/r = 1
FRICTION_E_MAX = 0.04  # E_M / E_M(mu = 0) - 1, mean over packings, at every phi
NEAR_ZERO = 0.1  # "falls near zero after the peak": post-peak minimum / peak at most this
# "nu_M saturating above mu 0.3": its change from 0.3 to 0.7 at most this share of its
# change from 0 to 0.3.
SATURATION = 0.5
PHI_GAIN = (0.20, 0.60)  # E_M gain from phi 0.60 to 0.84
Z_R2 = 0.95  # E_M linear in z
STRENGTH_E_SPREAD = 0.03  # E_M unchanged: (max - min) / mean over sigma_r
STRENGTH_PEAK_SPREAD = 0.15  # peak / sigma_r constant: (max - min) / mean
PEAK_STRAIN_SPREAD = 0.15  # peak strain / sigma_r constant: (max - min) / mean
# A direction claim (more at higher phi, ...) is resolved when the difference of the
# means exceeds its spread: the standard deviation of the paired differences over the
# packings, or for different packings sqrt(s_a^2 + s_b^2) of their standard deviations.

PAPER_VC = 2e-5  # the paper's platen speed (d / t0)
CLAIMS = {
    "benchmark-seeds": "a linear elastic part, about 2 % of contacts, nu_M about 0.18, a "
    "sharp drop after the peak then secondary peaks; fracture along diagonal planes or two "
    "cones from the platens, breakage random at first and localising before the peak "
    "(Fig. 3); 50 000-100 000 steps to rupture",
    "rotation": "E_M rises with R/r, by up to 20 % from 0 to 2, and hardly beyond 1 "
    "(Fig. 8)",
    "friction": "friction changes E_M by less than 4 %, more at higher phi (Fig. 6a); nu_M "
    "0.145-0.2, higher at higher phi and at smaller mu, saturating above mu 0.3 (Fig. 6b); "
    "at phi 0.84, mu 0 falls to near zero after the peak, mu 0.3 shows secondary peaks "
    "(Fig. 7)",
    "phi": "E_M grows with phi, by up to 40 % from 0.60 to 0.84; z = 6 at every phi",
    "coordination": "E_M falls linearly with z; the peak falls with z; the secondary peaks "
    "and the residual post-peak stiffness shrink with z; cracks are more diffuse at small z",
    "strength": "peak stress and strain scale with sigma_r, E_M does not change; no "
    "secondary peaks at sigma_r = 2e-4",
}


# -- collecting the runs (--collect) -----------------------------------------------------

def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_csv(df: pd.DataFrame, path: Path, float_format: str | None = None) -> None:
    """``df`` to ``path`` atomically; gzipped for ``.gz`` (without a time stamp: the
    same table gives the same bytes)."""
    text = df.to_csv(index=False, float_format=float_format, lineterminator="\n")
    data = text.encode()
    if path.suffix == ".gz":
        buf = io.BytesIO()
        with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0,
                           compresslevel=9) as f:
            f.write(data)
        data = buf.getvalue()
    _write_atomic(path, data)


def read_csv(path: Path) -> pd.DataFrame:
    return pd.read_csv(path, dtype={"run_id": str, "packing_id": str, **commit_columns(path)})


def study_dir(root: Path, study: str) -> Path | None:
    """The sweep directory of ``study`` under ``root`` (``paper/<study>`` or ``<study>``)."""
    for d in (root / "paper" / study, root / study):
        if (d / "results.csv").is_file():
            return d
    return None


def planned_runs(config: Path) -> int | None:
    """How many runs ``config`` (a sweep file) plans; None without the file."""
    from cdem.spec import SpecError
    from cdem.sweep import load_sweep

    try:
        return len(load_sweep(config).runs) if config.is_file() else None
    except SpecError:  # a config this cdem no longer reads
        return None


SPEC_SECTIONS = ("packing", "cohesion", "contact", "solver", "compression")


def _grid_keys(results: pd.DataFrame) -> list[str]:
    """The grid keys of a ``results.csv``: the spec keys after ``status`` (``seed``
    among them when the grid sets it; the summary's fields follow)."""
    cols = list(results.columns)
    keys = []
    for c in cols[cols.index("status") + 1:]:
        if c != "seed" and c.split(".")[0] not in SPEC_SECTIONS:
            break
        if c != "seed":
            keys.append(c)
    return keys


def _resolved_spec(run_dir: Path) -> dict:
    import h5py

    with h5py.File(run_dir / "run.h5", "r") as f:
        return yaml.safe_load(f["parameters/spec_yaml"][()].decode())


def _dotted(spec: dict, key: str):
    section, name = key.split(".")
    return (spec.get(section) or {}).get(name)


def _breakage_table(run_dir: Path, curve: pd.DataFrame) -> pd.DataFrame:
    import h5py

    with h5py.File(run_dir / "run.h5", "r") as f:
        b = f["breakages"]
        df = pd.DataFrame({k: b[k][()] for k in ("step", "x", "y", "mode")})
    df["strain"] = np.interp(df.step, curve.step, curve.strain)
    return df[list(BREAKAGE_COLUMNS)]


# How fast the sample fails: the share of the post-peak breakages within FAST_STEPS of
# the peak, and the lowest stress in those steps over the peak (the release after the
# peak; the benchmark's elastic wave crosses the sample in about 1000 steps).
FAST_STEPS = 2000


def failure_speed(table: pd.DataFrame, brk: pd.DataFrame, peak_step: int) -> dict:
    """``shear_share`` (the breakages in shear, of all; mode 1 in ``run.h5``),
    ``post_peak_fast`` (the post-peak breakages within :data:`FAST_STEPS` of the peak, of
    all the post-peak ones) and ``stress_fast_min`` (the lowest top-platen stress in those
    steps over the peak); nan without breakages or rows."""
    post = brk.step.to_numpy() > peak_step
    fast = post & (brk.step.to_numpy() <= peak_step + FAST_STEPS)
    rows = table[(table.step > peak_step) & (table.step <= peak_step + FAST_STEPS)]
    peak = float(table.stress_top.max())
    return {"shear_share": float(np.mean(brk["mode"] == 1)) if len(brk) else np.nan,
            "post_peak_fast": float(fast.sum() / post.sum()) if post.any() else np.nan,
            "stress_fast_min": (float(rows.stress_top.min() / peak) if len(rows) and peak > 0
                                else np.nan)}


def start_jump(table: pd.DataFrame) -> float:
    """The top platen's stress at the first recorded row after the start over the peak
    (the start's elastic wave: the bottom platen reads nothing yet)."""
    first = table[table.step > 0]
    peak = float(table.stress_top.max())
    return float(first.stress_top.iloc[0] / peak) if len(first) and peak > 0 else np.nan


def transits_to_peak(table: pd.DataFrame, velocity: float, rho: float, e_m: float) -> float:
    """The loading time to the peak over the time an elastic wave takes to cross the
    sample's height, ``t_peak sqrt(E_M / rho) / H0`` (``rho`` the bulk density, ``H0 =
    V_c t / strain``): a few transits is a dynamic loading."""
    moving = table[table.strain > 0]
    if moving.empty or not (e_m > 0):
        return np.nan
    h0 = float(velocity * moving.time.iloc[-1] / moving.strain.iloc[-1])
    t_peak = float(table.time[table.stress_top.idxmax()])
    return t_peak * np.sqrt(e_m / rho) / h0


def run_metrics(run_dir: Path, spec: dict, summary: dict, sample) -> tuple[dict, pd.DataFrame,
                                                                            pd.DataFrame]:
    """The readings of one run's files (:data:`RUN_COLUMNS`), its curve and its
    breakages."""
    from cdem.analysis.behaviour import (
        EVENT_LINK,
        breakage_sequence,
        crack_axis,
        diagonal_concentration,
        fifths,
        localisation,
        mismatch_up_to,
        post_peak_band,
        residual_stiffness,
        run_behaviour,
    )

    table = pd.read_csv(run_dir / "stress_strain.csv")
    b = run_behaviour(run_dir)
    out = {k: b.get(k) for k in RUN_COLUMNS if k in b}
    box = np.asarray(sample.box, float)
    out["height"] = float(box[3] - box[1])
    brk = _breakage_table(run_dir, table)
    xy = brk[["x", "y"]].to_numpy(float)
    peak_step = int(summary.get("peak_step", b["peak_step"]))
    at_peak = brk.step.to_numpy() <= peak_step
    out.update(n_breakages=len(brk), n_breakages_peak=int(at_peak.sum()))
    for when, sel in (("stop", slice(None)), ("peak", at_peak)):
        pts = xy[sel]
        out[f"diagonal_{when}"] = diagonal_concentration(pts, box) if len(pts) else np.nan
        out[f"localisation_{when}"] = localisation(pts, box) if len(pts) else np.nan
        out[f"top_fifth_{when}"], out[f"bottom_fifth_{when}"] = fifths(pts, box)
    out["crack_angle_post"], out["crack_elongation_post"] = crack_axis(xy[~at_peak])
    d_mean = float(2.0 * np.sqrt(np.mean(sample.area) / np.pi))  # equivalent diameter
    out.update(post_peak_band(run_dir, peak_step, d_mean))
    out.update(breakage_sequence(xy, brk.step.to_numpy(), peak_step, box,
                                 link=EVENT_LINK * d_mean))
    m = mismatch_up_to(table)
    out.update(mismatch_mean_to_90=m["mismatch"], mismatch_to_90_step=m["step"],
               mismatch_to_90_stress_over_peak=m["stress_over_peak"])
    r = residual_stiffness(table)
    e_m = summary.get("E_M")
    out.update(residual_stiffness=r["stiffness"], residual_stress=r["stress"],
               residual_rows=r["rows"])
    out["start_jump"] = start_jump(table)
    out.update(failure_speed(table, brk, peak_step))
    rho = float(sample.density) * float(sample.attrs["phi"])
    out["transits_to_peak"] = transits_to_peak(table, float(spec["compression"]["velocity"]),
                                               rho, float(e_m or np.nan))
    a = sample.attrs
    out.update(fabric_contacts=float(a.get("fabric_contacts", np.nan)),
               fabric_bonds=float(a.get("fabric_bonds", np.nan)),
               sample_n_contacts=int(a.get("n_contacts", 0)),
               z=summary.get("z", float(a["z"])), z_bulk=summary.get("z_bulk",
                                                                      float(a["z_bulk"])))
    curve = table.reindex(columns=list(CURVE_COLUMNS))
    return out, curve, brk


def sample_row(sample, spec: dict, packing: str) -> dict:
    """The row of ``samples.csv`` for one packed sample."""
    from cdem.io.sample import sample_phi

    a, st = sample.attrs, sample.statistics
    x0, y0, x1, y1 = (float(v) for v in sample.box)
    width, n_inter = x1 - x0, int(a["n_interactions"])
    row = {"packing_id": packing, "n_particles": int(a["n_particles"]),
           "seed": int(a.get("seed", spec.get("seed", -1))),
           "packing.phi": _dotted(spec, "packing.phi"), **sample_phi(sample),
           "cohesion.z": _dotted(spec, "cohesion.z"),
           "cohesion.section": _dotted(spec, "cohesion.section"), "z": float(a["z"]),
           "z_bulk": float(a["z_bulk"]), "n_pairs": int(a["n_pairs"]),
           "n_interactions": n_inter, "n_contacts": int(a.get("n_contacts", 0)),
           "fabric_contacts": float(a.get("fabric_contacts", np.nan)),
           "fabric_bonds": float(a.get("fabric_bonds", np.nan)),
           "box_x0": x0, "box_y0": y0, "box_x1": x1, "box_y1": y1, "width": width,
           "height": y1 - y0, "n_bottom_platen": int(st["n_bottom_platen"]),
           "n_top_platen": int(st["n_top_platen"]),
           "bottom_per_d": float(st["n_bottom_platen"]) / width,
           "top_per_d": float(st["n_top_platen"]) / width}
    for t in ("1e-04", "1e-03", "1e-02"):
        n = st.get(f"pairs_within_{t}")
        row[f"pairs_within_{t}"] = None if n is None else int(n)
        row[f"share_within_{t}"] = None if n is None else int(n) / n_inter
    row["pack_wall_time_s"] = sum(float(v) for k, v in st.items()
                                  if k.endswith("wall_time_s"))
    return row


def _packing_id(spec: dict, run_dir: Path) -> str:
    """The sweep's packing id of a run's resolved spec (``samples/<packing id>``); for a
    spec this cdem no longer accepts, ``sample-`` and a hash of its sample's spec and
    positions."""
    import hashlib

    import h5py

    from cdem.spec import SpecError, load_spec
    from cdem.sweep import packing_id

    try:
        return packing_id(load_spec(data=spec))
    except SpecError:
        with h5py.File(run_dir / "sample.h5", "r") as f:
            h = hashlib.sha256(f["parameters/spec_yaml"][()])
            h.update(f["grains/position"][()].tobytes())
        return f"sample-{h.hexdigest()[:9]}"


def _runs_commit(root: Path, given: str | None) -> str:
    if given:
        return given
    for d in (root, root.parent):
        f = d / "commit.txt"
        if f.is_file():
            return f.read_text().strip() or "unknown"
    return "unknown"


def _results(path: Path) -> pd.DataFrame:
    """A sweep's ``results.csv``, without a last line still being written."""
    text = path.read_text(encoding="utf-8")
    if not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]
    return pd.read_csv(io.StringIO(text), dtype={"run_id": str})


def _run_row(run_dir: Path, row: dict, runs_commit: str, runs: dict, samples: dict) -> dict:
    """The columns of a study table's row beyond ``row`` (grid keys and seed) for the
    finished run in ``run_dir``; fills the caches ``runs`` (by run id: metrics, curve,
    breakages) and ``samples`` (by packing id)."""
    from cdem.io.sample import read_sample
    from cdem.sweep import flatten_summary

    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    spec = _resolved_spec(run_dir)
    pid = _packing_id(spec, run_dir)
    out = {k: v for k, v in flatten_summary(summary).items() if k not in row}
    out.update(runs_commit=runs_commit, packing_id=pid)
    out.update({k: _dotted(spec, k) for k in SPEC_KEYS if k not in row})
    rid = row["run_id"]
    if rid not in runs or pid not in samples:
        sample = read_sample(run_dir / "sample.h5")
        if rid not in runs:
            runs[rid] = run_metrics(run_dir, spec, summary, sample)
        if pid not in samples:
            samples[pid] = {**sample_row(sample, spec, pid), "runs_commit": runs_commit}
    out.update({k: v for k, v in runs[rid][0].items() if k not in row and k not in out})
    return out


def collect(root: Path, out: Path = DATA, runs_commit: str | None = None,
            configs: Path = CONFIGS, say=print) -> dict[str, int]:
    """Write the tables of ``out`` from the sweep directories under ``root``; returns
    the ok runs per study found."""
    root = Path(root)
    runs_commit = _runs_commit(root, runs_commit)
    here, stamp = commit(), time.strftime("%Y-%m-%d %H:%M")
    runs: dict[str, tuple[dict, pd.DataFrame, pd.DataFrame]] = {}
    samples: dict[str, dict] = {}
    found: dict[str, int] = {}
    manifest = (read_csv(out / "studies.csv").set_index("study").to_dict("index")
                if (out / "studies.csv").is_file() else {})
    for study in STUDIES:
        d = study_dir(root, study)
        planned = planned_runs(configs / f"{study}.yml")
        if d is None:
            say(f"{study}: no sweep directory under {root}"
                + (f"; {study}.csv kept" if (out / f"{study}.csv").is_file() else ""))
            continue
        results = _results(d / "results.csv")
        keys = _grid_keys(results)
        rows = []
        for rec in results.to_dict("records"):
            row = {"run_id": rec["run_id"], "status": rec["status"],
                   **{k: rec[k] for k in keys}, "seed": rec["seed"]}
            if rec["status"] != "ok":
                rows.append({**row, "runs_commit": runs_commit, "error": rec.get("error")})
                continue
            run_dir = d / "runs" / rec["run_id"]
            try:
                row.update(_run_row(run_dir, row, runs_commit, runs, samples))
            except (OSError, KeyError, ValueError) as err:  # a run directory gone or torn
                say(f"{study}: {rec['run_id']}: left out, its files cannot be read ({err})")
                continue
            rows.append(row)
        df = pd.DataFrame(rows) if rows else pd.DataFrame(
            columns=["run_id", "status", *keys, "seed"])
        write_csv(df, out / f"{study}.csv")
        ok = int((df.status == "ok").sum()) if len(df) else 0
        found[study] = ok
        manifest[study] = {"planned": planned, "ok": ok, "failed": len(df) - ok,
                           "runs_commit": runs_commit, "collected": stamp,
                           "collected_at_commit": here, "sweep_dir": str(d),
                           "config": f"configs/paper/{study}.yml"}
        say(f"{study}: {ok} ok, {len(df) - ok} failed"
            + (f" of {planned} planned" if planned is not None else "") + f" ({d})")
    # the runs and samples of the tables kept (their studies not found this time)
    kept_runs, kept_samples = set(), set()
    for study in STUDIES:
        if study not in found and (out / f"{study}.csv").is_file():
            t = read_csv(out / f"{study}.csv")
            kept_runs |= set(t.run_id)
            kept_samples |= set(t.get("packing_id", pd.Series(dtype=str)).dropna())
    kept_runs -= set(runs)
    kept_samples -= set(samples)
    curves = [c.assign(run_id=rid)[["run_id", *CURVE_COLUMNS]] for rid, (_, c, _) in
              runs.items()]
    breaks = [b.assign(run_id=rid)[["run_id", *BREAKAGE_COLUMNS]] for rid, (_, _, b) in
              runs.items()]
    for name, frames in (("curves.csv.gz", curves), ("breakages.csv.gz", breaks)):
        if kept_runs and (out / name).is_file():
            old = read_csv(out / name)
            frames = [old[old.run_id.isin(kept_runs)], *frames]
        table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
        write_csv(table, out / name, FLOAT_FORMAT)
    sdf = pd.DataFrame(list(samples.values()))
    if kept_samples and (out / "samples.csv").is_file():
        old = read_csv(out / "samples.csv")
        sdf = pd.concat([old[old.packing_id.isin(kept_samples)], sdf], ignore_index=True)
    uses: dict[str, list[str]] = {}  # the studies whose table (new or kept) uses a sample
    for study in STUDIES:
        if (out / f"{study}.csv").is_file():
            for pid in read_csv(out / f"{study}.csv").get("packing_id", []):
                if isinstance(pid, str) and study not in uses.setdefault(pid, []):
                    uses[pid].append(study)
    if len(sdf):
        sdf["studies"] = [" ".join(uses.get(pid, [])) for pid in sdf.packing_id]
    if len(sdf):
        sdf = sdf.sort_values(["packing.phi", "cohesion.z", "seed", "packing_id"],
                              na_position="first")
    write_csv(sdf, out / "samples.csv")
    mdf = pd.DataFrame([{"study": s, **manifest[s]} for s in STUDIES if s in manifest])
    write_csv(mdf, out / "studies.csv")
    total = sum(p.stat().st_size for p in out.glob("*") if p.is_file())
    say(f"wrote {out}: {len(runs)} runs, {len(samples)} samples, {total / 1e6:.1f} MB")
    return found


# -- reading the tables ---------------------------------------------------------------------

@dataclass
class Data:
    """The tables of ``docs/data/paper/`` (and the rotation mechanism's, if present)."""

    tables: dict[str, pd.DataFrame]  # the ok runs of each study
    manifest: dict[str, dict]        # studies.csv by study
    curves: dict[str, pd.DataFrame]  # by run id
    breakages: dict[str, pd.DataFrame]
    samples: pd.DataFrame
    linear: pd.DataFrame | None = None
    failed: dict[str, int] = field(default_factory=dict)

    def table(self, study: str) -> pd.DataFrame:
        return self.tables.get(study, pd.DataFrame())

    def pending(self, study: str) -> str | None:
        """"pending: k of n runs" while a study is incomplete, else None."""
        ok = len(self.table(study))
        planned = self.manifest.get(study, {}).get("planned")
        if study not in self.manifest and ok == 0:
            return "pending: no table yet (`--collect` has not found the study's sweep)"
        if planned is None or (isinstance(planned, float) and np.isnan(planned)):
            return None
        planned = int(planned)
        failed = self.failed.get(study, 0)
        if ok >= planned:
            return None
        return (f"pending: {ok} of {planned} runs" + (f" ({failed} failed)" if failed else ""))


def load(data: Path = DATA, linear: Path | None = LINEAR) -> Data:
    """Read the tables of ``data``; missing ones are empty."""
    tables, failed = {}, {}
    for study in STUDIES:
        path = data / f"{study}.csv"
        if path.is_file():
            t = read_csv(path)
            failed[study] = int((t.status != "ok").sum())
            tables[study] = t[t.status == "ok"].reset_index(drop=True).copy()  # one block
    manifest = {}
    if (data / "studies.csv").is_file():
        manifest = read_csv(data / "studies.csv").set_index("study").to_dict("index")

    def by_run(name):
        path = data / name
        if not path.is_file():
            return {}
        t = read_csv(path)
        return {rid: g.drop(columns="run_id").reset_index(drop=True)
                for rid, g in t.groupby("run_id", sort=False)}

    samples = read_csv(data / "samples.csv") if (data / "samples.csv").is_file() \
        else pd.DataFrame()
    lin = pd.read_csv(linear) if linear is not None and Path(linear).is_file() else None
    return Data(tables, manifest, by_run("curves.csv.gz"), by_run("breakages.csv.gz"),
                samples, lin, failed)


# -- verdicts -------------------------------------------------------------------------------

UNRESOLVED = "unresolved"  # a direction claim whose difference lies within its spread
INFO = "info"  # a reading beside the criteria, not one of them


@dataclass
class Verdict:
    criterion: str
    measured: str
    ok: bool | None | str  # True holds, False misses, None pending, UNRESOLVED, INFO
    runs: str = ""


def mark(ok) -> str:
    if ok is INFO or ok == INFO:
        return "-"
    if ok is None:
        return "pending"
    if ok == UNRESOLVED:
        return "**within the spread**"
    return "**holds**" if ok else "**misses**"


def combine(oks) -> bool | None | str:
    """False if any misses, else UNRESOLVED if any is, else None if any is pending,
    else True (None for no value)."""
    oks = list(oks)
    if not oks:
        return None
    if any(ok is False for ok in oks):
        return False
    if any(ok == UNRESOLVED for ok in oks):
        return UNRESOLVED
    return None if any(ok is None for ok in oks) else True


def runs_text(df: pd.DataFrame, study: str) -> str:
    ids = [str(r) for r in df.get("run_id", [])]
    if not ids:
        return "none"
    if len(ids) <= 3:
        return ", ".join(f"`{r[:8]}`" for r in ids) + f" ({study}.csv)"
    return f"{len(ids)} of {study}.csv"


def pct(v: float, digits: int = 1) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{100 * v:+.{digits}f} %"


def spread(values) -> float:
    """(max - min) / mean."""
    v = np.asarray(values, float)
    return float((v.max() - v.min()) / v.mean()) if len(v) else np.nan


def _std(v) -> float:
    v = np.asarray(v, float)
    return float(np.std(v, ddof=1)) if len(v) > 1 else np.nan


def difference(a: pd.Series, b: pd.Series, paired: bool) -> tuple[float, float]:
    """``mean(b) - mean(a)`` and its spread: the standard deviation of the differences
    of the packings both have (``paired``), else ``sqrt(s_a^2 + s_b^2)``; 0 where a
    single packing gives no spread."""
    if paired:
        common = a.index.intersection(b.index)
        d = (b[common] - a[common]).to_numpy(float)
        return float(d.mean()) if len(d) else np.nan, float(np.nan_to_num(_std(d)))
    sa, sb = np.nan_to_num(_std(a)), np.nan_to_num(_std(b))
    return float(b.mean() - a.mean()), float(np.hypot(sa, sb))


def trend(groups: list[tuple[float, pd.Series]], sign: int, paired: bool = False,
          fmt: str = ".3g") -> tuple[bool | str | None, str]:
    """Does the value rise (``sign`` +1) or fall (-1) with the level? ``groups``:
    (level, values per packing indexed by seed), levels ascending. Holds when every
    step goes the claimed way and the ends differ by more than their spread; misses
    when a step goes the other way by more than its spread; else UNRESOLVED."""
    groups = [(lv, g.dropna()) for lv, g in groups if len(g.dropna())]
    if len(groups) < 2:
        return None, "fewer than two levels measured"
    steps = [difference(a, b, paired) for (_, a), (_, b) in zip(groups, groups[1:], strict=False)]
    d_end, s_end = difference(groups[0][1], groups[-1][1], paired)
    wrong = any(abs(d) > s and d * sign < 0 for d, s in steps)
    right = all(d * sign > 0 for d, _ in steps) and abs(d_end) > s_end
    ok = False if wrong else (True if right else UNRESOLVED)
    means = ", ".join(f"{lv:g}: {g.mean():{fmt}}" for lv, g in groups)
    if max(len(g) for _, g in groups) == 1:
        return ok, f"{means} (one packing a level: no spread)"

    def step(a, b, d, s):
        return f"{a:g} -> {b:g} {d:+{fmt}} (spread {s:{fmt}})"

    levels = [lv for lv, _ in groups]
    parts = [step(a, b, d, s) for a, b, (d, s) in zip(levels, levels[1:], steps, strict=False)]
    if len(groups) > 2:
        parts.append(step(levels[0], levels[-1], d_end, s_end))
    text = f"{means}; " + ", ".join(parts)
    return ok, text


def secondary(run: pd.Series, expected: bool) -> tuple[str, bool | None]:
    """(measured, holds) of "secondary peaks" (``expected``: some; else none) for one
    run; not observed (None) when the post-peak stop ended the run."""
    n, amp = int(run.secondary_peaks), float(run.secondary_amplitude)
    if run.stop_reason == "post_peak":
        return f"not observed: the run stopped at the post-peak stop ({n} before)", None
    return f"{n} (largest rise {amp:.1%} of the peak)", (n >= 1) if expected else (n == 0)


def per_packing(df: pd.DataFrame, value: str) -> pd.Series:
    """``value`` by seed (the mean where a seed has several rows)."""
    return df.groupby("seed")[value].mean()


def fifths_ratio(top: float, bottom: float) -> float:
    """The larger of the two fifths' shares over the smaller (inf if one is empty)."""
    lo, hi = min(top, bottom), max(top, bottom)
    return float(hi / lo) if lo > 0 else (np.inf if hi > 0 else np.nan)


def benchmark_checks(b: pd.DataFrame) -> list[Verdict]:
    """The benchmark's verdicts (issue 16's acceptance 1-5, issue 24's 2 and the
    breakage sequence and the steps to rupture) over its runs ``b`` (one a seed)."""
    from cdem.analysis.behaviour import EVENT_LINK, MISMATCH_UP_TO

    if b.empty:
        return [Verdict("runs", "none finished", None)]
    b = b.sort_values("seed")
    runs = runs_text(b, "benchmark-seeds")
    n3 = len(b) >= 3
    low = np.minimum(b.platen_bottom_per_d, b.platen_top_per_d)
    ratio = low / np.maximum(b.platen_bottom_per_d, b.platen_top_per_d)
    cv_e = _std(b.E_M) / b.E_M.mean()
    cv_p = _std(b.peak_stress) / b.peak_stress.mean()
    seeds = [f"seed {int(s)}" for s in b.seed]
    out = [
        Verdict(f"touching pairs <= {TOUCH_START:.0%} of the interactions at the first row, "
                f"<= {TOUCH_HALF:.0%} at half the peak",
                f"{b.touching_start.max():.2%}, {b.touching_half_peak.max():.2%} (worst seed)",
                bool((b.touching_start <= TOUCH_START).all()
                     and (b.touching_half_peak <= TOUCH_HALF).all()), runs),
        Verdict(f"each platen on >= {PLATEN_PER_D} grains per d, neither < 2/3 of the other",
                f"{low.min():.2f} per d, ratio {ratio.min():.2f} (worst)",
                bool((low >= PLATEN_PER_D).all() and (ratio >= PLATEN_RATIO).all()), runs),
        Verdict(f"linear elastic part: R^2 of E_M >= {R2_MIN}", f"{b.E_M_r2.min():.5f} (lowest)",
                bool((b.E_M_r2 >= R2_MIN).all()), runs),
        Verdict(f"< {BROKEN_HALF_MAX:.1%} broken at half the peak",
                f"{b.broken_fraction_half_peak.max():.3%}",
                bool((b.broken_fraction_half_peak < BROKEN_HALF_MAX).all()), runs),
        Verdict(f"nu_M within {NU_RANGE[0]}-{NU_RANGE[1]}",
                f"{b.nu_M.min():.3f}-{b.nu_M.max():.3f}", bool(b.nu_M.between(*NU_RANGE).all()),
                runs),
        Verdict(f"platen interval means within {MISMATCH_MAX:.0%} of the peak up to "
                f"{MISMATCH_UP_TO:.0%} of the peak (every seed)",
                "; ".join(f"{s}: {r.mismatch_mean_to_90:.2%} at step "
                          f"{_int(r.mismatch_to_90_step)} "
                          f"({r.mismatch_to_90_stress_over_peak:.0%} of the peak)"
                          for s, r in zip(seeds, b.itertuples(), strict=True)),
                bool((b.mismatch_mean_to_90 <= MISMATCH_MAX).all()), runs),
        Verdict("reading: the same up to the peak",
                "; ".join(f"{s}: {r.platen_mismatch_mean_pre_peak:.2%} "
                          f"({r.mismatch_stress_over_peak:.0%} of the peak, "
                          f"{r.mismatch_broken_fraction:.2%} broken)"
                          for s, r in zip(seeds, b.itertuples(), strict=True)), INFO, runs),
    ]
    drops = []
    for s, (_, r) in zip(seeds, b.iterrows(), strict=True):
        text, ok = secondary(r, True)
        drops.append((f"{s}: drop {r.drop_after_peak:.0%}, then {text}",
                      None if ok is None else bool(r.drop_after_peak > SHARP_DROP and ok)))
    out.append(Verdict(f"a sharp drop after the peak (> {SHARP_DROP:.0%} of the peak), then "
                       "secondary peaks", "; ".join(t for t, _ in drops),
                       combine(ok for _, ok in drops), runs))
    out += [
        Verdict(f"coefficient of variation of E_M <= {CV_E_MAX:.0%}", f"{cv_e:.2%}",
                bool(cv_e <= CV_E_MAX) if n3 else None, runs),
        Verdict(f"coefficient of variation of the peak stress <= {CV_PEAK_MAX:.0%}",
                f"{cv_p:.2%}", bool(cv_p <= CV_PEAK_MAX) if n3 else None, runs),
        Verdict(f"fracture: breakages on the diagonals >= {DIAGONAL_MIN} x as dense as "
                "evenly spread, at the stop (every seed)",
                ", ".join(f"{v:.2f} x" for v in b.diagonal_stop),
                bool((b.diagonal_stop >= DIAGONAL_MIN).all()), runs),
    ]
    fr = [fifths_ratio(t, bt) for t, bt in zip(b.top_fifth_stop, b.bottom_fifth_stop,
                                                strict=True)]
    out.append(Verdict(f"breakage in the top and bottom fifths of the height within "
                       f"{FIFTHS_MAX} x of each other at the stop (every seed)",
                       "; ".join(f"{s}: top {t:.1%}, bottom {bt:.1%} ({f:.2f} x)" for s, t, bt, f
                                 in zip(seeds, b.top_fifth_stop, b.bottom_fifth_stop, fr,
                                        strict=True)),
                       bool(all(f <= FIFTHS_MAX for f in fr)), runs))
    out.append(Verdict("reading: the same at the peak",
                       "; ".join(f"{s}: top {t:.1%}, bottom {bt:.1%}" for s, t, bt in
                                 zip(seeds, b.top_fifth_peak, b.bottom_fifth_peak, strict=True)),
                       INFO, runs))
    if "post_peak_fast" in b:
        out.append(Verdict(f"reading: how the sample fails (the breakages in shear; the "
                           f"post-peak breakages within {FAST_STEPS:,} steps of the peak; "
                           "the lowest stress in those steps over the peak)",
                           "; ".join(f"{s}: {sh:.0%} shear, {f:.0%} within, down to {m:.0%}"
                                     for s, sh, f, m in zip(seeds, b.shear_share,
                                                            b.post_peak_fast, b.stress_fast_min,
                                                            strict=True)), INFO, runs))
    # with fewer than SEQUENCE_MIN breakages in a third, neither is judged (pending)
    judged = bool((b.n_third >= SEQUENCE_MIN).all())
    out.append(Verdict(f"breakage random at first: the events of the first third of the "
                       f"pre-peak breakages (within {EVENT_LINK} d chained) at most "
                       f"{RANDOM_WITHIN} x as close to one another as as many spread at "
                       "random (mean nearest-neighbour distance; every seed)",
                       "; ".join(f"{s}: {q:.2f} x ({int(m)} events of {int(n)} breakages)"
                                 for s, q, m, n in zip(seeds, b.clustering_early,
                                                       b.events_early, b.n_third, strict=True)),
                       bool(all(q <= RANDOM_WITHIN for q in b.clustering_early))
                       if judged else None, runs))
    fewer = (b.events_early / b.events_late).to_numpy(float)
    out.append(Verdict(f"then localising before the peak: the last third's breakages in at "
                       f"least {LOCALISING} x fewer events than the first's (every seed)",
                       "; ".join(f"{s}: {int(lt)} against {int(e)} ({q:.2f} x; clustering "
                                 f"{c:.2f} x random)" for s, lt, e, q, c in
                                 zip(seeds, b.events_late, b.events_early, fewer,
                                     b.clustering_late, strict=True)),
                       bool(all(q >= LOCALISING for q in fewer)) if judged else None, runs))
    out.append(Verdict(f"steps to the peak within the paper's {STEPS_TO_PEAK[0]:,}-"
                       f"{STEPS_TO_PEAK[1]:,} (every seed)",
                       ", ".join(f"{int(v):,}" for v in b.peak_step)
                       + f" ({b.peak_step.mean() / STEPS_TO_PEAK[1]:.2f} x the paper's upper "
                       "end)", bool(b.peak_step.between(*STEPS_TO_PEAK).all()), runs))
    return out


def _int(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{int(v)}"


def sample_checks(s: pd.DataFrame) -> list[Verdict]:
    """The samples' verdicts: platens, packing time, isotropy of the normals."""
    from cdem.analysis.behaviour import random_fabric

    if s.empty:
        return [Verdict("samples", "none collected", None)]
    runs = f"{len(s)} samples of samples.csv"
    low = np.minimum(s.bottom_per_d, s.top_per_d)
    ratio = low / np.maximum(s.bottom_per_d, s.top_per_d)
    chance = [random_fabric(int(n)) for n in s.n_contacts]
    return [
        Verdict(f"each platen on >= {PLATEN_PER_D} grains per d, neither < 2/3 of the other "
                "(every sample)", f"{low.min():.2f} per d, ratio {ratio.min():.2f} (worst)",
                bool((low >= PLATEN_PER_D).all() and (ratio >= PLATEN_RATIO).all()), runs),
        Verdict(f"packing within {PACK_MAX_S / 60:.0f} min (every sample)",
                f"at most {s.pack_wall_time_s.max():.0f} s",
                bool(s.pack_wall_time_s.max() <= PACK_MAX_S), runs),
        Verdict(f"isotropic bond normals: fabric anisotropy < {FABRIC_MAX} (every sample)",
                f"{s.fabric_bonds.min():.3f}-{s.fabric_bonds.max():.3f}",
                bool((s.fabric_bonds < FABRIC_MAX).all()), runs),
        Verdict(f"isotropic contact normals: fabric anisotropy < {FABRIC_MAX} (every sample)",
                f"{s.fabric_contacts.min():.3f}-{s.fabric_contacts.max():.3f} over "
                f"{int(s.n_contacts.min())}-{int(s.n_contacts.max())} contacts",
                bool((s.fabric_contacts < FABRIC_MAX).all()), runs),
        Verdict("reading: what as many isotropic normals show by chance (mean of 200 draws)",
                f"{min(chance):.3f}-{max(chance):.3f}; measured over chance "
                f"{np.min(s.fabric_contacts / chance):.2f}-"
                f"{np.max(s.fabric_contacts / chance):.2f}", INFO, runs),
    ]


def rotation_ratios(df: pd.DataFrame) -> pd.DataFrame:
    """E_M / E_M(R/r = 0) per packing (rows: seed; columns: R/r) of one law's runs."""
    e = df.pivot_table(index="seed", columns="cohesion.R_over_r", values="E_M", aggfunc="mean")
    if 0.0 not in e.columns:
        return pd.DataFrame()
    return e.div(e[0.0], axis=0)


def rotation_checks(df: pd.DataFrame, law: str) -> list[Verdict]:
    """E_M(2) / E_M(0) within :data:`ROTATION_RATIO` and at least
    :data:`ROTATION_BELOW_ONE` of that gain reached at R/r = 1 (the mean over packings
    of the ratios to each packing's R/r = 0), for one law's runs ``df``."""
    r = rotation_ratios(df)
    runs = runs_text(df, "rotation")
    name = f"{law}: E_M(R/r 2) / E_M(R/r 0) within {ROTATION_RATIO[0]:.2f}-{ROTATION_RATIO[1]:.2f}"
    below = (f"{law}: at least {ROTATION_BELOW_ONE:.0%} of that gain below R/r = 1")
    if r.empty or 2.0 not in r.columns:
        return [Verdict(name, "R/r 0 and 2 not both run", None, runs),
                Verdict(below, "R/r 0, 1 and 2 not all run", None, runs)]
    full = r.dropna(subset=[2.0])
    m2, s2 = float(full[2.0].mean()), _std(full[2.0])
    out = [Verdict(name, f"{m2:.3f} ({pct(m2 - 1)}; spread {s2:.3f} over {len(full)} "
                   "packings)" if len(full) > 1 else f"{m2:.3f} ({pct(m2 - 1)}; one packing)",
                   bool(ROTATION_RATIO[0] <= m2 <= ROTATION_RATIO[1]), runs)]
    if 1.0 not in r.columns:
        return out + [Verdict(below, "R/r 1 not run", None, runs)]
    both = r.dropna(subset=[1.0, 2.0])
    m1 = float(both[1.0].mean())
    share = (m1 - 1.0) / (float(both[2.0].mean()) - 1.0) if both[2.0].mean() != 1 else np.nan
    out.append(Verdict(below, f"{share:.0%} (0 -> 1: {pct(m1 - 1)}, 0 -> 2: "
                       f"{pct(float(both[2.0].mean()) - 1)})",
                       bool(share >= ROTATION_BELOW_ONE) if np.isfinite(share) else None, runs))
    return out


def friction_checks(df: pd.DataFrame) -> list[Verdict]:
    """The friction study's verdicts over its runs ``df`` (phi x mu x packings)."""
    if df.empty:
        return [Verdict("runs", "none finished", None)]
    runs = runs_text(df, "friction")
    mu, phi = "contact.mu_pp", "packing.phi"
    phis = sorted(df[phi].unique())
    mus = sorted(df[mu].unique())
    out = []
    # E_M / E_M(mu = 0), per packing, then mean and spread
    ratio = {}
    for p in phis:
        g = df[df[phi] == p].pivot_table(index="seed", columns=mu, values="E_M")
        if 0.0 in g.columns:
            ratio[p] = g.div(g[0.0], axis=0)
    parts, oks = [], []
    for p in phis:
        if p not in ratio:
            parts.append(f"{p:g}: no mu = 0 run")
            oks.append(None)
            continue
        r = ratio[p]
        dev = [(m, float(r[m].mean()) - 1, _std(r[m])) for m in r.columns if m != 0.0]
        worst = max((abs(d) for _, d, _ in dev), default=np.nan)
        parts.append(f"{p:g}: " + ", ".join(
            f"mu {m:g} {pct(d)} (spread " + ("n/a" if not np.isfinite(s) else f"{100 * s:.1f}")
            + ")" for m, d, s in dev))
        oks.append(bool(worst <= FRICTION_E_MAX) if dev else None)
    out.append(Verdict(f"E_M / E_M(mu 0) within {FRICTION_E_MAX:.0%} at every phi (mean over "
                       "packings)", "; ".join(parts), combine(oks), runs))
    top = max(mus)
    groups = [(p, ratio[p][top] - 1) for p in phis if p in ratio and top in ratio[p]]
    ok, text = trend(groups, +1, fmt=".4f")
    out.append(Verdict(f"the friction effect larger at higher phi (E_M(mu {top:g}) / E_M(mu 0) "
                       "- 1 against phi)", text, ok, runs))
    nu = [(p, per_packing(df[df[phi] == p], "nu_M")) for p in phis]
    ok, text = trend(nu, +1, fmt=".4f")
    out.append(Verdict("nu_M higher at higher phi (mean over mu, against phi)", text, ok, runs))
    parts, oks = [], []
    for p in phis:
        g = df[df[phi] == p]
        ok, text = trend([(m, per_packing(g[g[mu] == m], "nu_M")) for m in mus], -1,
                         paired=True, fmt=".4f")
        parts.append(f"phi {p:g}: {text}")
        oks.append(ok)
    out.append(Verdict("nu_M higher at smaller mu (against mu, per phi, paired by packing)",
                       "; ".join(parts), combine(oks), runs))
    parts, oks = [], []
    if {0.0, 0.3, 0.7} <= set(mus):
        for p in phis:
            g = df[df[phi] == p]
            v = {m: per_packing(g[g[mu] == m], "nu_M") for m in (0.0, 0.3, 0.7)}
            d1, s1 = difference(v[0.0], v[0.3], True)
            d2, _ = difference(v[0.3], v[0.7], True)
            if not np.isfinite(d1) or not np.isfinite(d2):
                ok = None
            elif abs(d1) <= s1:
                ok = UNRESOLVED
            else:
                ok = bool(abs(d2) <= SATURATION * abs(d1))
            parts.append(f"phi {p:g}: 0 -> 0.3 {d1:+.4f} (spread {s1:.4f}), 0.3 -> 0.7 "
                         f"{d2:+.4f}")
            oks.append(ok)
    out.append(Verdict(f"nu_M saturating above mu 0.3 (its change 0.3 -> 0.7 at most "
                       f"{SATURATION:.0%} of 0 -> 0.3, per phi)",
                       "; ".join(parts) or "mu 0, 0.3 and 0.7 not all run", combine(oks), runs))
    nu_all = df.nu_M.to_numpy(float)
    out.append(Verdict(f"nu_M within {NU_RANGE[0]}-{NU_RANGE[1]}",
                       f"{nu_all.min():.3f}-{nu_all.max():.3f}",
                       bool(np.all((nu_all >= NU_RANGE[0]) & (nu_all <= NU_RANGE[1]))), runs))
    touch = [(p, per_packing(df[df[phi] == p], "touching_start")) for p in phis]
    ok, text = trend(touch, +1, fmt=".4f")
    out.append(Verdict("the touching share (gap < 1e-4 d, of the interactions) at the start "
                       "rising with phi", text, ok, runs))
    dense = df[np.isclose(df[phi], 0.84)]
    for m, claim in ((0.0, "near_zero"), (0.3, "secondary")):
        rows = dense[np.isclose(dense[mu], m)].sort_values("seed")
        r_runs = runs_text(rows, "friction")
        if claim == "near_zero":
            name = (f"phi 0.84, mu 0: the stress falls near zero after the peak (post-peak "
                    f"minimum / peak <= {NEAR_ZERO}; every packing)")
            vals = 1.0 - rows.drop_after_peak.to_numpy(float)
            out.append(Verdict(name, ", ".join(f"seed {int(s)}: {v:.3f}" for s, v in
                                               zip(rows.seed, vals, strict=True))
                               or "not run yet",
                               bool((vals <= NEAR_ZERO).all()) if len(rows) else None, r_runs))
        else:
            res = [secondary(r, True) for _, r in rows.iterrows()]
            out.append(Verdict("phi 0.84, mu 0.3: secondary peaks (every packing)",
                               "; ".join(f"seed {int(s)}: {t}" for s, (t, _) in
                                         zip(rows.seed, res, strict=True)) or "not run yet",
                               combine(ok for _, ok in res), r_runs))
    return out


def phi_checks(df: pd.DataFrame) -> list[Verdict]:
    """E_M growing with phi, the gain 0.60 -> 0.84, z = 6 at every phi."""
    if df.empty:
        return [Verdict("runs", "none finished", None)]
    runs = runs_text(df, "phi")
    d = df.groupby("packing.phi").agg(E_M=("E_M", "mean"), z_bulk=("z_bulk", "mean"),
                                      z=("z", "mean")).sort_index()
    e = d.E_M.to_numpy(float)
    out = [Verdict("E_M grows monotonically with phi", ", ".join(f"{p:g}: {v:.4f}" for p, v in
                                                                 d.E_M.items()),
                   bool(np.all(np.diff(e) > 0)) if len(e) >= 2 else None, runs)]
    ends = {0.6, 0.84} <= {round(p, 6) for p in d.index}
    g = float(d.E_M[np.isclose(d.index, 0.84)].iloc[0] / d.E_M[np.isclose(d.index, 0.6)].iloc[0]
              - 1) if ends else np.nan
    out.append(Verdict(f"E_M gain phi 0.60 -> 0.84 in {PHI_GAIN[0]:.0%}-{PHI_GAIN[1]:.0%} (the "
                       "paper: up to 40 %)", pct(g),
                       bool(PHI_GAIN[0] <= g <= PHI_GAIN[1]) if ends else None, runs))
    dev = (d.z_bulk - 6.0).abs()
    out.append(Verdict(f"z = 6 at every phi: the bulk grains' z within {Z_BULK_TOL} of 6",
                       ", ".join(f"{p:g}: {v:.3f}" for p, v in d.z_bulk.items())
                       + f" (z with the boundary grains {d.z.min():.3f}-{d.z.max():.3f})",
                       bool((dev <= Z_BULK_TOL).all()), runs))
    return out


def coordination_checks(df: pd.DataFrame) -> list[Verdict]:
    """E_M linear in z, and the peak, the secondary amplitude, the residual stiffness and
    the localisation at the stop rising with z."""
    if df.empty:
        return [Verdict("runs", "none finished", None)]
    runs = runs_text(df, "coordination")
    d = df.groupby("cohesion.z").mean(numeric_only=True).sort_index()
    z = d.index.to_numpy(float)
    out = []
    if len(d) >= 3:
        e = d.E_M.to_numpy(float)
        a, c = np.polyfit(z, e, 1)
        r2 = 1 - np.sum((e - (a * z + c)) ** 2) / np.sum((e - e.mean()) ** 2)
        out.append(Verdict(f"E_M linear in z, R^2 >= {Z_R2}",
                           f"slope {a:.3f} per unit z, R^2 {r2:.3f}", bool(r2 >= Z_R2), runs))
    else:
        out.append(Verdict(f"E_M linear in z, R^2 >= {Z_R2}", "fewer than 3 z", None, runs))

    def rising(col, name, fmt):
        v = d[col].to_numpy(float)
        ok = bool(np.all(np.diff(v) > 0)) if len(v) >= 2 and np.all(np.isfinite(v)) else None
        out.append(Verdict(name, ", ".join(f"z {k:g}: {x:{fmt}}" for k, x in d[col].items()),
                           ok, runs))

    rising("peak_stress", "the peak lower at lower z", ".3e")
    rising("secondary_amplitude", "secondary-peak amplitude smaller at lower z (share of the "
           "peak)", ".3f")
    rising("residual_stiffness", "residual post-peak stiffness smaller at lower z (slope "
           "after the post-peak minimum, E_mu)", ".4f")
    rising("localisation_stop", "cracks more diffuse at small z (densest 10 % of cells' "
           "share of the breakages at the stop rising with z)", ".3f")
    return out


def strength_checks(df: pd.DataFrame, study: str) -> list[Verdict]:
    """E_M unchanged, peak / sigma_r and peak strain / sigma_r constant, no secondary
    peaks at 2e-4, and the readings of the loading's dynamics."""
    if df.empty:
        return [Verdict("runs", "none finished", None)]
    runs = runs_text(df, study)
    x = "cohesion.sigma_r"
    d = df.sort_values(x)
    s = spread(d.E_M)
    fitted = bool(d.E_M.notna().all())  # a run without an E_M fit leaves it unjudged
    out = [Verdict(f"E_M the same within {STRENGTH_E_SPREAD:.0%} ((max - min) / mean)",
                   (f"{s:.1%} " if fitted else "no fit at sigma_r "
                    + ", ".join(f"{v:g}" for v in d[x][d.E_M.isna()]) + "; ")
                   + f"({', '.join(cell(v, '.4f') for v in d.E_M)})",
                   bool(s <= STRENGTH_E_SPREAD) if len(d) >= 2 and fitted else None, runs)]
    for col, name, limit in (("peak_stress", "peak / sigma_r", STRENGTH_PEAK_SPREAD),
                             ("peak_strain", "peak strain / sigma_r (tracking sigma_r)",
                              PEAK_STRAIN_SPREAD)):
        ratio = d[col] / d[x]
        sp = spread(ratio)
        out.append(Verdict(f"{name} constant within {limit:.0%} ((max - min) / mean)",
                           ", ".join(f"{v:.3f}" for v in ratio) + f" (spread {sp:.1%})",
                           bool(sp <= limit) if len(d) >= 2 else None, runs))
    low = d[np.isclose(d[x], 2e-4)]
    if len(low):
        out.append(Verdict("no secondary peaks at sigma_r 2e-4", *secondary(low.iloc[0], False),
                           runs_text(low, study)))
    else:
        out.append(Verdict("no secondary peaks at sigma_r 2e-4", "not run yet", None, runs))
    for col, name, fmt in (
            ("start_jump", "reading: the top platen's stress at the first row (the start's "
             "elastic wave) over the peak", ".1%"),
            ("transits_to_peak", "reading: the loading time to the peak in elastic-wave "
             "transits of the height (t_peak sqrt(E_M / rho) / H0; a few is a dynamic test)",
             ".1f"),
            ("touching_half_peak", "reading: pairs touching (gap < 1e-4 d) at half the peak, "
             "share of the interactions", ".2%")):
        out.append(Verdict(name, ", ".join(f"{v:g}: {t:{fmt}}" for v, t in zip(d[x], d[col],
                                                                                strict=True)),
                           INFO, runs))
    touch = d.touching_half_peak.to_numpy(float)
    if len(d) >= 3 and fitted and np.ptp(touch) > 0:
        slope, icpt = np.polyfit(100.0 * touch, d.E_M.to_numpy(float), 1)
        r2 = float(np.corrcoef(touch, d.E_M)[0, 1] ** 2)
        out.append(Verdict("reading: E_M against the touching share at half the peak (a "
                           "line through the runs: the contacts that close on the way up "
                           "stiffen the sample, and a weaker paste peaks before they close)",
                           f"{slope:+.3f} E_mu per % touching, R^2 {r2:.3f}", INFO, runs))
    return out


# -- what each table and figure used -----------------------------------------------------------

POINTS = {1: "1 point at the centres", 2: "2 points at +-R t0", 3: "3 points at R, 120 deg"}


def _values(df: pd.DataFrame, key: str) -> list:
    if key not in df:
        return []
    vals = df[key].dropna().unique().tolist()
    return sorted(vals, key=lambda v: (isinstance(v, str), v))


def _join(vals) -> str:
    return ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in vals) or "n/a"


def reading(df: pd.DataFrame, markdown: bool = True) -> str:
    """Which displacement law, section, phi basis and point layout the rows ``df`` used."""
    pts = [POINTS.get(int(n), f"{int(n)} points") for n in _values(df, "cohesion.n_pts")]
    items = [("cohesion.displacement", _join(_values(df, "cohesion.displacement"))),
             ("cohesion.section", _join(_values(df, "cohesion.section"))),
             ("packing.phi_basis", _join(_values(df, "packing.phi_basis"))),
             ("points", "; ".join(pts) or "n/a"),
             ("R/r", _join(_values(df, "cohesion.R_over_r")))]
    if markdown:
        return "*Reading:* " + ", ".join(f"{k} `{v}`" for k, v in items) + "."
    return ", ".join(f"{k.split('.')[-1]} {v}" for k, v in items)


def basis(df: pd.DataFrame) -> str:
    return _join(_values(df, "packing.phi_basis"))


def key_label(key: str, df: pd.DataFrame | None = None) -> str:
    names = {"contact.mu_pp": "mu", "cohesion.R_over_r": "R/r", "cohesion.z": "z",
             "cohesion.sigma_r": "sigma_r", "seed": "seed", "cohesion.displacement": "law",
             "protocol": ""}  # its values name themselves
    if key == "packing.phi":
        return f"phi ({basis(df) if df is not None else 'disc'} basis)"
    return names.get(key, key)


# -- figures ------------------------------------------------------------------------------------

STRESS = "top platen stress (E_mu)"
DPI = 110
STYLES = ("-", "--", ":", "-.")


def new_figure(rows: pd.DataFrame, nrows: int = 1, ncols: int = 1, size=(7.0, 4.6),
               title: str = ""):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    fig.suptitle((f"{title}\n" if title else "") + reading(rows, markdown=False),
                 fontsize="small")
    return fig, axes


def save(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=DPI)
    os.replace(tmp, path)


def _colours(values) -> dict:
    import matplotlib

    values = list(values)
    if all(isinstance(v, (int, float, np.number)) for v in values) and len(values) > 2:
        cmap = matplotlib.colormaps["viridis"]
        return {v: cmap(x) for v, x in zip(values, np.linspace(0.0, 0.85, len(values)),
                                           strict=True)}
    cmap = matplotlib.colormaps["tab10"]
    return {v: cmap(k % 10) for k, v in enumerate(values)}


def _fmt_value(v) -> str:
    return f"{v:g}" if isinstance(v, (float, np.floating)) else str(v)


def draw_curves(ax, data: Data, rows: pd.DataFrame, colour: str, style: str | None = None,
                normalise: bool = False, labels=None) -> int:
    """The top platen's stress against the strain of ``rows``' runs, coloured by the key
    ``colour`` and drawn in the line style of ``style``; a legend of the keys' values
    (one entry a value, whatever the run count). Returns the curves drawn."""
    from matplotlib.lines import Line2D

    cvals = _values(rows, colour)
    svals = _values(rows, style) if style else []
    cmap = _colours(cvals)
    drawn = 0
    for r in rows.to_dict("records"):
        c = data.curves.get(r["run_id"])
        if c is None or c.empty:
            continue
        eps, sig = c.strain.to_numpy(float), c.stress_top.to_numpy(float)
        if normalise:
            k = int(np.argmax(sig))
            if sig[k] > 0 and eps[k] > 0:
                eps, sig = eps / eps[k], sig / sig[k]
        ls = STYLES[svals.index(r[style]) % len(STYLES)] if style else "-"
        ax.plot(eps, sig, color=cmap[r[colour]], ls=ls, lw=0.9)
        drawn += 1
    handles = [Line2D([], [], color=cmap[v], label=(labels or {}).get(
        v, f"{key_label(colour, rows)} = {_fmt_value(v)}")) for v in cvals]
    if len(svals) > 1:
        name = key_label(style, rows)
        handles += [Line2D([], [], color="0.3", ls=STYLES[k % len(STYLES)],
                           label=f"{name} = {_fmt_value(v)}" if name else _fmt_value(v))
                    for k, v in enumerate(svals)]
    if handles:
        ax.legend(handles=handles, fontsize="x-small", ncol=1 + (len(handles) > 8))
    ax.set_xlabel("strain / strain at the peak" if normalise else "axial strain")
    ax.set_ylabel("stress / peak stress" if normalise else STRESS)
    return drawn


def metric_panel(ax, df: pd.DataFrame, x: str, y, hue: str | None = None, labels=None,
                 ylabel: str | None = None):
    """Mean of ``y`` (a column, or a function of the rows giving a Series) against
    ``x``, error bars the standard deviation over the packings, one line per ``hue``."""
    groups = [(None, df)] if hue is None else list(df.groupby(hue, sort=True))
    cmap = _colours([v for v, _ in groups])
    for k, (v, g) in enumerate(groups):
        vals = g.assign(_y=y(g) if callable(y) else g[y])
        st = vals.groupby(x)._y.agg(["mean", "std", "count"]).sort_index()
        label = None if hue is None else (labels or {}).get(
            v, f"{key_label(hue, df)} = {_fmt_value(v)}")
        ax.errorbar(st.index, st["mean"], yerr=st["std"].fillna(0.0), marker="os^vD"[k % 5],
                    capsize=3, lw=1.2, color=cmap[v], label=label)
    ax.set_xlabel(key_label(x, df))
    if ylabel:
        ax.set_ylabel(ylabel)
    if hue is not None:
        ax.legend(fontsize="x-small")


def box_of(data: Data, packing: str):
    s = data.samples
    if s.empty or packing not in set(s.packing_id):
        return None
    r = s[s.packing_id == packing].iloc[0]
    return float(r.box_x0), float(r.box_y0), float(r.box_x1), float(r.box_y1)


def breakage_map(ax, data: Data, run: pd.Series, up_to: int | None, since: int | None = None,
                 title: str = "", diagonals: bool = True) -> None:
    """The run's breakages up to step ``up_to`` (all: None), those after ``since`` in
    red and the earlier ones grey, in the sample's box."""
    b = data.breakages.get(run.run_id, pd.DataFrame(columns=list(BREAKAGE_COLUMNS)))
    box = box_of(data, run.packing_id)
    sel = b if up_to is None else b[b.step <= up_to]
    old = sel[sel.step <= since] if since is not None else sel.iloc[:0]
    new = sel[sel.step > since] if since is not None else sel
    if box is not None:
        x0, y0, x1, y1 = box
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.5", lw=0.8)
        if diagonals:
            ax.plot([x0, x1], [y0, y1], [x0, x1], [y1, y0], color="0.75", lw=0.6, ls="--")
        ax.set_xlim(x0 - 2, x1 + 2)
        ax.set_ylim(y0 - 2, y1 + 2)
    size = float(np.clip(3000.0 / max(len(sel), 1), 0.5, 6.0))  # dots readable at any count
    ax.scatter(old.x, old.y, s=0.7 * size, color="0.6", lw=0)
    ax.scatter(new.x, new.y, s=size, color="tab:red", lw=0)
    ax.set_aspect("equal")
    ax.set_title(f"{title}{len(sel)} broken", fontsize="x-small")
    ax.set_xlabel("x (d)", fontsize="x-small")
    ax.set_ylabel("y (d)", fontsize="x-small")
    ax.tick_params(labelsize="x-small")


def stages(run: pd.Series, data: Data) -> list[tuple[str, int | None, float]]:
    """The paper's stages I-III of one run: (name, last step, strain): the first third
    of the pre-peak breakages, the peak, the stop."""
    c = data.curves.get(run.run_id)
    last = int(c.step.iloc[-1]) if c is not None and len(c) else None

    def strain(step):
        return float(np.interp(step, c.step, c.strain)) if c is not None and step else np.nan

    s1 = None if pd.isna(run.stage1_step) else int(run.stage1_step)
    return [("I", s1, strain(s1)), ("II", int(run.peak_step), strain(int(run.peak_step))),
            ("III", last, strain(last))]


def fig3(data: Data, b: pd.DataFrame, path: Path) -> None:
    """The paper's Fig. 3 for each seed: the stress-strain curve with the broken fraction
    on a second axis and the stages marked, and the breakage maps at stages I-III (the
    stage's new breakages in red)."""
    b = b.sort_values("seed")
    fig, axes = new_figure(b, len(b), 4, size=(13.0, 3.6 * len(b) + 0.6),
                           title="The benchmark (Fig. 3): stages I (the first third of the "
                           "pre-peak breakages), II (the peak), III (the stop)")
    for k, (_, r) in enumerate(b.iterrows()):
        ax = axes[k, 0]
        c = data.curves.get(r.run_id)
        st = stages(r, data)
        if c is not None:
            ax.plot(c.strain, c.stress_top, color="k", lw=0.9, label="top platen")
            ax.plot(c.strain, c.stress_bottom, color="0.6", lw=0.7, label="bottom platen")
            ax2 = ax.twinx()
            ax2.plot(c.strain, c.broken_fraction, color="tab:red", lw=0.9)
            ax2.set_ylabel("broken fraction (-)", color="tab:red", fontsize="small")
            ax2.tick_params(labelsize="x-small", colors="tab:red")
            for name, _, eps in st:
                if np.isfinite(eps):
                    ax.axvline(eps, color="tab:blue", lw=0.6, ls=":")
                    ax.annotate(name, (eps, 0.02), xycoords=("data", "axes fraction"),
                                fontsize="small", color="tab:blue")
            ax.legend(fontsize="x-small", loc="upper left")
        ax.set_title(f"seed {int(r.seed)}", fontsize="small")
        ax.set_xlabel("axial strain", fontsize="small")
        ax.set_ylabel(STRESS, fontsize="small")
        ax.tick_params(labelsize="x-small")
        prev = None
        for j, (name, step, eps) in enumerate(st):
            breakage_map(axes[k, j + 1], data, r, step, prev,
                         title=f"seed {int(r.seed)}, {name} (strain {eps:.4f}): ")
            prev = step
    save(fig, path)


# -- the report's sections ------------------------------------------------------------------------

def md_table(header: list[str], rows: list[list]) -> list[str]:
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows] + [""])


def verdict_table(vs: list[Verdict]) -> list[str]:
    return md_table(["criterion", "measured", "runs", "verdict"],
                    [[v.criterion, v.measured, v.runs, mark(v.ok)] for v in vs])


def cell(v, fmt: str = ".4g") -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "n/a"
    if isinstance(v, (float, np.floating)):
        return f"{v:{fmt}}"
    return str(v)


def mean_std(values, fmt: str = ".4g") -> str:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return "n/a"
    return f"{v.mean():{fmt}}" + (f" ± {np.std(v, ddof=1):{fmt}}" if len(v) > 1 else "")


def image(name: str, alt: str) -> str:
    return f"![{alt}](figures/paper/{name})"


def _heading(study: str, title: str, data: Data) -> list[str]:
    lines = [f"## {title}", "", f"The paper: {CLAIMS[study]}.", ""]
    for s in ([study] if study != "strength" else ["strength", "strength-qs"]):
        p = data.pending(s)
        if p:
            lines += [f"`{s}.csv`: {p}.", ""]
    return lines


def benchmark_section(data: Data, figures: Path) -> tuple[list[str], list[Verdict]]:
    study = "benchmark-seeds"
    lines = _heading(study, "The benchmark on three packings (seeds 0, 1, 2)", data)
    b = data.table(study).sort_values("seed") if len(data.table(study)) else pd.DataFrame()
    if b.empty:
        return lines + ["No benchmark run in the table.", ""], [
            Verdict("benchmark runs", "none", None)]
    lines += [reading(b), ""]
    rows = []
    for r in b.itertuples():
        rows.append([int(r.seed), f"{r.touching_start:.2%}", f"{r.touching_half_peak:.2%}",
                     f"{r.platen_bottom_per_d:.2f} / {r.platen_top_per_d:.2f}",
                     f"{r.E_M:.4f}", f"{r.E_M_r2:.5f}", f"{r.broken_fraction_half_peak:.3%}",
                     f"{r.nu_M:.3f}", f"{r.platen_mismatch_mean_pre_peak:.2%}",
                     f"{r.mismatch_mean_to_90:.2%}", f"{r.drop_after_peak:.0%}",
                     int(r.secondary_peaks), f"{r.peak_stress:.5f}", f"{int(r.peak_step):,}",
                     f"{r.diagonal_stop:.2f} x",
                     f"{r.top_fifth_stop:.1%} / {r.bottom_fifth_stop:.1%}",
                     f"{int(r.events_early)} / {int(r.events_late)} events of "
                     f"{int(r.n_third)}; {r.clustering_early:.2f} / "
                     f"{r.clustering_late:.2f} x random"])
    lines += md_table(["seed", "touching at the first row", "at half the peak",
                       "platens (per d) bottom / top", "E_M", "R^2", "broken at half peak",
                       "nu_M", "platen interval means, up to the peak", "up to 90 % of it",
                       "drop after the peak", "secondary peaks", "peak stress",
                       "steps to the peak", "breakages on the diagonals",
                       "breakages in the top / bottom fifth", "the first / last third "
                       "before the peak: events, their clustering"], rows)
    vs = benchmark_checks(b)
    lines += verdict_table(vs)
    # the steps to the peak of every run at the paper's V_c, whatever the study
    every = pd.concat([t.assign(study=s) for s, t in data.tables.items() if len(t)],
                      ignore_index=True)
    every = every[np.isclose(every["compression.velocity"], PAPER_VC)
                  & (every["packing.n_particles"] == b["packing.n_particles"].iloc[0])]
    if len(every):
        ps = every.drop_duplicates("run_id").peak_step
        lines += [f"Steps to the peak over every run at the paper's V_c and the benchmark's "
                  f"size ({len(ps)} runs of all the tables): {int(ps.min()):,}-"
                  f"{int(ps.max()):,}, median {int(ps.median()):,} (the paper: "
                  f"{STEPS_TO_PEAK[0]:,}-{STEPS_TO_PEAK[1]:,} to rupture).", ""]
    fig3(data, b, figures / "benchmark-fig3.png")
    lines += [image("benchmark-fig3.png", "benchmark: Fig. 3, curves and stages I-III"), ""]
    if "post_peak_fast" in b:
        from cdem.analysis.behaviour import FIFTH

        most = float(b[["top_fifth_stop", "bottom_fifth_stop"]].max().max())
        lines += [
            "*Where the fracture pattern stands.* The platens no longer gather the breakage "
            f"(the top and bottom fifths hold {most:.0%} of it at most, where an even spread "
            f"gives {FIFTH:.0%}). The cracks cross the sample "
            "(stage III above), but they are one or two tortuous shear cracks, not the "
            "paper's diagonal planes or cones: "
            f"{b.shear_share.min():.0%}-{b.shear_share.max():.0%} of the interactions break "
            "in shear, and on the seeds that fail fast most of the post-peak breakage comes "
            f"within {FAST_STEPS:,} steps of the peak "
            f"({', '.join(f'{v:.0%}' for v in b.post_peak_fast)}), while the stress falls to "
            f"{', '.join(f'{v:.0%}' for v in b.stress_fast_min)} of the peak. A crack that "
            "runs across the sample in a few elastic transits ends where it meets a platen "
            "or a side, so the top and bottom fifths differ, and one crack rarely follows a "
            "corner-to-corner diagonal. The stage-III pattern is that of a dynamic release "
            "after the peak. Of what could make it the paper's, slower loading and more "
            "damping of the release are measured below (where their tables have runs); "
            "confinement is not yet tested.", ""]
        lines += _slower_loading_reading(data, b)
        lines += _damping_reading(data, b)
        lines += _platens_reading(data, b)
        lines += _long_reading(data, b, figures)
        lines += _orientation_reading(data, b)
        lines += _pattern_spread_reading(data)
        lines += _band_reading(data, b)
        lines += _local_direction_reading(data)
    return lines, vs


def _pattern_spread_reading(data: Data) -> list[str]:
    """The diagonal concentration over the rotation study's runs (the three benchmark
    packings, both displacement laws, every R/r): how far the pattern moves with the law
    and R/r on one packing."""
    rot = data.table("rotation")
    if rot.empty or "diagonal_stop" not in rot:
        return []
    rows = []
    for law, g in rot.groupby("cohesion.displacement"):
        d = g.diagonal_stop
        rows.append([f"`{law}`", len(g), g.packing_id.nunique(),
                     f"{d.min():.2f}-{d.max():.2f} x", f"{d.median():.2f} x",
                     f"{int((d >= DIAGONAL_MIN).sum())} of {len(g)}"])
    per = rot.groupby("packing_id").diagonal_stop
    span = (per.max() - per.min())
    gap = DIAGONAL_MIN - float(rot.diagonal_stop.median())
    law_hits = ", ".join(f"{int((g.diagonal_stop >= DIAGONAL_MIN).sum())} of {len(g)} ({k})"
                         for k, g in rot.groupby("cohesion.displacement"))
    corr = rot.groupby("cohesion.displacement")[["cohesion.R_over_r", "diagonal_stop"]].apply(
        lambda g: g["cohesion.R_over_r"].corr(g.diagonal_stop, method="spearman"))
    every = pd.concat([t for t in data.tables.values() if len(t)], ignore_index=True)
    every = every.drop_duplicates("run_id")
    axis_lines = []
    if "crack_angle_post" in every:
        every = every[every["packing.n_particles"] == rot["packing.n_particles"].iloc[0]]
        line = every[every.crack_elongation_post >= CRACK_LINE]
        if len(line):
            diag = float(np.degrees(np.arctan(float((every.height / every.width).median()))))
            axis_lines = [
                "*Which way the cracks run* (the principal axis of each run's post-peak "
                "breakages, every run of every table at this size): "
                f"{len(line)} of {len(every)} runs break along one line (elongation >= "
                f"{CRACK_LINE:g}); their axes lie {line.crack_angle_post.min():.0f}-"
                f"{line.crack_angle_post.max():.0f} degrees from the horizontal, median "
                f"{line.crack_angle_post.median():.0f}, and "
                f"{(line.crack_angle_post <= 20).mean():.0%} within 20 degrees of it, where "
                f"the sample's diagonals lie at {diag:.0f} degrees "
                f"({int(((line.crack_angle_post - diag).abs() <= 10).sum())} within 10 "
                "degrees of them). A crack pair crossing in an X, the paper's pattern, has "
                "no single axis (a low elongation) and is not in this count. How a band "
                "across the loading axis deforms, while its bonds break in shear "
                f"({every.shear_share.min():.0%}-{every.shear_share.max():.0%} of the "
                "breakages), is measured below (*How the main crack deforms*).", ""]
    return axis_lines + [
        f"*The pattern against the law and R/r* (the rotation study: {rot.packing_id.nunique()}"
        " packings, each law, every R/r; "
        f"{int((rot.stop_reason == 'eps_max').sum())} runs to strain 0.006, "
        f"{int((rot.stop_reason != 'eps_max').sum())} to the post-peak stop, with "
        f"{rot[rot.stop_reason == 'eps_max'].n_breakages.median():.0f} and "
        f"{rot[rot.stop_reason != 'eps_max'].n_breakages.median():.0f} breakages (medians): "
        "the two stops mix in what follows):", "",
        *md_table(["law", "runs", "packings", "breakages on the diagonals", "median",
                   f"at least {DIAGONAL_MIN} x"], rows),
        "On one packing the diagonal concentration moves by "
        f"{span.min():.2f}-{span.max():.2f} x between its runs, against a gap of "
        f"{gap:+.2f} x from the median run up to the threshold; its rank correlation with "
        f"R/r is {', '.join(f'{v:+.2f} ({k})' for k, v in corr.items())}; runs at "
        f"{DIAGONAL_MIN} x or more: {law_hits}. The next suspects are the number of "
        "cracks (the paper's sample may crack more often before it fails) and the measure "
        "itself (a concentration on two corner-to-corner bands, blind to one inclined "
        "crack).", ""]


def _band_reading(data: Data, b: pd.DataFrame) -> list[str]:
    """Does the main crack compact or dilate? The area strain of the grain-centre
    triangles that the post-peak broken pairs border (``band_area_strain``), on the
    benchmark's packings, over every run at its size, and on the denser packings of
    benchmark-dense (an experiment on the cause)."""
    if "band_area_strain" not in b or b.band_area_strain.isna().all():
        return []
    rows = [[int(r.seed), f"{r.band_from_step:,.0f}-{r.band_to_step:,.0f}",
             f"{int(r.band_triangles)}", f"{r.band_area_strain:+.2%}", f"{r.band_shear:.3f}",
             f"{r.sample_area_strain:+.2%}", f"{r.crack_angle_post:.0f}"]
            for _, r in b.sort_values("seed").iterrows()]
    dense = data.table("benchmark-dense")
    exp_rows = []
    for study in ("benchmark-damping", "benchmark-platens"):
        t = data.table(study)
        if len(t) and "band_area_strain" in t:
            vals = t.sort_values("seed").band_area_strain
            exp_rows.append(f"`{study}` {_join(f'{v:+.1%}' for v in vals)}")
    compact = int((b.band_area_strain < 0).sum())
    lines = [
        "*How the main crack deforms* (`cdem.analysis.behaviour.post_peak_band`: the "
        "Delaunay triangles of the grain centres at the last snapshot before the peak that a "
        "pair broken after the peak borders, away from the free sides; their summed area's "
        "strain to the stop, below 0 when the band compacts, and their median shear strain; "
        "beside them, the whole interior's area strain):", "",
        *md_table(["seed", "steps", "triangles", "band area strain", "band shear",
                   "interior area strain", "crack axis (deg)"], rows),
        f"On the benchmark's {len(b)} packings the band's area strain is "
        f"{b.band_area_strain.min():+.1%} to {b.band_area_strain.max():+.1%} ({compact} of "
        f"{len(b)} compacting), its triangles' median shear strain "
        f"{b.band_shear.min():.3f}-{b.band_shear.max():.3f}, with "
        f"{b.shear_share.min():.0%}-{b.shear_share.max():.0%} of the breakages in shear; the "
        f"whole interior's area strain {b.sample_area_strain.min():+.2%} to "
        f"{b.sample_area_strain.max():+.2%}"
        + (f"; on the same packings in the experiments above: {'; '.join(exp_rows)}"
           if exp_rows else "") + ". "
        + (("On the benchmark's set-up the main crack is a band that compacts while it "
            f"shears: its grains close into the pore space (they fill {b.phi.median():.3f} of "
            "the area), where a shear band in a dense material dilates. The denser packings "
            "below test whether the pore space is what turns it across the load.")
           if compact == len(b) else
           f"{len(b) - compact} of the {len(b)} bands do not compact: pore collapse is not "
           "the crack's common mechanism."),
        ""]
    if dense.empty:
        return lines + ["*Denser packings* (`benchmark-dense`): no run yet.", ""]
    d = dense.sort_values("seed")
    rows = [[int(r.seed), f"{r.phi:.3f}", f"{r.touching_start:.2%}", f"{r.E_M:.4f}",
             f"{r.peak_stress:.5f}", f"{r.band_area_strain:+.2%}", f"{r.band_shear:.3f}",
             f"{r.diagonal_stop:.2f} x", f"{r.top_fifth_stop:.1%} / {r.bottom_fifth_stop:.1%}",
             f"{r.crack_angle_post:.0f} ({r.crack_elongation_post:.1f})"]
            for _, r in d.iterrows()]
    hits = int((d.diagonal_stop >= DIAGONAL_MIN).sum())
    dilate = int((d.band_area_strain > 0).sum())
    across = int((d.crack_angle_post <= 20).sum())
    if dilate == len(d) and across == len(d):
        verdict = (
            "Pore collapse does not set the crack's direction: on the denser packings every "
            "band dilates, as a shear band in a dense material does, and the cracks still "
            "run across the loading axis (every axis within 20 degrees of the horizontal), "
            f"with {hits} of {len(d)} packings at {DIAGONAL_MIN} x on the diagonals. What "
            "turns the crack is common to both packings.")
    elif hits == len(d):
        verdict = ("On the denser packings the diagonals hold on every packing: the pore "
                   "space is what the paper's pattern needs.")
    else:
        verdict = (f"On the denser packings {dilate} of {len(d)} bands dilate and {across} "
                   f"of {len(d)} cracks run within 20 degrees of the horizontal: no single "
                   "verdict on pore collapse.")
    return lines + [
        "*Denser packings, measured* (`benchmark-dense`, an experiment on the cause, not the "
        f"paper's model): the benchmark on packings of grain area fraction "
        f"{_join(sorted(d['packing.phi'].unique()))} (`phi_basis: grain`), seeds "
        f"{_join(sorted(d.seed.unique()))}:", "",
        *md_table(["seed", "grains' area fraction", "touching at the start", "E_M",
                   "peak stress", "band area strain", "band shear",
                   "breakages on the diagonals", "top / bottom fifth",
                   "crack axis (deg; elongation)"], rows),
        f"On the denser packings the band's area strain is "
        f"{_join(f'{v:+.1%}' for v in d.band_area_strain)} (on the benchmark's packings "
        f"{_join(f'{v:+.1%}' for v in b.sort_values('seed').band_area_strain)}), the "
        "diagonals hold "
        f"{_join(f'{v:.2f}' for v in d.diagonal_stop)} x ({hits} of {len(d)} at "
        f"{DIAGONAL_MIN} x or more), the crack axes lie "
        f"{_join(f'{v:.0f}' for v in d.crack_angle_post)} degrees from the horizontal, and "
        f"the touching pairs at the start are {_join(f'{v:.1%}' for v in d.touching_start)} "
        "of the interactions (the paper: about 2 %). " + verdict, ""]


def _beside(b: pd.DataFrame, t: pd.DataFrame, cols: list[str], key: str,
            suffix: str) -> pd.DataFrame:
    """The benchmark's runs ``b`` beside an experiment's ``t`` on the same packings: the
    columns ``cols``, the experiment's with ``suffix``, and its grid ``key``."""
    return b[cols].merge(t[cols + [key]], on=["seed", "packing_id"],
                         suffixes=("", suffix)).sort_values("seed")


def _pair_cell(r, key: str, fmt: str, suffix: str) -> str:
    """``benchmark / experiment`` of column ``key`` in a row of :func:`_beside`."""
    return f"{format(r[key], fmt)} / {format(r[key + suffix], fmt)}"


def _damping_reading(data: Data, b: pd.DataFrame) -> list[str]:
    """Does more damping of the release change it? benchmark-damping: the benchmark's
    packings of seeds 0 and 2 with the cohesive dashpots at ``cohesion.damping_ratio`` 4,
    beside the same packings at the paper's 1 (benchmark-seeds)."""
    damped = data.table("benchmark-damping")
    if damped.empty:
        return ["*More damping of the release:* `benchmark-damping.csv` has no run yet.", ""]
    cols = ["seed", "packing_id", "peak_stress", "E_M", "drop_after_peak", "post_peak_fast",
            "stress_fast_min", "diagonal_stop", "top_fifth_stop", "bottom_fifth_stop",
            "shear_share", "n_breakages"]
    m = _beside(b, damped, cols, "cohesion.damping_ratio", "_damped")
    if m.empty:
        return []

    def pair(r, key, fmt):
        return _pair_cell(r, key, fmt, "_damped")

    rows = [[int(r.seed), cell(r["cohesion.damping_ratio"], "g"), pair(r, "peak_stress", ".5f"),
             pair(r, "E_M", ".4f"), pair(r, "drop_after_peak", ".0%"),
             pair(r, "post_peak_fast", ".0%"), pair(r, "stress_fast_min", ".0%"),
             pair(r, "diagonal_stop", ".2f"),
             f"{r.top_fifth_stop:.1%} / {r.bottom_fifth_stop:.1%} -> "
             f"{r.top_fifth_stop_damped:.1%} / {r.bottom_fifth_stop_damped:.1%}",
             pair(r, "shear_share", ".0%"), pair(r, "n_breakages", ".0f")]
            for _, r in m.iterrows()]
    diag = m.diagonal_stop_damped
    return [
        "*More damping of the release, measured* (`benchmark-damping`, an experiment on the "
        "cause, not the paper's model). The same packings with the cohesive dashpots at "
        f"{_join(sorted(m['cohesion.damping_ratio'].unique()))} times the critical damping; "
        "each cell gives the paper's damping (1), then the stronger one:", "",
        *md_table(["seed", "damping ratio", "peak stress", "E_M", "drop after the peak",
                   f"post-peak breakage within {FAST_STEPS:,} steps",
                   "lowest stress in those steps", "breakages on the diagonals (x)",
                   "top / bottom fifth", "broken in shear", "breakages"], rows),
        f"Breakages on the diagonals with the stronger damping: "
        f"{', '.join(f'{v:.2f}' for v in diag)} x (the paper's pattern needs "
        f">= {DIAGONAL_MIN} x); the post-peak breakage within {FAST_STEPS:,} steps of the "
        f"peak: {', '.join(f'{v:.0%}' for v in m.post_peak_fast_damped)} (at the paper's "
        f"damping {', '.join(f'{v:.0%}' for v in m.post_peak_fast)}). "
        + (f"The stronger damping brings the diagonals on every packing tried ({len(m)})."
           if (diag >= DIAGONAL_MIN).all() else
           f"The stronger damping leaves {int((diag < DIAGONAL_MIN).sum())} of the {len(m)} "
           "packings below the diagonals' threshold: damping the release is not, alone, "
           "what the paper's pattern needs."), ""]


def _pattern_rows(m: pd.DataFrame, suffix: str) -> list[list]:
    """The rows of a pattern experiment beside the benchmark (:func:`_beside` or a merge by
    seed, the experiment's columns with ``suffix``): peak, E_M, nu_M and the diagonals as
    ``benchmark / experiment``, the fifths and the crack axis as ``benchmark -> experiment``."""
    def pair(r, key, fmt):
        return _pair_cell(r, key, fmt, suffix)

    return [[int(r.seed), pair(r, "peak_stress", ".5f"), pair(r, "E_M", ".4f"),
             pair(r, "nu_M", ".3f"), pair(r, "diagonal_stop", ".2f"),
             f"{r.top_fifth_stop:.1%} / {r.bottom_fifth_stop:.1%} -> "
             f"{r['top_fifth_stop' + suffix]:.1%} / {r['bottom_fifth_stop' + suffix]:.1%}",
             f"{r.crack_angle_post:.0f} ({r.crack_elongation_post:.1f}) -> "
             f"{r['crack_angle_post' + suffix]:.0f} "
             f"({r['crack_elongation_post' + suffix]:.1f})"]
            for _, r in m.iterrows()]


def _platens_reading(data: Data, b: pd.DataFrame) -> list[str]:
    """Do the platens' friction turn the crack? benchmark-platens: the benchmark's
    packings with frictionless platens (``contact.mu_pw`` 0), beside the same packings
    at the benchmark's 0.5 (benchmark-seeds)."""
    free = data.table("benchmark-platens")
    if free.empty:
        return ["*Frictionless platens:* `benchmark-platens.csv` has no run yet.", ""]
    cols = ["seed", "packing_id", "peak_stress", "E_M", "diagonal_stop", "top_fifth_stop",
            "bottom_fifth_stop", "crack_angle_post", "crack_elongation_post", "nu_M"]
    m = _beside(b, free, cols, "contact.mu_pw", "_free")
    if m.empty:
        return []

    rows = _pattern_rows(m, "_free")
    diag = m.diagonal_stop_free
    hits = int((diag >= DIAGONAL_MIN).sum())
    base_hits = int((m.diagonal_stop >= DIAGONAL_MIN).sum())
    change = diag.to_numpy() - m.diagonal_stop.to_numpy()
    return [
        "*Frictionless platens, measured* (`benchmark-platens`, an experiment on the cause, "
        "not the paper's model). The same packings with the platens' friction `mu_pw` "
        f"{_join(sorted(m['contact.mu_pw'].unique()))} instead of 0.5; each cell gives the "
        "benchmark's, then the frictionless one:", "",
        *md_table(["seed", "peak stress", "E_M", "nu_M", "breakages on the diagonals (x)",
                   "top / bottom fifth", "crack axis (deg; elongation)"], rows),
        f"Breakages on the diagonals on frictionless platens: "
        f"{_join(f'{v:.2f}' for v in diag)} x ({hits} of {len(m)} at {DIAGONAL_MIN} x or "
        f"more, against {base_hits} of {len(m)} with the benchmark's friction; a change of "
        f"{_join(f'{v:+.2f}' for v in change)} x). "
        + ("Freeing the platens brings the paper's pattern on every packing tried."
           if hits == len(m) else
           f"Freeing the platens does not bring the paper's pattern ({hits} of {len(m)} "
           f"packings at the threshold, {base_hits} before): the platens' friction is not, "
           "alone, what turns the crack."), ""]


# The strains at which benchmark-long reads the pattern (benchmark-seeds' stop first).
LONG_STRAINS = (0.006, 0.008, 0.010, 0.012)


def fig_long(data: Data, long: pd.DataFrame, path: Path) -> None:
    """benchmark-long's breakage maps: a row per seed, a map up to each of LONG_STRAINS
    (the breakages since the previous one in red)."""
    long = long.sort_values("seed")
    fig, axes = new_figure(long, len(long), len(LONG_STRAINS),
                           size=(3.2 * len(LONG_STRAINS), 3.6 * len(long) + 0.6),
                           title="The benchmark compressed on (benchmark-long): the breakages "
                           "up to each strain, those since the previous one in red")
    for k, (_, r) in enumerate(long.iterrows()):
        c = data.curves.get(r.run_id)
        prev = None
        for j, e in enumerate(LONG_STRAINS):
            ax = axes[k, j]
            if c is None or c.strain.max() < e - 1e-9:
                ax.set_axis_off()
                continue
            step = int(c.step[c.strain <= e].max())
            breakage_map(ax, data, r, step, prev, title=f"seed {int(r.seed)}, strain {e:g}: ")
            prev = step
    save(fig, path)


def _long_reading(data: Data, b: pd.DataFrame, figures: Path | None = None) -> list[str]:
    """Does the pattern become the paper's as the compression goes on? benchmark-long:
    the benchmark's packings to strain 0.012; the diagonal concentration and the top and
    bottom fifths of every breakage up to each of LONG_STRAINS, from the breakage
    tables."""
    from cdem.analysis.behaviour import diagonal_concentration, fifths

    long = data.table("benchmark-long")
    if long.empty:
        return ["*Longer compressions:* `benchmark-long.csv` has no run yet.", ""]
    rows, at = [], {e: [] for e in LONG_STRAINS}
    for _, r in long.sort_values("seed").iterrows():
        brk = data.breakages.get(r.run_id)
        if brk is None or brk.empty:
            continue
        box = box_of(data, r.packing_id)
        cells = [int(r.seed)]
        last = float(data.curves[r.run_id].strain.max()) if r.run_id in data.curves else np.nan
        for e in LONG_STRAINS:
            if e > last + 1e-9:
                cells.append("not reached")
                continue
            pts = brk.loc[brk.strain <= e, ["x", "y"]].to_numpy(float)
            d = diagonal_concentration(pts, box) if len(pts) else np.nan
            top, bottom = fifths(pts, box)
            at[e].append(d)
            cells.append(f"{d:.2f} x; {top:.0%} / {bottom:.0%} ({len(pts)})")
        rows.append(cells)
    if not rows:
        return []
    means = {e: (float(np.mean(v)), len(v)) for e, v in at.items() if v}
    hits = {e: int(sum(x >= DIAGONAL_MIN for x in v)) for e, v in at.items() if v}
    last_e = max(means)
    if figures is not None:
        fig_long(data, long, figures / "benchmark-long.png")
    verdict = (f"Packings with their breakages at {DIAGONAL_MIN} x or more on the diagonals: "
               f"{hits[last_e]} of {means[last_e][1]} at strain {last_e:g}, "
               f"{hits.get(LONG_STRAINS[0], 0)} at {LONG_STRAINS[0]:g}.")
    trend = ", ".join(f"{e:g}: {m:.2f} x" for e, (m, _) in means.items())
    return [
        "*Longer compressions, measured* (`benchmark-long`, an experiment on the reading, "
        "not the benchmark's stop). The paper's stage III comes after \"several minor "
        "peaks\", at a strain it does not give; benchmark-seeds stops at 0.006. The same "
        "packings compressed on to 0.012 (identical runs up to 0.006): each cell is the "
        "breakages' concentration on the diagonals, their shares in the top / bottom "
        "fifths and their number, counting every breakage up to that strain:", "",
        *md_table(["seed", *[f"up to strain {e:g}" for e in LONG_STRAINS]], rows),
        f"Mean diagonal concentration by strain: {trend}. {verdict} "
        + ("The later cracks bring the paper's pattern on every packing."
           if hits[last_e] == means[last_e][1] == len(rows) else
           "Compressing further does not bring the paper's pattern on every packing."), "",
        *([image("benchmark-long.png", "benchmark compressed on: breakages by strain"), ""]
          if figures is not None else [])]


# The studies whose post-peak cracks the local-direction reading measures.
DIRECTION_STUDIES = ("benchmark-seeds", "benchmark-long", "benchmark-damping",
                     "benchmark-dense", "benchmark-platens", "benchmark-orientation")


def _local_direction_reading(data: Data) -> list[str]:
    """Which way the cracks run where they run: the local direction of the post-peak
    breakages (``cdem.analysis.behaviour.local_axes``: the principal axis of each
    breakage's LOCAL_K nearest ones, where they lie along a line) and the share of it
    inclined 30-70 degrees from the horizontal, per run of the benchmark and its
    experiments, from the breakage tables."""
    from cdem.analysis.behaviour import INCLINED, LOCAL_K, inclined_share, local_axes

    lo, hi = INCLINED
    even = (hi - lo) / 90.0  # directions spread evenly over 0-90 degrees
    rows, shares, diag = [], {}, {}
    for study in DIRECTION_STUDIES:
        t = data.table(study)
        if t.empty:
            continue
        for _, r in t.sort_values("seed").iterrows():
            brk = data.breakages.get(r.run_id)
            if brk is None or brk.empty:
                continue
            post = brk[brk.step > r.peak_step]
            a = local_axes(post[["x", "y"]].to_numpy(float))
            if not len(a):
                continue
            share = inclined_share(a)
            shares.setdefault(study, []).append(share)
            diag.setdefault(study, []).append(r.diagonal_stop)
            rows.append([study, int(r.seed), len(post), len(a), f"{np.median(a):.0f}",
                         f"{share:.2f}", f"{r.crack_angle_post:.0f}",
                         f"{r.diagonal_stop:.2f}"])
    if not rows:
        return []
    bench = shares.get("benchmark-seeds", [])
    every = [v for vs in shares.values() for v in vs]
    out = [
        "*Which way the cracks run where they run* (`cdem.analysis.behaviour.local_axes`: "
        f"the principal axis of each post-peak breakage's {LOCAL_K} nearest ones, where they "
        "lie along a line, a stretch of a band longer than it is thick). The whole crack's "
        "axis and the diagonal bands see where the breakage lies; this sees the direction "
        f"of each stretch. The share of the local directions {lo:g}-{hi:g} degrees from the "
        f"horizontal would be {even:.2f} for directions spread evenly:", "",
        *md_table(["study", "seed", "post-peak breakages", "line-like", "median local "
                   "direction (deg)", f"share {lo:g}-{hi:g} deg", "whole crack's axis (deg)",
                   "on the diagonals (x)"], rows)]
    if bench:
        out += [f"On the benchmark the share is {_join(f'{v:.2f}' for v in bench)} against "
                f"{even:.2f} for an even spread, and {min(every):.2f}-{max(every):.2f} over "
                f"every run above ({sum(v > even for v in every)} of {len(every)} above "
                f"{even:.2f}). The stretches lean to the inclined, but the neighbourhoods "
                "overlap, so the runs' shares are not independent samples, and an even "
                "spread of directions is not a measured baseline for this geometry: the "
                "reading does not show the cracks to be the paper's inclined planes, nor "
                "rule it out.", ""]
    return out


def _orientation_reading(data: Data, b: pd.DataFrame) -> list[str]:
    """Do the grains' common orientation turn the crack? benchmark-orientation: the
    benchmark with random grain orientations on seeds 0-2 (new packings, so beside the
    benchmark's run of the same seed, not of the same packing)."""
    rnd = data.table("benchmark-orientation")
    if rnd.empty:
        return ["*Random grain orientations:* `benchmark-orientation.csv` has no run yet.", ""]
    cols = ["seed", "peak_stress", "E_M", "nu_M", "diagonal_stop", "top_fifth_stop",
            "bottom_fifth_stop", "crack_angle_post", "crack_elongation_post"]
    m = b[cols].merge(rnd[cols], on="seed", suffixes=("", "_rnd")).sort_values("seed")
    if m.empty:
        return []

    rows = _pattern_rows(m, "_rnd")
    diag = m.diagonal_stop_rnd
    hits = int((diag >= DIAGONAL_MIN).sum())
    fr = [fifths_ratio(t, bt) for t, bt in zip(m.top_fifth_stop_rnd, m.bottom_fifth_stop_rnd,
                                               strict=True)]
    even = int(sum(f <= FIFTHS_MAX for f in fr))
    return [
        "*Random grain orientations, measured* (`benchmark-orientation`, an experiment on the "
        "cause, not the paper's model). The benchmark's pentagons all stand at pi/2 (a vertex "
        "up, a flat face down); the paper's share one \"arbitrary\" orientation. The same "
        "config with random orientations (new packings of the same seeds); each cell gives "
        "the benchmark's run of that seed, then the random one:", "",
        *md_table(["seed", "peak stress", "E_M", "nu_M", "breakages on the diagonals (x)",
                   "top / bottom fifth", "crack axis (deg; elongation)"], rows),
        f"Breakages on the diagonals with random orientations: "
        f"{_join(f'{v:.2f}' for v in diag)} x ({hits} of {len(m)} at {DIAGONAL_MIN} x or "
        f"more); top and bottom fifths within {FIFTHS_MAX} x of each other on {even} of "
        f"{len(m)}. "
        + ("Random orientations bring the paper's pattern on every packing tried."
           if hits == len(m) and even == len(m) else
           "Random orientations do not bring the paper's pattern on every packing: the "
           "common orientation is not, alone, what turns the crack."), ""]


def _slower_loading_reading(data: Data, b: pd.DataFrame) -> list[str]:
    """Does slower loading change the release? The strength study's runs below the
    benchmark's sigma_r, loaded at the paper's V_c and again at V_c sigma_r / 5e-3
    (strength-qs, the same packing): their diagonal concentration, top / bottom fifths
    and the share of the post-peak breakage within FAST_STEPS of the peak. And the
    platen's travel in those steps against its travel to the peak (the benchmark)."""
    fast, slow = data.table("strength"), data.table("strength-qs")
    if fast.empty or slow.empty:
        return []
    keys = ["cohesion.sigma_r", "packing_id", "seed"]
    cols = ["compression.velocity", "diagonal_stop", "top_fifth_stop", "bottom_fifth_stop",
            "post_peak_fast"]
    m = fast[keys + cols].merge(slow[keys + cols], on=keys, suffixes=("", "_qs"))
    m = m[m["compression.velocity_qs"] < m["compression.velocity"]].sort_values(keys[0])
    if m.empty:
        return []
    rows = [[cell(r["cohesion.sigma_r"], "g"),
             f"{r['compression.velocity'] / r['compression.velocity_qs']:.1f}",
             f"{r.diagonal_stop:.2f} / {r.diagonal_stop_qs:.2f} x",
             f"{r.top_fifth_stop:.1%} / {r.top_fifth_stop_qs:.1%}",
             f"{r.bottom_fifth_stop:.1%} / {r.bottom_fifth_stop_qs:.1%}",
             f"{r.post_peak_fast:.0%} / {r.post_peak_fast_qs:.0%}"] for _, r in m.iterrows()]
    travel = (FAST_STEPS / b.peak_step).to_numpy()  # V dt cancels: the same V and dt
    ratio = m["compression.velocity"] / m["compression.velocity_qs"]
    dd = m.diagonal_stop_qs - m.diagonal_stop
    return [
        "*Slower loading, measured.* The strength study loaded the same packing at the "
        "paper's V_c and again at V_c sigma_r / 5e-3 (strength-qs), slower by the factor "
        "below. Each cell gives the value at V_c, then the value when loaded slower:", "",
        *md_table(["sigma_r", "slower by", "breakages on the diagonals", "top fifth",
                   "bottom fifth", f"post-peak breakage within {FAST_STEPS:,} steps"], rows),
        f"Loaded {ratio.min():.1f}-{ratio.max():.0f} times slower, the diagonal concentration "
        f"changes by {dd.min():+.2f} to {dd.max():+.2f} x (it is "
        f"{m.diagonal_stop_qs.min():.2f}-{m.diagonal_stop_qs.max():.2f} x; "
        f"{int((m.diagonal_stop_qs >= DIAGONAL_MIN).sum())} of {len(m)} runs at "
        f"{DIAGONAL_MIN} x or more, against {int((m.diagonal_stop >= DIAGONAL_MIN).sum())} at "
        f"V_c), and {m.post_peak_fast_qs.min():.0%}-{m.post_peak_fast_qs.max():.0%} of the "
        f"post-peak breakage still comes within {FAST_STEPS:,} steps of the peak (at V_c "
        f"{m.post_peak_fast.min():.0%}-{m.post_peak_fast.max():.0%}). On the benchmark, "
        f"the platen travels in those steps {travel.min():.1%}-{travel.max():.1%} of its "
        "travel to the peak (at constant speed from the first step): the release runs on "
        "the elastic energy stored in the sample, not on the platen's motion. "
        f"{m.packing_id.nunique()} packing(s) (seed {_join(sorted(m.seed.unique()))}).", ""]


def samples_section(data: Data) -> tuple[list[str], list[Verdict]]:
    s = data.samples
    lines = ["## The samples", "",
             "Every sample the studies packed (`samples.csv`): grains per d of width on "
             "each platen, pairs within 1e-4 d (touching) and 1e-3 d as a share of the "
             "cohesive interactions, the fabric anisotropy of the contact and bond normals "
             "(a = 2 (F1 - F2): 0 isotropic, 2 all parallel), and the packing's wall time "
             "(its phases; each packed while another run used the second core).", ""]
    if s.empty:
        return lines + ["No sample in the table.", ""], [Verdict("samples", "none", None)]
    lines += [f"*Reading:* packing.phi_basis `{_join(_values(s, 'phi_basis'))}`, the network's "
              f"cohesion.section `{_join(_values(s, 'cohesion.section'))}` (the law and the "
              "points are the runs': their sections say which).", ""]
    rows = [[f"`{r.packing_id[:8]}`", cell(r.phi_target, "g"), r.phi_basis,
             cell(r.z_target, "g"), int(r.seed), f"{r.phi_grain:.3f}", f"{r.phi_disc:.3f}",
             f"{r.z:.3f}", f"{r.z_bulk:.3f}", f"{r.bottom_per_d:.2f}", f"{r.top_per_d:.2f}",
             cell(r.share_within_1e_04, ".2%"), cell(r.share_within_1e_03, ".2%"),
             f"{r.fabric_contacts:.3f} ({int(r.n_contacts)})", f"{r.fabric_bonds:.3f}",
             f"{r.pack_wall_time_s:.0f}", r.studies] for r in _sample_records(s)]
    lines += md_table(["sample", "phi", "basis", "z asked", "seed", "phi_grain", "phi_disc",
                       "z", "z_bulk", "bottom platen / d", "top platen / d", "touching",
                       "within 1e-3 d", "fabric of contacts (count)", "fabric of bonds",
                       "packing (s)", "studies"], rows)
    vs = sample_checks(s)
    return lines + verdict_table(vs), vs


def _sample_records(s: pd.DataFrame):
    """The rows of ``samples.csv`` as records with identifier-safe names."""
    t = s.rename(columns={"packing.phi": "phi_target", "cohesion.z": "z_target",
                          "share_within_1e-04": "share_within_1e_04",
                          "share_within_1e-03": "share_within_1e_03"})
    return list(t.itertuples(index=False, name="Sample"))


def default_law(data: Data) -> str:
    """The paper configs' displacement law: the benchmark's (``paper`` without its table)."""
    laws = _values(data.table("benchmark-seeds"), "cohesion.displacement")
    return laws[0] if len(laws) == 1 else "paper"


def _no_runs(lines: list[str], study: str) -> tuple[list[str], list[Verdict]]:
    return lines + [f"No run of `{study}.csv` in the tables.", ""], [
        Verdict(f"{study} runs", "none", None)]


def rotation_section(data: Data, figures: Path) -> tuple[list[str], list[Verdict]]:
    study = "rotation"
    lines = _heading(study, "Rotation resistance R/r, under both displacement laws", data)
    t = data.table(study)
    if t.empty:
        return _no_runs(lines, study)
    lines += [reading(t), ""]
    law_key, rr = "cohesion.displacement", "cohesion.R_over_r"
    default = default_law(data)
    laws = sorted(_values(t, law_key), key=lambda v: v != default)
    lines += [f"Each packing's E_M over its own E_M at R/r = 0, then the mean and the standard "
              f"deviation over the packings. The paper configs' law is `{default}` (the "
              "benchmark's); docs/model-choices.md, section 1, derives why R can act only "
              "through the contacts under it.", ""]
    rows, vs = [], []
    for law in laws:
        g = t[t[law_key] == law]
        ratio = rotation_ratios(g)
        for v, gg in g.groupby(rr):
            change = (ratio[v] - 1) * 100 if v in ratio else pd.Series(dtype=float)
            rows.append([law + (" (default)" if law == default else ""), f"{v:g}", len(gg),
                         mean_std(gg.E_M), mean_std(change, ".2f") + " %",
                         mean_std(gg.touching_half_peak * 100, ".2f") + " %",
                         mean_std(gg.peak_stress, ".4g")])
        vs += rotation_checks(g, law)
    lines += md_table(["law", "R/r", "runs", "E_M", "E_M / E_M(R/r 0) - 1",
                       "touching at half the peak", "peak stress"], rows)
    lines += verdict_table(vs)
    fig, axes = new_figure(t, size=(6.5, 4.4), title="E_M against R/r (Fig. 8): the change "
                           "from R/r = 0, mean and spread over the packings")
    ax = axes[0, 0]
    for k, law in enumerate(laws):
        r = rotation_ratios(t[t[law_key] == law])
        if r.empty:
            continue
        pc = (r - 1) * 100
        ax.errorbar(pc.columns, pc.mean(), yerr=pc.std(ddof=1).fillna(0.0), marker="os"[k % 2],
                    capsize=3, label=f"law {law}" + (" (default)" if law == default else ""))
    ax.axhline(20, color="0.5", ls=":", lw=0.8, label="the paper: up to +20 %")
    ax.set_xlabel("R/r")
    ax.set_ylabel("E_M / E_M(R/r = 0) - 1 (%)")
    ax.legend(fontsize="x-small")
    save(fig, figures / "rotation-E_M.png")
    fig, axes = new_figure(t, 1, len(laws), size=(5.0 * len(laws), 4.2),
                           title="Rotation study: the curves")
    for k, law in enumerate(laws):
        g = t[t[law_key] == law]
        draw_curves(axes[0, k], data, g, rr, "seed")
        axes[0, k].set_title(f"law {law}", fontsize="small")
    save(fig, figures / "rotation-curves.png")
    lines += [image("rotation-E_M.png", "rotation: E_M change against R/r"), "",
              image("rotation-curves.png", "rotation: curves"), ""]
    lines += mechanism(data, t, figures, laws)
    return lines, vs


def mechanism_rows(lin: pd.DataFrame) -> pd.DataFrame:
    """E_M(R/r 2) / E_M(R/r 0) of the linear model per law, contact kind and gap: the mean
    over the samples, beside the mean contact share."""
    keys = ["law", "contacts", "gap_max"]
    e = lin.pivot_table(index=["sample", *keys], columns="R_over_r", values="E_M")
    share = lin.groupby(["sample", *keys]).contact_share.mean()
    per = pd.DataFrame({"ratio": e[2.0] / e[0.0], "share": share}).reset_index()
    out = per.groupby(keys).agg(ratio=("ratio", "mean"), ratio_std=("ratio", "std"),
                                share=("share", "mean"), samples=("ratio", "count"))
    order = {"none": 0, "frictionless": 1, "stuck": 2}
    return out.reset_index().sort_values(["law", "contacts", "gap_max"],
                                         key=lambda c: c.map(order) if c.name == "contacts"
                                         else c)


def contact_runs(t: pd.DataFrame) -> pd.DataFrame:
    """E_M(R/r 2) / E_M(R/r 0) of the runs of ``rotation-contacts.csv`` per phi basis,
    phi and mu (each packing's ratio, then the mean), beside the touching shares (the
    mean over the R/r runs) at the start and at half the peak."""
    keys = ["packing.phi_basis", "packing.phi", "contact.mu_pp"]
    rows = []
    for k, g in t.groupby(keys):
        r = rotation_ratios(g)
        if 2.0 not in r.columns:
            continue
        rows.append({**dict(zip(keys, k, strict=True)), "ratio": float(r[2.0].mean()),
                     "ratio_std": _std(r[2.0]), "packings": int(r[2.0].notna().sum()),
                     "start": float(g.touching_start.mean()),
                     "half": float(g.touching_half_peak.mean()),
                     "n_particles": _join(_values(g, "packing.n_particles")),
                     "law": _join(_values(g, "cohesion.displacement"))})
    return pd.DataFrame(rows)


def mechanism(data: Data, t: pd.DataFrame, figures: Path, laws: list[str]) -> list[str]:
    """The linear model's E_M(R/r 2) / E_M(R/r 0) against the contact share
    (``docs/data/rotation/linear.csv``), the dynamic runs of ``rotation-contacts.csv``
    (denser samples, friction on and off) and of ``rotation.csv`` beside it."""
    lines = ["### The mechanism: E_M(R/r 2) / E_M(R/r 0) against the contact share", ""]
    lin = data.linear if data.linear is not None and len(data.linear) else None
    m = mechanism_rows(lin) if lin is not None else pd.DataFrame()
    if lin is None:
        lines += ["`docs/data/rotation/linear.csv` (scripts/rotation_mechanism.py) is not in "
                  "the repository yet.", ""]
    else:
        lines += [f"`docs/data/rotation/linear.csv` (scripts/rotation_mechanism.py, "
                  f"{lin['sample'].nunique()} samples, phi basis "
                  f"{_join(_values(lin, 'phi_basis'))}): the static modulus of the linearised "
                  "sample with the pairs within a gap of touching as contacts (frictionless "
                  "or sticking), E_M(R/r 2) / E_M(R/r 0) against their share of the cohesive "
                  "interactions; points: 2 at +-R t0.", ""]
        lines += md_table(["law", "contacts", "gap (d)", "contact share", "E_M(2) / E_M(0)",
                           "samples"],
                          [[r.law, r.contacts, f"{r.gap_max:g}", f"{r.share:.2%}",
                            f"{r.ratio:.4f}" + (f" ± {r.ratio_std:.4f}" if r.samples > 1
                                                else ""), int(r.samples)]
                           for r in m.itertuples()])
    rc = data.table("rotation-contacts")
    c = contact_runs(rc) if len(rc) else pd.DataFrame()
    pending = data.pending("rotation-contacts")
    if len(c):
        lines += [f"The dynamic runs of `rotation-contacts.csv` ({c.n_particles.iloc[0]} "
                  "grains, R/r 0 and 2, stopped after the peak"
                  + (f"; {pending}" if pending else "") + "):", "", reading(rc), ""]
        lines += md_table(["phi basis", "phi", "mu", "touching at the start",
                           "at half the peak", "E_M(2) / E_M(0)", "packings"],
                          [[r[0], f"{r[1]:g}", f"{r[2]:g}", f"{r.start:.2%}", f"{r.half:.2%}",
                            f"{r.ratio:.4f}" + (f" ± {r.ratio_std:.4f}" if r.packings > 1
                                                else ""), r.packings]
                           for r in c.itertuples(index=False)])
    else:
        lines += [f"`rotation-contacts.csv` (the dynamic runs as the contact share grows): "
                  f"{pending or 'no run with R/r 0 and 2 yet'}.", ""]
    dyn = []
    for law in laws:
        g = t[t["cohesion.displacement"] == law]
        r = rotation_ratios(g)
        if 2.0 in r.columns:
            dyn.append((law, float(g.touching_half_peak.mean()), float(r[2.0].mean()),
                        _std(r[2.0])))
    if dyn:
        lines += ["The runs of `rotation.csv` beside them: " + "; ".join(
            f"law {law}: touching at half the peak {s:.2%} (mean), E_M(2) / E_M(0) {v:.4f}"
            for law, s, v, _ in dyn) + ".", ""]
    if lin is None and c.empty:
        return lines
    fig, axes = new_figure(pd.concat([rc, t]) if len(rc) else t, size=(7.2, 4.8),
                           title="E_M(R/r 2) / E_M(R/r 0) against the contact share (lines: "
                           "the linear model; points: the runs, at half the peak)")
    ax = axes[0, 0]
    colours = _colours(laws or ["paper", "objective"])
    lines_of = m[m.contacts != "none"].groupby(["law", "contacts"]) if len(m) else []
    for (law, kind), g in lines_of:
        base = m[(m.law == law) & (m.contacts == "none")]
        x = np.concatenate([[0.0], g.share.to_numpy()]) if len(base) else g.share.to_numpy()
        y = np.concatenate([base.ratio.to_numpy()[:1], g.ratio.to_numpy()]) if len(base) \
            else g.ratio.to_numpy()
        ax.plot(100 * x, 100 * (y - 1), marker=".", ls="--" if kind == "stuck" else "-",
                color=colours.get(law, "k"), label=f"linear, law {law}, {kind}")
    for law, sh, v, sd in dyn:
        ax.errorbar([100 * sh], [100 * (v - 1)], yerr=[100 * np.nan_to_num(sd)], marker="*",
                    ms=10, capsize=3, ls="none", color=colours.get(law, "k"),
                    label=f"rotation.csv, law {law}")
    for k, (mu, g) in enumerate(c.groupby("contact.mu_pp") if len(c) else []):
        ax.plot(100 * g.half, 100 * (g.ratio - 1), marker="os^"[k % 3], ls="none",
                color=colours.get(g.law.iloc[0], "k"), mfc="none",
                label=f"rotation-contacts.csv, mu {mu:g} (law {g.law.iloc[0]})")
        for r in g.itertuples(index=False):
            ax.annotate(f"{r[0]} {r[1]:g}", (100 * r.half, 100 * (r.ratio - 1)),
                        fontsize="xx-small", xytext=(3, 3), textcoords="offset points")
    ax.axhline(20, color="0.5", ls=":", lw=0.8, label="the paper: up to +20 %")
    ax.set_xlabel("contact share of the cohesive interactions (%)")
    ax.set_ylabel("E_M(R/r 2) / E_M(R/r 0) - 1 (%)")
    ax.legend(fontsize="x-small")
    save(fig, figures / "rotation-mechanism.png")
    return lines + [image("rotation-mechanism.png", "rotation: the mechanism"), ""]


def friction_section(data: Data, figures: Path) -> tuple[list[str], list[Verdict]]:
    study = "friction"
    lines = _heading(study, "Friction against phi", data)
    t = data.table(study)
    if t.empty:
        return _no_runs(lines, study)
    lines += [reading(t), ""]
    mu, phi = "contact.mu_pp", "packing.phi"
    rows = []
    for (p, m), g in t.groupby([phi, mu]):
        base = t[(t[phi] == p) & (t[mu] == 0.0)].set_index("seed").E_M
        change = (g.set_index("seed").E_M / base - 1).dropna() * 100
        rows.append([f"{p:g}", f"{m:g}", len(g), mean_std(g.E_M),
                     mean_std(change, ".2f") + " %" if len(change) else "n/a",
                     mean_std(g.nu_M, ".4f"), mean_std(g.touching_start * 100, ".2f") + " %",
                     mean_std(1 - g.drop_after_peak, ".3f"),
                     ", ".join(str(int(v)) for v in g.sort_values("seed").secondary_peaks),
                     ", ".join(sorted(set(g.stop_reason)))])
    lines += md_table([key_label(phi, t), "mu", "packings", "E_M", "E_M / E_M(mu 0) - 1",
                       "nu_M", "touching at the start", "post-peak minimum / peak",
                       "secondary peaks (by seed)", "stop"], rows)
    vs = friction_checks(t)
    lines += verdict_table(vs)

    base = t[t[mu] == 0.0].groupby([phi, "seed"]).E_M.mean()
    t = t.assign(E_M_rel=t.E_M.to_numpy() / base.reindex(
        pd.MultiIndex.from_frame(t[[phi, "seed"]])).to_numpy())
    fig, axes = new_figure(t, size=(6.5, 4.4), title="Fig. 6a: E_M / E_M(mu = 0) per packing, "
                           "mean and spread")
    metric_panel(axes[0, 0], t, mu, "E_M_rel", hue=phi, ylabel="E_M / E_M(mu = 0) (-)")
    save(fig, figures / "friction-E_M.png")
    fig, axes = new_figure(t, size=(6.5, 4.4), title="Fig. 6b: nu_M against mu, mean and "
                           "spread over the packings")
    metric_panel(axes[0, 0], t, mu, "nu_M", hue=phi, ylabel="nu_M (-)")
    save(fig, figures / "friction-nu_M.png")
    dense = t[np.isclose(t[phi], 0.84) & t[mu].isin([0.0, 0.3])]
    both = [s for s in sorted(dense.seed.unique()) if dense[dense.seed == s][mu].nunique() == 2]
    seed = 1 if 1 in both else (both[0] if both else None)
    fig, axes = new_figure(dense, size=(6.5, 4.4), title=f"Fig. 7: {key_label(phi, t)} 0.84, "
                           "mu 0 against 0.3"
                           + (f" (seed {seed})" if seed is not None else ""))
    if seed is not None:
        g = dense[dense.seed == seed]
        draw_curves(axes[0, 0], data, g, mu, labels={
            v: f"mu = {v:g}: post-peak minimum {1 - r.drop_after_peak:.0%} of the peak, "
            f"{int(r.secondary_peaks)} secondary peaks" for v, r in
            zip(g[mu], g.itertuples(), strict=True)})
    save(fig, figures / "friction-fig7.png")
    phis = _values(t, phi)
    fig, axes = new_figure(t, 1, len(phis), size=(4.6 * len(phis), 4.0),
                           title="Friction study: the curves")
    for k, p in enumerate(phis):
        draw_curves(axes[0, k], data, t[t[phi] == p], mu, "seed")
        axes[0, k].set_title(f"{key_label(phi, t)} = {p:g}", fontsize="small")
    save(fig, figures / "friction-curves.png")
    lines += [image("friction-E_M.png", "friction: Fig. 6a") + " "
              + image("friction-nu_M.png", "friction: Fig. 6b"), "",
              image("friction-fig7.png", "friction: Fig. 7"), "",
              image("friction-curves.png", "friction: curves"), ""]
    return lines, vs


def _run_table(t: pd.DataFrame, x: str, extra: list[tuple[str, str, str]]) -> list[str]:
    base = [("E_M", "E_M", ".4g"), ("E_M_r2", "R^2", ".5f"), ("nu_M", "nu_M", ".4f"),
            ("peak_stress", "peak stress", ".4g"), ("peak_strain", "peak strain", ".4g"),
            ("secondary_peaks", "secondary peaks", "d"),
            ("secondary_amplitude", "secondary amplitude", ".3f"),
            ("final_stress_over_peak", "final stress / peak", ".3f")]
    cols = base + extra + [("peak_step", "steps to the peak", ","), ("steps", "steps", ","),
                           ("stop_reason", "stop", "")]
    rows = []
    for r in t.sort_values([x, "seed"]).to_dict("records"):
        rows.append([cell(r[x], "g"), int(r["seed"])] + [
            (f"{int(r[c]):{f}}" if f in ("d", ",") and pd.notna(r[c]) else cell(r[c], f or "s"))
            for c, _, f in cols])
    return md_table([key_label(x, t), "seed"] + [n for _, n, _ in cols], rows)


def phi_section(data: Data, figures: Path) -> tuple[list[str], list[Verdict]]:
    study = "phi"
    lines = _heading(study, "Solid fraction phi", data)
    t = data.table(study)
    if t.empty:
        return _no_runs(lines, study)
    x = "packing.phi"
    lines += [reading(t), ""]
    lines += _run_table(t, x, [("phi_grain", "phi_grain", ".4f"), ("z", "z", ".3f"),
                               ("z_bulk", "z_bulk", ".3f")])
    vs = phi_checks(t)
    lines += verdict_table(vs)
    fig, axes = new_figure(t, size=(6.5, 4.4), title="E_M against phi")
    metric_panel(axes[0, 0], t, x, "E_M", ylabel="E_M (E_mu)")
    save(fig, figures / "phi-E_M.png")
    fig, axes = new_figure(t, size=(7.0, 4.6), title="phi study: the curves")
    draw_curves(axes[0, 0], data, t, x, "seed")
    save(fig, figures / "phi-curves.png")
    return lines + [image("phi-E_M.png", "phi: E_M") + " "
                    + image("phi-curves.png", "phi: curves"), ""], vs


def coordination_section(data: Data, figures: Path) -> tuple[list[str], list[Verdict]]:
    study = "coordination"
    lines = _heading(study, "Coordination z", data)
    t = data.table(study)
    if t.empty:
        return _no_runs(lines, study)
    x = "cohesion.z"
    lines += [reading(t), "",
              "Residual stiffness: the least-squares slope of the top stress against the "
              "strain over the rows from the post-peak minimum to the end (the broken "
              "sample's reloading; 0 for a sample that stays unloaded, n/a when the stress "
              "still falls at the stop), in E_mu and over E_M; residual stress: those rows' "
              "mean stress over the peak (`cdem.analysis.behaviour.residual_stiffness`).", ""]
    t = t.assign(residual_over_E_M=t.residual_stiffness / t.E_M)
    lines += _run_table(t, x, [("residual_stiffness", "residual stiffness", ".4g"),
                               ("residual_over_E_M", "residual stiffness / E_M", ".4f"),
                               ("residual_stress", "residual stress / peak", ".3f"),
                               ("localisation_stop", "localisation at the stop", ".3f"),
                               ("z", "z", ".3f"), ("z_bulk", "z_bulk", ".3f")])
    vs = coordination_checks(t)
    lines += verdict_table(vs)
    fig, axes = new_figure(t, size=(6.5, 4.4), title="E_M against z")
    metric_panel(axes[0, 0], t, x, "E_M", ylabel="E_M (E_mu)")
    save(fig, figures / "coordination-E_M.png")
    fig, axes = new_figure(t, size=(7.0, 4.6), title="Coordination study: the curves")
    draw_curves(axes[0, 0], data, t, x, "seed")
    save(fig, figures / "coordination-curves.png")
    d = t.sort_values([x, "seed"])
    fig, axes = new_figure(d, 1, len(d), size=(3.2 * len(d), 4.4),
                           title="Breakages at the stop")
    for k, (_, r) in enumerate(d.iterrows()):
        breakage_map(axes[0, k], data, r, None, title=f"z = {r[x]:g}, seed {int(r.seed)}: ")
    save(fig, figures / "coordination-broken.png")
    return lines + [image("coordination-E_M.png", "coordination: E_M") + " "
                    + image("coordination-curves.png", "coordination: curves"), "",
                    image("coordination-broken.png", "coordination: breakage maps"), ""], vs


PROTOCOLS = {"strength": "V_c fixed (the paper's protocol)",
             "strength-qs": "V_c scaled with sigma_r"}


def strength_section(data: Data, figures: Path) -> tuple[list[str], list[Verdict]]:
    from matplotlib.ticker import NullFormatter

    lines = _heading("strength", "Strength sigma_r", data)
    parts = [data.table(s).assign(protocol=PROTOCOLS[s]) for s in PROTOCOLS if
             len(data.table(s))]
    if not parts:
        return _no_runs(lines, "strength")
    both = pd.concat(parts, ignore_index=True)
    lines += [reading(both), "",
              "Two protocols: the paper's, V_c = 2e-5 for every sigma_r (`strength.csv`), "
              "and V_c = 2e-5 sigma_r / 5e-3 with eps_max = 0.006 sigma_r / 5e-3 "
              "(`strength-qs.csv`), so that every run takes the benchmark's steps to its "
              "peak and as many elastic-wave transits of the sample.", ""]
    vs = []
    x = "cohesion.sigma_r"
    for s, label in PROTOCOLS.items():
        t = data.table(s)
        lines += [f"### {label} (`{s}.csv`)", ""]
        if t.empty:
            lines += ["No run in the table.", ""]
            vs.append(Verdict(f"{s} runs", "none", None))
            continue
        lines += _run_table(t, x, [("compression.velocity", "V_c", ".3g"),
                                   ("start_jump", "start jump / peak", ".1%"),
                                   ("transits_to_peak", "transits to the peak", ".1f")])
        v = strength_checks(t, s)
        for item in v:
            item.criterion = f"{label}: {item.criterion}"
        lines += verdict_table(v)
        vs += v
    fig, axes = new_figure(both, 1, 3, size=(13.0, 4.2),
                           title="E_M, peak / sigma_r and peak strain / sigma_r against sigma_r")
    for ax, (y, name) in zip(axes[0], (("E_M", "E_M (E_mu)"),
                                       (lambda g: g.peak_stress / g[x], "peak / sigma_r (-)"),
                                       (lambda g: g.peak_strain / g[x],
                                        "peak strain / sigma_r (1/E_mu)")), strict=True):
        metric_panel(ax, both, x, y, hue="protocol", ylabel=name, labels={
            v: v for v in PROTOCOLS.values()})
        ax.set_xscale("log")
        ticks = _values(both, x)
        ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("sigma_r (E_mu)")
    save(fig, figures / "strength-measures.png")
    fig, axes = new_figure(both, size=(7.0, 4.6), title="Strength study: each curve over its "
                           "peak")
    draw_curves(axes[0, 0], data, both, x, "protocol", normalise=True)
    axes[0, 0].set_xlim(0.0, 2.0)
    save(fig, figures / "strength-curves.png")
    return lines + [image("strength-measures.png", "strength: measures"), "",
                    image("strength-curves.png", "strength: normalised curves"), ""], vs


# -- the report ------------------------------------------------------------------------------------

SECTIONS = (("Benchmark", benchmark_section), ("Samples", None),
            ("Rotation", rotation_section), ("Friction", friction_section),
            ("phi", phi_section), ("Coordination", coordination_section),
            ("Strength", strength_section))


def _commits(data: Data) -> str:
    vals = sorted({str(v) for t in data.tables.values() for v in t.get("runs_commit", [])
                   if pd.notna(v)})
    return ", ".join(vals) or "unknown (no table yet)"


# The report of 2026-12-23 (commit a744f21: the objective law, the 3 d press), for the
# comparison acceptance 5 of issue 24 asks for: its phi gain 0.60 -> 0.84, its z slope and
# its E_M spreads over sigma_r (the paper's V_c, V_c scaled), read from that report.
A744F21 = {"phi_gain": 0.221, "z_slope": 0.315, "strength": 0.214, "strength-qs": 0.037}


def _changes_since_a744f21(data: Data) -> list[str]:
    """The phi, z and sigma_r results against the report of a744f21, from the tables."""
    phi, z = data.table("phi"), data.table("coordination")
    st, qs = data.table("strength"), data.table("strength-qs")
    if phi.empty or z.empty or st.empty or qs.empty:
        return []
    p = phi.sort_values("packing.phi")
    gain = float(p.E_M.iloc[-1] / p.E_M.iloc[0] - 1.0)
    slope = float(np.polyfit(z["cohesion.z"], z.E_M, 1)[0])
    tq = qs.sort_values("cohesion.sigma_r")
    return [
        f"Against the report of 2026-12-23 (a744f21: the objective law, the 3 d press): the "
        f"phi gain from {p['packing.phi'].iloc[0]:.2f} to {p['packing.phi'].iloc[-1]:.2f} "
        f"is {gain:+.0%} (was {A744F21['phi_gain']:+.0%}; the paper: up to 40 %), the z "
        f"slope {slope:.3f} per unit z (was {A744F21['z_slope']:.3f}), and E_M varies "
        f"more with sigma_r: {spread(st.E_M):.1%} at the paper's V_c (was "
        f"{A744F21['strength']:.1%}) and {spread(qs.E_M):.1%} at V_c scaled with sigma_r "
        f"(was {A744F21['strength-qs']:.1%}). That is worse, and the strength section's "
        "last reading gives the cause: under the paper's law the contacts carry part of "
        "E_M (the rotation study's gain from R/r 0 to 1 comes through them), the touching "
        f"share grows on the way to the peak ({tq.touching_half_peak.iloc[0]:.1%} at half "
        f"the peak at sigma_r {tq['cohesion.sigma_r'].iloc[0]:g}, "
        f"{tq.touching_half_peak.iloc[-1]:.1%} at {tq['cohesion.sigma_r'].iloc[-1]:g}), and a "
        "weaker paste peaks at a smaller strain, before those contacts close.", ""]


def data_section(data: Data, root: Path) -> list[str]:
    lines = ["## The data", "",
             "The report is built from these tables alone; the run directories are read "
             "only by `--collect` (the columns: the script's docstring).", ""]
    rows = []
    for s in STUDIES:
        m = data.manifest.get(s, {})
        planned = m.get("planned")
        rows.append([f"`{s}.csv`", len(data.table(s)), data.failed.get(s, 0),
                     "n/a" if planned is None or pd.isna(planned) else int(planned),
                     m.get("runs_commit", "n/a"), m.get("collected", "n/a"),
                     m.get("collected_at_commit", "n/a")])
    lines += md_table(["table", "ok runs", "failed", "planned", "runs' commit", "collected",
                       "collected at"], rows)
    sizes = [(p.name, p.stat().st_size) for p in sorted(root.glob("*")) if p.is_file()]
    if sizes:
        lines += [", ".join(f"`{n}` {b / 1e6:.2f} MB" for n, b in sizes)
                  + f"; {sum(b for _, b in sizes) / 1e6:.1f} MB in all.", ""]
    lines += ["The 1000-grain readings of phi and the paste section (the old report's last "
              "section, `configs/paper/size1000/`) are not reported: their runs were lost "
              "with a machine.", "",
              "Changes from the report of 2026-12-22 (the first pass, at the 3 d platen "
              "press and the objective law): its runs were lost with a machine, and the "
              "paper configs' defaults changed since (the paper's law, a 1 d press after a "
              "75 d final mix; docs/model-choices.md). Every figure here is from runs at "
              "the new defaults (the radius-section rotation study was not run again).",
              ""] + _changes_since_a744f21(data) + [
              "A study with fewer ok runs than planned was stopped for time: its table "
              "says which points ran.", ""]
    return lines


def build(data: Data, out: Path = REPORT, data_dir: Path = DATA, command: str = "") -> float:
    """Write the report ``out`` and its figures (``out.parent/figures/paper``) from
    ``data``; figures of that directory this build did not draw are removed. Returns
    the seconds it took."""
    t0 = time.time()
    figures = out.parent / "figures" / "paper"
    figures.mkdir(parents=True, exist_ok=True)
    body, summary = [], []
    for name, fn in SECTIONS:
        lines, vs = samples_section(data) if fn is None else fn(data, figures)
        body += lines
        summary.append((name, vs))
    shown = {m for line in body for m in re.findall(r"\(figures/paper/([^)]+)\)", line)}
    for png in figures.glob("*.png"):  # the figures of an older report
        if png.name not in shown:
            png.unlink()
    glance = []
    for name, vs in summary:
        kinds = [v.ok for v in vs if v.ok != INFO]
        glance.append([name, sum(k is True for k in kinds), sum(k is False for k in kinds),
                       sum(k == UNRESOLVED for k in kinds), sum(k is None for k in kinds)])
    misses = [f"{name}: {v.criterion} ({v.measured})" for name, vs in summary for v in vs
              if v.ok is False]
    head = [
        "# The paper's benchmark and its studies at 5000 grains", "",
        f"Generated by `{command or 'python scripts/paper_reproduction.py'}` at commit "
        f"{commit()} (cdem {_version()}, {platform.machine()}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}) from the tables in "
        f"`{_rel(data_dir)}/`, which `python scripts/paper_reproduction.py --collect RUNS "
        "--runs-commit C` made of the sweeps of `configs/paper/*.yml` (the commands are in "
        f"the script's docstring). The runs came from commit {_commits(data)}.", "",
        "Every table and figure names the displacement law (`cohesion.displacement`), the "
        "paste section (`cohesion.section`), the basis of phi (`packing.phi_basis`) and the "
        "layout of the cohesion points it used. Every verdict is computed from the tables "
        "against a threshold named in the script (issue 16's acceptance and issue 24's "
        "claims), with the runs behind it; none is tuned to pass. A direction claim (more "
        "at higher phi, ...) is *within the spread* when its difference does not exceed "
        "the spread over the packings; *pending* when its runs are not in the tables.", "",
        "## Verdicts at a glance", ""]
    head += md_table(["section", "holds", "misses", "within the spread", "pending"], glance)
    if misses:
        head += ["The misses, with their size:", ""] + [f"- {m}" for m in misses] + [""]
    lines = head + body + data_section(data, data_dir)
    took = time.time() - t0
    lines += [f"(Report built in {took:.0f} s.)", ""]
    _write_atomic(out, "\n".join(lines).encode())
    return took


def _version() -> str:
    from cdem import __version__

    return __version__


def _rel(path: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collect", type=Path, metavar="RUNS",
                    help="read the sweep directories RUNS/paper/<study> and write the tables")
    ap.add_argument("--runs-commit", help="the commit the runs came from (with --collect)")
    ap.add_argument("--configs", type=Path, default=CONFIGS,
                    help="the study configs, for the runs planned (with --collect)")
    ap.add_argument("--data", type=Path, default=DATA, help="the tables' directory")
    ap.add_argument("-o", "--out", type=Path, default=REPORT, help="the report")
    args = ap.parse_args(argv)
    if args.collect is not None:
        collect(args.collect, args.data, args.runs_commit, args.configs)
        return
    command = " ".join(["python scripts/paper_reproduction.py"]
                       + ([f"--data {args.data}"] if args.data != DATA else [])
                       + ([f"-o {args.out}"] if args.out != REPORT else []))
    took = build(load(args.data), args.out, args.data, command)
    print(f"wrote {args.out} and {args.out.parent / 'figures' / 'paper'} in {took:.1f} s")


if __name__ == "__main__":
    main()
