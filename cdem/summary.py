"""What a finished compression reports, in 2D and 3D alike: the summary's platen
mismatch, its JSON-safe form and the one line a run prints."""

from __future__ import annotations

from pathlib import Path


def summary_line(out: Path, summary: dict) -> str:
    """The one line a finished run prints; a missing or doubtful ``E_M`` or ``nu_M``
    carries its reason (``fit_flags``)."""
    flags = summary.get("fit_flags") or {}

    def value(key, fmt):
        v = summary.get(key)
        text = "nan" if v is None or v != v else format(v, fmt)
        return f"{text} [{flags[key]}]" if key in flags else text

    r2 = summary.get("E_M_r2")
    e_m = value("E_M", ".4g")
    if r2 is not None and r2 == r2:
        e_m = e_m.replace(" [", f" (R^2 {r2:.4f}) [", 1) if "E_M" in flags else (
            f"{e_m} (R^2 {r2:.4f})")
    return (f"run: {out}: {summary['steps']} steps ({summary['stop_reason']}), "
            f"E_M {e_m}, nu_M {value('nu_M', '.3f')}, peak {summary['peak_stress']:.4g} at "
            f"strain {summary['peak_strain']:.4g}, {summary['wall_time_s']:.1f} s")


def finite_or_null(value):
    """JSON-safe copy: NaN and infinities become null (strict JSON has neither)."""
    import math

    if isinstance(value, dict):
        return {k: finite_or_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_null(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def platen_mismatch(table, summary) -> dict:
    """The platens' largest difference up to the peak, over the peak stress: row by row
    (``max_stress_mismatch_pre_peak``) and of the interval means
    (``max_stress_mismatch_mean_pre_peak``); NaN without a positive peak."""
    import math

    peak = summary["peak_stress"]
    if not peak > 0:
        return {"max_stress_mismatch_pre_peak": math.nan,
                "max_stress_mismatch_mean_pre_peak": math.nan}
    pre = table.step <= summary["peak_step"]
    return {"max_stress_mismatch_pre_peak": float(
                (table.stress_top - table.stress_bottom).abs()[pre].max() / peak),
            "max_stress_mismatch_mean_pre_peak": float(
                table.stress_mismatch_mean.abs()[pre].max() / peak)}
