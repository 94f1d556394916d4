"""The paper's behaviour, read off a finished compression run (issue 16).

:func:`run_behaviour` reads a run directory (``stress_strain.csv``, ``summary.json``,
``sample.h5`` and the snapshots of ``run.h5``) and returns what the paper says of its
benchmark, as numbers:

- contacts: grain pairs within 1e-4 d (touching) at the first loading row and at half
  the peak stress, against the cohesive interactions (the paper: about 2 %);
- platens: grains on each platen per d of width;
- the elastic part: ``E_M``, its ``R^2``, ``nu_M``, the interactions broken at half
  the peak;
- quasi-statics: the largest platen mismatch up to the peak (interval means);
- the post-peak: the drop after the peak and the secondary peaks.

Scripts (``scripts/bench_compress.py``, ``scripts/paper_material.py``) use it; nothing
in a run calls it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

# A secondary peak: after the main one, a rise above the preceding minimum by more than
# this share of the peak, on a running mean of this many rows (the single rows carry
# the breakage bursts' release waves, docs/packing.md).
SECONDARY_RISE = 0.05
SECONDARY_SMOOTH_ROWS = 5
# Where the contacts are counted: half the peak stress on the way up.
HALF_PEAK = 0.5
TOUCHING = 1e-4


def secondary_peaks(stress: np.ndarray, peak_index: int, peak: float) -> int:
    """Rises after the peak of more than ``SECONDARY_RISE`` of the peak above the
    preceding minimum of the smoothed curve."""
    post = pd.Series(stress[peak_index:])
    s = post.rolling(SECONDARY_SMOOTH_ROWS, center=True, min_periods=1).mean().to_numpy()
    count, low = 0, s[0]
    for v in s[1:]:
        low = min(low, v)
        if v - low > SECONDARY_RISE * peak:
            count += 1
            low = v
    return count


def curve_behaviour(table: pd.DataFrame) -> dict:
    """Peak, first breakage, broken share at half the peak, drop, secondary peaks and
    the platens' mismatch up to the peak (rows and interval means, share of the peak),
    from a ``stress_strain.csv`` table."""
    sig = table.stress_top.to_numpy(float)
    k = int(np.argmax(sig))
    peak = float(sig[k])
    pre = table.iloc[: k + 1]
    loaded = pre.stress_top >= 0.1 * peak
    half = int(np.argmax(sig >= HALF_PEAK * peak))
    broken = table.step[table.n_broken > 0]
    out = {
        "peak_stress": peak, "peak_step": int(table.step.iloc[k]),
        "half_peak_step": int(table.step.iloc[half]),
        "broken_fraction_half_peak": float(table.broken_fraction.iloc[half]),
        "first_breakage_step": int(broken.iloc[0]) if len(broken) else None,
        "drop_after_peak": float((peak - sig[k:].min()) / peak) if peak > 0 else np.nan,
        "secondary_peaks": secondary_peaks(sig, k, peak),
        "platen_mismatch_pre_peak": float(
            (pre.stress_top - pre.stress_bottom).abs()[loaded].max() / peak),
        "platen_mismatch_mean_pre_peak": (
            float(pre.stress_mismatch_mean.abs()[loaded].max() / peak)
            if "stress_mismatch_mean" in pre else np.nan),
        "final_strain": float(table.strain.iloc[-1]),
    }
    return out


def _snapshot_index(steps: np.ndarray, step: int) -> int:
    return int(np.argmin(np.abs(steps - step)))


def touching_pairs(run_dir: Path, sample, step: int) -> tuple[int, int]:
    """Grain pairs within :data:`TOUCHING` at the snapshot nearest ``step``, and that
    snapshot's step."""
    import h5py

    from cdem.analysis.gaps import close_pairs

    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        g = f["particles/grains"]
        steps = g["position/step"][()]
        k = _snapshot_index(steps, step)
        pos = g["position/value"][k]
        ang = g["orientation/value"][k]
    shapes = [sample.shape(i) for i in range(sample.n_particles)]
    pairs, _ = close_pairs(shapes, pos, ang, TOUCHING)
    return len(pairs), int(steps[k])


def run_behaviour(run_dir: Path) -> dict:
    """Everything :mod:`this module <cdem.analysis.behaviour>` lists, for one run."""
    from cdem.io.sample import read_sample

    run_dir = Path(run_dir)
    table = pd.read_csv(run_dir / "stress_strain.csv")
    summary = json.loads((run_dir / "summary.json").read_text())
    sample = read_sample(run_dir / "sample.h5")
    out = curve_behaviour(table)
    n_inter = int(summary.get("n_interactions") or sample.attrs["n_interactions"])
    start, start_step = touching_pairs(run_dir, sample, int(table.step.iloc[1]))
    half, half_step = touching_pairs(run_dir, sample, out["half_peak_step"])
    width = float(sample.box[2] - sample.box[0])
    st = sample.statistics
    out.update({
        "E_M": summary["E_M"], "E_M_r2": summary["E_M_r2"], "nu_M": summary["nu_M"],
        "peak_strain": summary["peak_strain"], "n_interactions": n_inter,
        "touching_start": start / n_inter, "touching_start_step": start_step,
        "touching_half_peak": half / n_inter, "touching_half_peak_step": half_step,
        "active_contacts_start": int(table.n_contacts.iloc[1]),
        "platen_bottom_per_d": float(st["n_bottom_platen"]) / width,
        "platen_top_per_d": float(st["n_top_platen"]) / width,
        "width": width, "phi": summary["phi"], "steps": summary["steps"],
        "stop_reason": summary["stop_reason"], "wall_time_s": summary["wall_time_s"],
    })
    for t in ("1e-04", "1e-03", "1e-02"):
        key = f"pairs_within_{t}"
        if key in st:
            out[key] = int(st[key])
    return out
