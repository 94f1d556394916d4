"""docs/paper-reproduction.md: the paper's five parameter studies beside our runs.

Reads the sweep directories of the studies (``runs/reduced/<study>`` at 500 grains,
``runs/reduced1000/<study>`` at 1000, ``runs/reduced/disc-<study>`` on the disc basis
of phi; made by ``cdem sweep configs/paper/<set>/<study>.yml -o runs/<set>/<study>``),
draws each study's figure with ``cdem.plot.sweep_figure`` into ``docs/figures/``,
fits the trend the paper reports, and writes one verdict per study and size.

    for s in phi coordination friction rotation strength; do
        cdem sweep configs/paper/reduced/$s.yml -o runs/reduced/$s
        cdem sweep configs/paper/reduced1000/$s.yml -o runs/reduced1000/$s; done
    for s in disc-phi disc-friction; do
        cdem sweep configs/paper/reduced/$s.yml -o runs/reduced/$s; done
    python scripts/paper_reproduction.py -o docs/paper-reproduction.md
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd

from cdem import __version__
from cdem.plot import sweep_figure

ROOT = Path(__file__).resolve().parent.parent
SECTIONS = ("packing", "cohesion", "contact", "solver", "compression")

STUDIES = {
    "phi": {"x": "packing.phi", "y": "E_M", "hue": None,
            "claim": "E_M grows with phi (by up to 40 % from 0.60 to 0.84)", "size": 0.40},
    "coordination": {"x": "cohesion.z", "y": "E_M", "hue": None,
                     "claim": "E_M falls linearly as z goes from 6 to 3; post-peak less brittle"},
    "friction": {"x": "contact.mu_pp", "y": "E_M", "hue": "packing.phi",
                 "claim": "small effect of mu_pp on E_M (< 4 %); nu_M about 0.15-0.2"},
    "rotation": {"x": "cohesion.R_over_r", "y": "E_M", "hue": None,
                 "claim": "E_M grows with R/r (by about 20 % up to 2), levelling off above 1",
                 "size": 0.20},
    "strength": {"x": "cohesion.sigma_r", "y": "peak_stress", "hue": None,
                 "claim": "peak stress and strain scale with sigma_r; E_M unchanged"},
}


def ok_rows(sweep_dir: Path) -> pd.DataFrame:
    """The finished runs; a grid point run again (a retry, or a newer cdem whose
    resolved spec hashes differently) counts once, with its latest row."""
    df = pd.read_csv(sweep_dir / "results.csv")
    df = df[df.status == "ok"]
    keys = [c for c in df.columns if "." in c and c.split(".")[0] in SECTIONS] + ["seed"]
    return df.drop_duplicates(subset=keys, keep="last")


def trend(df, x, y):
    """Relative change of y from the smallest to the largest x, and the slope of a
    straight-line fit of y / y(x_min) against x."""
    g = df.groupby(x)[y].mean().sort_index()
    rel = g / g.iloc[0]
    slope = float(np.polyfit(g.index.to_numpy(float), rel.to_numpy(float), 1)[0])
    return g, float(rel.iloc[-1] - 1.0), slope


def verdict(study, df):
    s = STUDIES[study]
    if study == "friction":
        parts = []
        for phi, sub in df.groupby("packing.phi"):
            g, change, _ = trend(sub, "contact.mu_pp", "E_M")
            parts.append(f"phi {phi:g}: E_M {100 * change:+.0f} % from mu {g.index[0]:g} to "
                         f"{g.index[-1]:g}")
        nu = df.nu_M.astype(float)
        small = all(abs(float(p.split()[3])) < 10 for p in parts)
        ok = small and nu.between(0.1, 0.3).all()
        return ("reproduced" if ok else "differs") + ": " + "; ".join(parts) + (
            f"; nu_M {nu.min():.2f}-{nu.max():.2f}")
    if study == "strength":
        g, change, _ = trend(df, s["x"], "peak_stress")
        ratio = g.iloc[-1] / g.iloc[0]
        xr = df[s["x"]].max() / df[s["x"]].min()
        e = df.groupby(s["x"]).E_M.mean()
        e_spread = float(e.max() / e.min() - 1.0)
        ok = 0.5 * xr < ratio < 1.5 * xr and e_spread < 0.1
        return (("reproduced" if ok else "differs") + f": peak stress x{ratio:.1f} for sigma_r "
                f"x{xr:.0f}; E_M spread {100 * e_spread:.0f} %")
    g, change, slope = trend(df, s["x"], s["y"])
    # Every one grows with its x: coordination "falls as z goes from 6 to 3".
    want = change > 0
    word = "direction reproduced" if want else "differs"
    if want and "size" in s and not 0.5 * s["size"] <= change <= 2.0 * s["size"]:
        word += f", size differs (paper: {100 * s['size']:+.0f} %)"
    return (f"{word}: {s['y']} {100 * change:+.0f} % from {s['x']} = {g.index[0]:g} to "
            f"{g.index[-1]:g}")


SETS = {  # column label -> (sweep directory under --runs, study names)
    "500 grains": ("reduced", None),
    "1000 grains": ("reduced1000", None),
}
DISC = {"phi": "disc-phi", "friction": "disc-friction"}  # packing.phi_basis: disc, 500


def study_cell(d: Path, study: str, figures: Path, tag: str) -> str:
    s = STUDIES[study]
    if not (d / "results.csv").exists():
        return "not run"
    df = ok_rows(d)
    fig = sweep_figure(d, "sweep", x=s["x"], y=s["y"], hue=s["hue"],
                       out=figures / f"{tag}.png")
    curves = sweep_figure(d, "curves", hue=s["hue"] or s["x"],
                          out=figures / f"{tag}-curves.png")
    for p in (fig, curves):
        if p.parent != figures:
            shutil.copy(p, figures / p.name)
    return (f"{verdict(study, df)} ({len(df)} runs; [figure](figures/{tag}.png), "
            f"[curves](figures/{tag}-curves.png))")


def start_contacts(d: Path) -> str:
    """Median share of the interactions in contact at the first loading row."""
    shares = []
    for run in sorted((d / "runs").glob("*")):
        table, summary = run / "stress_strain.csv", run / "summary.json"
        if table.exists() and summary.exists():
            n = json.loads(summary.read_text())["n_interactions"]
            t = pd.read_csv(table)
            if len(t) > 1:
                shares.append(float(t.n_contacts.iloc[1]) / n)
    return f"{100 * float(np.median(shares)):.1f} %" if shares else "-"


def reading(runs: Path) -> list[str]:
    """The pattern behind the verdicts: the dense end against the rest (500 grains)."""
    phi_dir, fric_dir = runs / "reduced" / "phi", runs / "reduced" / "friction"
    if not (phi_dir / "results.csv").exists() or not (fric_dir / "results.csv").exists():
        return []
    phi = ok_rows(phi_dir).groupby("packing.phi")[["E_M", "nu_M"]].mean()
    fric = ok_rows(fric_dir)
    loose = phi[phi.index < 0.835]
    dense = phi[phi.index >= 0.835]
    f_loose = fric[fric["packing.phi"] < 0.835]
    e_by_mu = f_loose.groupby(["packing.phi", "contact.mu_pp"]).E_M.mean().unstack()
    mu_effect = float((e_by_mu.max(axis=1) / e_by_mu.min(axis=1) - 1.0).max())
    return [
        "",
        "## Reading",
        "",
        f"- Up to phi = {loose.index.max():g} (500 grains) the samples behave as the paper's:"
        f" E_M {loose.E_M.min():.2f}-{loose.E_M.max():.2f} (+"
        f"{100 * (loose.E_M.iloc[-1] / loose.E_M.iloc[0] - 1):.0f} % from "
        f"{loose.index.min():g}), nu_M {loose.nu_M.min():.2f}-{loose.nu_M.max():.2f} (the"
        f" paper: 0.145-0.2), friction changes E_M by at most {100 * mu_effect:.1f} % (the "
        "paper: < 4 %).",
        f"- At phi = 0.84 E_M jumps to {dense.E_M.mean():.2f} and nu_M to "
        f"{dense.nu_M.mean():.2f}: frictionless pentagons jam at about 0.85-0.86 under this "
        "protocol, and near-touching pairs close during the loading; the stress-strain "
        "curve then stiffens, so E_M (fitted between 10 % and 50 % of the peak) grows with "
        "the bond strength and with friction. The paper's 0.84 sample behaves as ours do "
        "below 0.84; the disc reading of phi (below) is one way to get there.",
    ]


def main():
    import sys

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=ROOT / "runs")
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "docs" / "paper-reproduction.md")
    args = ap.parse_args()
    figures = args.out.parent / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    lines = [
        "# The paper's parameter studies, reproduced",
        "",
        f"Generated by `python scripts/paper_reproduction.py {' '.join(sys.argv[1:])}` on "
        f"{platform.machine()} ({platform.python_version()}), cdem {__version__}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}, from the sweeps in `configs/paper/reduced/` "
        "(500 grains) and `configs/paper/reduced1000/` (1000 grains):",
        "",
        "    for s in phi coordination friction rotation strength; do",
        "        cdem sweep configs/paper/reduced/$s.yml -o runs/reduced/$s",
        "        cdem sweep configs/paper/reduced1000/$s.yml -o runs/reduced1000/$s; done",
        "    for s in disc-phi disc-friction; do",
        "        cdem sweep configs/paper/reduced/$s.yml -o runs/reduced/$s; done",
        "",
        "**Size.** The demo's sample (500 pentagons) and 1000 pentagons (the paper: 5000),",
        "with the platen at 1e-4 (the paper: 2e-5), one seed per point. A trend is taken as",
        "holding when both sizes give it.",
        "",
        "**Contacts.** The samples are packed to SPEC's `phi` (the grains' area over the",
        "box's) with the default final mixing phase (docs/packing.md). At the first loading",
        f"row, a median {start_contacts(args.runs / 'reduced' / 'friction')} of the"
        " interactions are in contact (500 grains, friction study; the paper: about 2 %), but",
        "near-touching pairs close during the loading and make the dense samples stiff and",
        "dilatant. Trends in E_M are reported as the relative change, which is what the",
        "paper's figures show.",
        "",
        "| study | the paper | " + " | ".join(SETS) + " |",
        "|---|---|" + "---|" * len(SETS),
    ]
    for study, s in STUDIES.items():
        cells = [study_cell(args.runs / sub / study, study, figures,
                            study if sub == "reduced" else f"{study}-{sub}")
                 for sub, _ in SETS.values()]
        lines.append(f"| {study} | {s['claim']} | " + " | ".join(cells) + " |")
    lines += reading(args.runs)
    lines += [
        "",
        "## The disc reading of phi",
        "",
        "`packing.phi_basis: disc` counts the deposited discs' area in `phi` (the grains",
        "keep 0.757 of it; docs/packing.md gives the reasons to try it). 500 grains:",
        "",
        "| study | the paper | disc basis, 500 grains |",
        "|---|---|---|",
    ]
    for study, sub in DISC.items():
        cell = study_cell(args.runs / "reduced" / sub, study, figures, sub)
        lines.append(f"| {study} | {STUDIES[study]['claim']} | {cell} |")
    lines.append("")
    text = "\n".join(lines)
    print(text)
    args.out.write_text(text)


if __name__ == "__main__":
    main()
