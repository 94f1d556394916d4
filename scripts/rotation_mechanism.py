"""Where the rotation resistance R/r acts: the linear static modulus of bonded samples.

For each sample, each displacement law (paper, objective) and each R/r, the platen test's
modulus of the linearised sample (``cdem.analysis.linear``): the cohesive network alone,
and with the grain pairs within a gap ``g`` of touching as contacts, frictionless or
sticking. Raising ``g`` raises the share of contacts on one and the same network, so the
table shows how the R/r effect grows with the contact fraction (docs/model-choices.md,
"Rotation resistance").

    python scripts/rotation_mechanism.py SAMPLE.h5 [SAMPLE.h5 ...] \
        [--config configs/paper/benchmark.yaml] [-o docs/data/rotation/linear.csv]
    python scripts/rotation_mechanism.py --table [docs/model-choices.md]

The second form writes the table of docs/model-choices.md (between its
``<!-- linear-table -->`` markers) from the committed CSV, without running anything.

Each sample's network is rebuilt from the config's ``cohesion`` section (as ``cdem
compress`` does) at R/r = 1, and R is then scaled. Writes one row per (sample, gap,
law, contacts, R/r); a few seconds per 5000-grain sample and setting.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit  # noqa: E402

R_VALUES = (0.0, 0.5, 1.0, 1.5, 2.0)
GAPS = (1e-4, 1e-3, 3e-3, 1e-2, 2e-2, 5e-2)
LAWS = ("paper", "objective")
CONTACTS = ("none", "frictionless", "stuck")


def linear_rows(sample_path: Path, config: Path, gaps=GAPS, r_values=R_VALUES) -> list[dict]:
    from cdem.analysis.linear import from_scene, linear_modulus
    from cdem.io.sample import read_sample, sample_phi
    from cdem.prep.sample import scene_from_sample
    from cdem.spec import load_spec

    spec = load_spec(config, ["cohesion.R_over_r=1.0"])
    sample = read_sample(sample_path)
    # No watch list: a contact row for every pair within the alert distance (0.05 d).
    scene, bottom, top = scene_from_sample(sample, spec, watch_distance=None)
    scene.step(1)
    lin = from_scene(scene, sample.n_particles, bottom, top, sample.box, 1.0)
    phis = sample_phi(sample)
    base = {"sample": str(sample_path), "n_particles": sample.n_particles,
            "seed": int(sample.attrs.get("seed", -1)), "phi_basis": phis["phi_basis"],
            "phi_grain": phis["phi_grain"], "phi_disc": phis["phi_disc"],
            "n_interactions": len(lin.bb)}
    rows = []
    for law in LAWS:
        for rr in r_values:
            rows.append({**base, "gap_max": 0.0, "law": law, "contacts": "none",
                         "R_over_r": rr, **linear_modulus(lin, rr, law, "none")})
        for gap in gaps:
            for contacts in CONTACTS[1:]:
                for rr in r_values:
                    rows.append({**base, "gap_max": gap, "law": law, "contacts": contacts,
                                 "R_over_r": rr, **linear_modulus(lin, rr, law, contacts, gap)})
    return rows


MARK = "<!-- linear-table -->"


def table(df: pd.DataFrame) -> str:
    """Markdown: per law, contact treatment and gap, the contact share and E_M(2)/E_M(0)
    over the samples (min-max), and the share of the gain reached at R/r = 1."""
    piv = df.pivot_table(index=["sample", "law", "contacts", "gap_max"], columns="R_over_r",
                         values="E_M")
    share = df.groupby(["sample", "law", "contacts", "gap_max"]).contact_share.max()
    t = pd.DataFrame({"share": 100 * share, "gain": 100 * (piv[2.0] / piv[0.0] - 1),
                      "below1": 100 * (piv[1.0] - piv[0.0]) / (piv[2.0] - piv[0.0])})
    t = t.reset_index()
    n = t["sample"].nunique()
    seeds = ", ".join(str(s) for s in sorted(df.seed.unique()))
    grains = "/".join(str(g) for g in sorted(df.n_particles.unique()))
    lines = [f"{n} samples ({grains} grains, benchmark packings, seeds {seeds}); each cell is the "
             "min-max over the samples. *Contacts*: the grain pairs within the gap of "
             "touching, as frictionless or sticking constraints; *share*: contact pairs "
             "per cohesive interaction.", "",
             "| law | contacts | gap / d | share (%) | E_M(2) / E_M(0) - 1 (%) "
             "| gain below R/r 1 (%) |", "|---|---|---|---|---|---|"]

    def rng(s, fmt="{:.1f}"):
        lo, hi = fmt.format(s.min()), fmt.format(s.max())
        return lo if lo == hi else f"{lo}-{hi}"

    for law in LAWS:
        for contacts in CONTACTS:
            sub = t[(t.law == law) & (t.contacts == contacts)]
            for gap, g in sub.groupby("gap_max"):
                below = "-" if g.gain.abs().max() < 1e-3 else rng(g.below1, "{:.0f}")
                lines.append(f"| {law} | {contacts} | {gap:g} | {rng(g.share)} | "
                             f"{rng(g.gain)} | {below} |")
    return "\n".join(lines)


def write_table(doc: Path, csv: Path) -> None:
    text = doc.read_text(encoding="utf-8")
    head, _, tail = text.split(MARK)
    block = (f"\n{table(pd.read_csv(csv))}\n\n(written by `python "
             f"scripts/rotation_mechanism.py --table` from `{csv.as_posix()}`)\n")
    tmp = doc.with_suffix(".tmp")
    tmp.write_text(head + MARK + block + MARK + tail, encoding="utf-8")
    tmp.replace(doc)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("samples", nargs="*", type=Path)
    ap.add_argument("--table", nargs="?", const=Path("docs/model-choices.md"), type=Path,
                    help="write the table of this document from --out's CSV and stop")
    ap.add_argument("--config", type=Path, default=Path("configs/paper/benchmark.yaml"))
    ap.add_argument("-o", "--out", type=Path, default=Path("docs/data/rotation/linear.csv"))
    args = ap.parse_args(argv)
    if args.table:
        write_table(args.table, args.out)
        print(f"wrote the table of {args.table}")
        return
    if not args.samples:
        ap.error("give the samples (sample.h5), or --table")
    rows = []
    for path in args.samples:
        rows.extend(linear_rows(path, args.config))
        print(f"{path}: done", flush=True)
    df = pd.DataFrame(rows)
    df["commit"] = commit()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    df.to_csv(tmp, index=False)
    tmp.replace(args.out)
    print(f"wrote {args.out} ({len(df)} rows)")


if __name__ == "__main__":
    main()
