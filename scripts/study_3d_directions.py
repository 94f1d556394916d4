"""The phi, z and R/r directions of the 2D studies, in 3D (issue 27, acceptance 4): the
report ``docs/study-3d-directions.md`` from the sweep ``configs/sweeps/3d-directions.yml``
(2000 bonded spheres, two packings a case).

    cdem sweep configs/sweeps/3d-directions.yml -o runs/3d-directions --workers 2
    python scripts/study_3d_directions.py --results runs/3d-directions/results.csv
    python scripts/study_3d_directions.py            # the report from the committed table

``--results`` copies the sweep's table (its ``ok`` rows, without the resolved specs) to
``docs/data/study3d-directions/results.csv`` first. The verdicts are the 2D studies'
statements (docs/paper-reproduction.md), each computed from the means over the packings
against a threshold named here; a difference within the spread over the packings (the
largest range of a case's runs) is *within the spread*, neither holding nor missing:

- phi: E_M grows with phi (every step of the means), and the gain over the range is
  reported beside the 2D one (+33 % from grain phi 0.60 to 0.84, the paper up to 40 %);
- z: E_M linear in the measured z (R^2 >= :data:`Z_LINEAR_R2`), the peak lower at lower z;
- R/r (the paper's displacement form): E_M(R/r 2) / E_M(R/r 0) within
  :data:`RR_GAIN` and at least :data:`RR_BELOW_ONE` of that gain below R/r 1.

Each run's post-peak breakages are fitted with a plane (``study_3d.crack_plane``: its dip
from the horizontal, its thickness), from its ``run.h5``, when the table is copied in:
at 5000 spheres and phi 0.56 the zone is sub-horizontal (dip 18 degrees), and whether a
denser sample breaks along an inclined band is the question the phi column answers.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _sweep_report  # noqa: E402
from _git import commit  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "data" / "study3d-directions" / "results.csv"
REPORT = ROOT / "docs" / "study-3d-directions.md"
# The post-peak breakages' plane (study_3d.crack_plane), from each run's run.h5 when the
# table is copied in.
CRACK = ("crack_dip", "crack_thickness", "crack_flatness")
KEEP = ("run_id", "status", "packing.phi", "cohesion.z", "cohesion.R_over_r", "seed",
        "E_M", "E_M_r2", "nu_M", "nu_M_x", "nu_M_y", "peak_stress", "peak_strain",
        "network.z", "network.z_bulk", "n_interactions", "steps", "stop_reason", "wall_s",
        "max_stress_mismatch_mean_pre_peak", "peak_step", "config_hash", "cdem_version",
        "error", *CRACK)
Z_LINEAR_R2 = 0.95
RR_GAIN = (1.10, 1.30)
RR_BELOW_ONE = 0.67
BASE = {"packing.phi": 0.56, "cohesion.R_over_r": 1.0}


def cases(df: pd.DataFrame, key: str, fixed: dict) -> pd.DataFrame:
    """The rows of one direction: ``fixed`` keys at their values (``cohesion.z`` NaN: the
    full network), grouped by ``key``: the mean and range over the packings."""
    m = np.ones(len(df), bool)
    for k, v in fixed.items():
        m &= df[k].isna().to_numpy() if v is None else np.isclose(df[k], v)
    g = df[m].groupby(key, dropna=False)
    cols = ["E_M", "nu_M", "peak_stress", "network.z", "E_M_r2"] + [
        c for c in CRACK if c in df.columns]
    out = g[cols].mean()
    out["E_M_range"] = g["E_M"].max() - g["E_M"].min()
    out["peak_range"] = g["peak_stress"].max() - g["peak_stress"].min()
    out["runs"] = g.size()
    out["least_r2"] = g["E_M_r2"].min()
    return out.reset_index()


def direction(values, spread):
    """'holds' if every step of ``values`` rises by more than ``spread``, 'misses' if one
    falls by more than it, else 'within the spread'."""
    d = np.diff(np.asarray(values, dtype=float))
    if (d > spread).all():
        return "holds"
    if (d < -spread).any():
        return "misses"
    return "within the spread"


# A zone whose plane dips at least this much [degrees] counts as an inclined band.
BAND_DIP = 45.0


def dense_note(by_phi: pd.DataFrame) -> str:
    """Whether the densest packings' zones are inclined bands (their mean dip at least
    :data:`BAND_DIP`) where the loosest' are not."""
    mean = by_phi.groupby("packing.phi").crack_dip.mean()
    lo, hi = mean.iloc[0], mean.iloc[-1]
    turn = "turns" if hi >= BAND_DIP > lo else "does not turn"
    return (f"The densest packings' mean dip {hi:.0f} (phi {mean.index[-1]:g}) against "
            f"{lo:.0f} (phi {mean.index[0]:g}): a denser packing {turn} the zone into an "
            f"inclined band (a dip of {BAND_DIP:.0f} or more) here.")


