"""Why one packing of a calibration is softer than the others: a row per compression of a
``cdem calibrate`` directory with what its packing left (issue 28).

    python scripts/packing_spread.py --cal CAL_DIR [--name granite-convex]
                                   # writes docs/data/calibration/<name>-packings.csv
    python scripts/packing_spread.py --samples DIR [DIR ...] --name granite-convex
                                   # more packings of the config (cdem pack outputs):
                                   # docs/data/calibration/<name>-samples.csv
    python scripts/packing_spread.py --name granite-convex   # prints the committed tables

Each row: the run's point and seed, its E_M / E, nu_M and peak / sigma_r (the
calibration's ``calibration.csv``); its packing's statistics (``sample.h5``: the press's
jams, the largest overlap while packing, the grain pairs within 1e-4, 1e-3 and 1e-2 d);
the contacts at the loading's start and at 50 % of the peak (``stress_strain.csv``);
and the strain of the sample's middle three fifths, fitted to the grains' vertical
displacements of the snapshot nearest half the peak step (``run.h5``), over the platens'
strain at that step (1: the sample strains evenly; below 1: its ends are softer than its
middle). ``docs/calibration.md`` (``scripts/calibration_study.py``) tables it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "data" / "calibration"
GAPS = ("pairs_within_1e-04", "pairs_within_1e-03", "pairs_within_1e-02")


def middle_strain_ratio(run: Path) -> float:
    """The middle three fifths' vertical strain over the platens' at the snapshot nearest
    half the peak step."""
    import h5py

    with h5py.File(run / "run.h5", "r") as f:
        steps = f["observables/strain/step"][:]
        strain = f["observables/strain/value"][:]
        stress = f["observables/stress_top/value"][:]
        snap_steps = f["particles/grains/position/step"][:]
        k = int(np.argmin(np.abs(snap_steps - steps[int(np.argmax(stress))] // 2)))
        p0 = f["particles/grains/position/value"][0]
        p1 = f["particles/grains/position/value"][k]
    y0, uy = p0[:, 1], p1[:, 1] - p0[:, 1]
    lo, hi = y0.min(), y0.max()
    mid = (y0 > lo + 0.2 * (hi - lo)) & (y0 < hi - 0.2 * (hi - lo))
    return float(-np.polyfit(y0[mid], uy[mid], 1)[0] / np.interp(snap_steps[k], steps,
                                                                    strain))


def rows(cal: Path) -> pd.DataFrame:
    import h5py

    table = pd.read_csv(cal / "calibration.csv", dtype={"run_id": str})
    out = []
    for _, r in table[table.status == "ok"].iterrows():
        run = cal / "runs" / r.run_id
        with h5py.File(run / "sample.h5", "r") as f:
            st = dict(f["statistics"].attrs)
        ss = pd.read_csv(run / "stress_strain.csv")
        k = int(ss.stress_top.idxmax())
        half = int(np.flatnonzero(ss.stress_top.to_numpy()[:k + 1]
                                  >= 0.5 * ss.stress_top.iloc[k])[0])
        E, s_r = r["cohesion.E"], r["cohesion.sigma_r"]
        out.append({
            "run_id": r.run_id, "point": int(r.point), "seed": int(r.seed),
            "E": E, "sigma_r": s_r, "nu": r["cohesion.nu"],
            "E_M_over_E": r.E_M / E, "nu_M": r.nu_M, "peak_over_sigma_r": r.peak_stress / s_r,
            "peak_strain": r.peak_strain,
            "n_jams": int(st["n_jams"]), "max_overlap": float(st["max_overlap"]),
            **{g: int(st[g]) for g in GAPS},
            "contacts_start": int(ss.n_contacts.iloc[1]),
            "contacts_half_peak": int(ss.n_contacts.iloc[half]),
            "middle_strain_over_platens": middle_strain_ratio(run)})
    return pd.DataFrame(out).sort_values(["point", "seed"]) if out else pd.DataFrame()


def sample_row(sample: Path) -> dict:
    """A packing's seed and what its press left (``sample.h5``'s statistics)."""
    import h5py

    with h5py.File(sample, "r") as f:
        st = dict(f["statistics"].attrs)
        seed = int(f.attrs["seed"])
    return {"seed": seed, "n_jams": int(st["n_jams"]), "max_overlap": float(st["max_overlap"]),
            "deposit_phi": float(st["deposit_phi"]), **{g: int(st[g]) for g in GAPS}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cal", type=Path, help="a cdem calibrate output directory")
    ap.add_argument("--samples", type=Path, nargs="+", default=[],
                    help="cdem pack output directories (each with a sample.h5)")
    ap.add_argument("--name", default="granite-convex")
    args = ap.parse_args(argv)
    path = DATA / f"{args.name}-packings.csv"
    more = DATA / f"{args.name}-samples.csv"
    missing = [d for d in args.samples if not (d / "sample.h5").is_file()]
    if args.cal is not None and not (args.cal / "calibration.csv").is_file():
        missing.insert(0, args.cal)
    if missing:
        what = "calibration.csv" if missing[0] == args.cal else "sample.h5"
        print(f"packing_spread: {missing[0]}: no {what} there", file=sys.stderr)
        raise SystemExit(2)
    stamp = {"collected_at": commit(), "command": "python scripts/packing_spread.py "
             + " ".join(sys.argv[1:] if argv is None else argv)}
    if args.samples:
        t = pd.DataFrame([sample_row(d / "sample.h5") for d in args.samples]).sort_values("seed")
        t = t.assign(**stamp)
        DATA.mkdir(parents=True, exist_ok=True)
        part = more.with_suffix(".csv.part")
        t.to_csv(part, index=False)
        part.replace(more)
        print(t.to_string(index=False))
    if args.cal is not None:
        t = rows(args.cal)
        if t.empty:
            print(f"packing_spread: {args.cal}: no finished compression", file=sys.stderr)
            raise SystemExit(2)
        t.insert(0, "calibration", args.name)
        t = t.assign(**stamp)
        DATA.mkdir(parents=True, exist_ok=True)
        part = path.with_suffix(".csv.part")
        t.to_csv(part, index=False)
        part.replace(path)
    if not path.exists() and not more.exists():
        print(f"packing_spread: no table {path.relative_to(ROOT)} yet: give --cal",
              file=sys.stderr)
        raise SystemExit(2)
    if path.exists():
        print(pd.read_csv(path).to_string(index=False))


if __name__ == "__main__":
    main()