FIGURE = ROOT / "docs" / "figures" / "study3d-directions" / "directions.png"


def figure(ok: pd.DataFrame, path: Path) -> None:
    """E_M (each run, and the means) against phi, the measured z and R/r."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.6), sharey=False)
    full = ok["cohesion.z"].isna()
    rr1 = np.isclose(ok["cohesion.R_over_r"], 1.0)
    phi56 = np.isclose(ok["packing.phi"], 0.56)
    for ax, rows, x, label in ((axes[0], ok[full & rr1], "packing.phi", "phi"),
                               (axes[1], ok[phi56 & rr1], "network.z", "z (measured)"),
                               (axes[2], ok[phi56 & full], "cohesion.R_over_r", "R/r")):
        ax.plot(rows[x], rows.E_M, "o", color="0.6", label="a packing")
        mean = rows.groupby(x).E_M.mean() if x != "network.z" else rows.groupby(
            "cohesion.z", dropna=False).agg({"network.z": "mean", "E_M": "mean"}).set_index(
            "network.z").E_M.sort_index()
        ax.plot(mean.index, mean.to_numpy(), "-", color="C0", label="mean")
        ax.set_xlabel(label)
        ax.set_ylabel("E_M (E_mu)")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle("2000 bonded spheres: E_M along the 2D studies' directions", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def report(df: pd.DataFrame, runs_note: str) -> str:
    ok = df[df.status == "ok"]
    figure(ok, FIGURE)
    phi = cases(ok, "packing.phi", {"cohesion.z": None, "cohesion.R_over_r": 1.0})
    zc = cases(ok, "cohesion.z", {"packing.phi": 0.56, "cohesion.R_over_r": 1.0})
    rr = cases(ok, "cohesion.R_over_r", {"packing.phi": 0.56, "cohesion.z": None})
    lines = ["# The phi, z and R/r directions in 3D (2000 bonded spheres)", "",
             f"Generated by `python scripts/study_3d_directions.py` at commit {commit()} from "
             f"`docs/data/study3d-directions/results.csv` ({runs_note}). "
             "`configs/sweeps/3d-directions.yml`: 2000 spheres, H/W 2, the 2D benchmark's "
             "paste (E 1, nu 0.25, sigma_r 5e-3, the diameter section, the paper's "
             "displacement form), platen speed 2e-4, dt 0.1, friction 0.3 / 0.5, two "
             "packings (seeds 0 and 1) a case; the ends seated (docs/model.md section 11.2). "
             "Means over the packings; a spread is the largest range over a case's runs.",
             ""]
    verdicts = []

    def table(t, key, label):
        lines.extend([f"| {label} | runs | z (measured) | E_M | E_M range | nu_M | peak "
                      "| least R^2 | crack dip (deg) | crack thickness (d) |",
                      "|---|---|---|---|---|---|---|---|---|---|"])
        for _, r in t.iterrows():
            v = "full" if pd.isna(r[key]) else f"{r[key]:g}"
            dip = f"{r['crack_dip']:.0f}" if "crack_dip" in r else "-"
            thick = f"{r['crack_thickness']:.1f}" if "crack_thickness" in r else "-"
            lines.append(f"| {v} | {int(r['runs'])} | {r['network.z']:.2f} | {r['E_M']:.4f} "
                         f"| {r['E_M_range']:.4f} | {r['nu_M']:.3f} | {r['peak_stress']:.5f} "
                         f"| {r['least_r2']:.5f} | {dip} | {thick} |")
        lines.append("")

    lines += ["## Solid fraction phi (full network, R/r 1)", ""]
    table(phi, "packing.phi", "phi")
    if len(phi) >= 2:
        spread = float(phi.E_M_range.max())
        gain = phi.E_M.iloc[-1] / phi.E_M.iloc[0] - 1
        verdicts.append(("E_M grows with phi (2D: holds, 0.60 -> 0.84 +33 %)",
                         " -> ".join(f"{v:.4f}" for v in phi.E_M) +
                         f"; phi {phi['packing.phi'].iloc[0]:g} -> "
                         f"{phi['packing.phi'].iloc[-1]:g}: {100 * gain:+.1f} % "
                         f"(spread {spread:.4f})", direction(phi.E_M, spread)))
    lines += ["## Coordination z (phi 0.56, R/r 1)", ""]
    zall = pd.concat([zc[zc["cohesion.z"].notna()], zc[zc["cohesion.z"].isna()]])
    table(zall, "cohesion.z", "z target")
    if len(zall) >= 3:
        zz, ee = zall["network.z"].to_numpy(), zall.E_M.to_numpy()
        fit = np.polyfit(zz, ee, 1)
        r2 = 1 - ((ee - np.polyval(fit, zz)) ** 2).sum() / ((ee - ee.mean()) ** 2).sum()
        verdicts.append((f"E_M linear in z, R^2 >= {Z_LINEAR_R2} (2D: holds, R^2 1.000)",
                         f"slope {fit[0]:.4f} per unit z, R^2 {r2:.4f}",
                         "holds" if r2 >= Z_LINEAR_R2 else "misses"))
        order = np.argsort(zz)
        verdicts.append(("the peak lower at lower z (2D: holds)",
                         ", ".join(f"z {zz[k]:.2f}: {zall.peak_stress.iloc[k]:.5f}"
                                   for k in order),
                         direction(zall.peak_stress.to_numpy()[order],
                                   float(zall.peak_range.max()))))
    lines += ["## Rotation resistance R/r (phi 0.56, full network; the paper's form)", ""]
    table(rr, "cohesion.R_over_r", "R/r")
    have = set(np.round(rr["cohesion.R_over_r"], 6))
    if {0.0, 1.0, 2.0} <= have:
        e = {float(np.round(k, 6)): v for k, v in zip(rr["cohesion.R_over_r"], rr.E_M,
                                                        strict=True)}
        ratio = e[2.0] / e[0.0]
        below = (e[1.0] - e[0.0]) / (e[2.0] - e[0.0]) if e[2.0] != e[0.0] else np.nan
        verdicts.append((f"E_M(R/r 2) / E_M(R/r 0) within {RR_GAIN[0]}-{RR_GAIN[1]} (2D paper "
                         "form: holds, 1.105)", f"{ratio:.3f}",
                         "holds" if RR_GAIN[0] <= ratio <= RR_GAIN[1] else "misses"))
        verdicts.append((f"at least {RR_BELOW_ONE:.0%} of that gain below R/r 1 (2D: holds, "
                         "87 %)", f"{100 * below:.0f} %",
                         "holds" if below >= RR_BELOW_ONE else "misses"))
    if "crack_dip" in ok and ok.crack_dip.notna().any():
        dips = ok.dropna(subset=["crack_dip"])
        by_phi = dips[dips["cohesion.z"].isna() & np.isclose(dips["cohesion.R_over_r"], 1.0)]
        lines += ["## The post-peak breakage zone", "",
                  "The best-fit plane of each run's post-peak breakages dips "
                  f"{dips.crack_dip.min():.0f}-{dips.crack_dip.max():.0f} degrees from the "
                  "horizontal over the "
                  f"{len(dips)} runs (median {dips.crack_dip.median():.0f}; 0 a horizontal "
                  "zone, 45-70 an inclined band of the paper's kind), "
                  f"{dips.crack_thickness.min():.1f}-{dips.crack_thickness.max():.1f} d thick. "
                  "Against phi (full network, R/r 1), run by run: " + ", ".join(
                      f"{r['packing.phi']:g} seed {int(r.seed)}: {r.crack_dip:.0f}"
                      for _, r in by_phi.sort_values(["packing.phi", "seed"]).iterrows())
                  + ". " + dense_note(by_phi), ""]
    lines += ["![E_M along phi, z and R/r](figures/study3d-directions/directions.png)", ""]
    lines += ["## Verdicts: what carries over from 2D", "",
              "| the 2D statement | measured in 3D | verdict |", "|---|---|---|"]
    lines += [f"| {a} | {b} | **{c}** |" for a, b, c in verdicts]
    failed = df[df.status != "ok"]
    if len(failed):
        lines += ["", f"Runs not ok: {len(failed)} (" + "; ".join(
            f"{r['run_id']}, phi {r['packing.phi']:g} seed {int(r['seed'])}: "
            f"{str(r.get('error', r['status'])).strip()}" for _, r in failed.iterrows()) + ")."]
    lines.append("")
    return "\n".join(lines)


def post_peak_plane(run_h5: Path, peak_step) -> dict | None:
    """:func:`study_3d.crack_plane` of a run's breakages after its peak (None: fewer than
    ten)."""
    import h5py
    from study_3d import crack_plane

    with h5py.File(run_h5, "r") as f:
        b = f["breakages"]
        step = b["step"][()]
        xyz = np.column_stack([b[c][()] for c in ("x", "y", "z")])
    post = xyz[step > peak_step]
    return crack_plane(post) if len(post) >= 10 else None


def main(argv=None):
    args = _sweep_report.parser(__doc__, REPORT).parse_args(argv)
    if args.results is not None:
        df = pd.read_csv(args.results)
        for c in CRACK:
            df[c] = np.nan
        for k, r in df[df.status == "ok"].iterrows():
            run_h5 = args.results.parent / "runs" / str(r.run_id) / "run.h5"
            if run_h5.is_file():
                plane = post_peak_plane(run_h5, r.peak_step)
                if plane is not None:
                    df.loc[k, list(CRACK)] = (plane["dip"], plane["thickness"],
                                              plane["flatness"])
        _sweep_report.keep(df, KEEP, DATA)
    _sweep_report.write(DATA, args.note, args.out, report)


if __name__ == "__main__":
    main()
