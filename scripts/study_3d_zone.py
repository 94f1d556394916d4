"""Why bonded spheres fail in a sub-horizontal zone (issue 27, acceptance 2's localisation
row): the spheres' post-peak zone under the two displacement forms, two loading rates,
frictionless platens, a higher grain friction and a larger cohesion triangle, at 2000
spheres.

    python scripts/study_3d_zone.py --run --work WORK [--seeds 0 1 2]   # runs, data, report
    python scripts/study_3d_zone.py                    # the report from its committed data

Each seed: ``cdem.prep.packing3d.pack_grains`` (2000 spheres, phi 0.56, H/W 2, as
``scripts/study_3d.py``), then ``cdem.experiments.uniaxial3d.compress3d`` with the
study's paste (E 1, nu 0.25, sigma_r 5e-3, R/r 1, section diameter, the full network,
mu 0.3 / 0.5, dt 0.1) in each of :data:`VARIANTS`: the paper's displacement form at the
study's platen speed (2e-4 d/t0), the objective form at that speed, the paper's form
at a quarter of it, and the paper's form with frictionless platens, with grain friction
0.8, and with R/r 2; full speed from the first step in each. One process, one thread; a
run's row is kept in ``WORK/seed<s>-<variant>.json`` (a killed study does only what is
left). Data: ``docs/data/study3d-zone/runs.csv`` (a row per run); report
``docs/study-3d-zone.md``.

The zone's measure is ``study_3d.crack_plane`` of the breakages after the peak (on the
compression's clock): its dip from the horizontal, thickness and flatness. The report
sets each variant's dips beside the others', and beside the two 5000-grain studies
(spheres and dodecahedra, the same law and cohesion triangle) from their committed data.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit, commit_columns  # noqa: E402
from study_3d import ASPECT, BAND_DIP, BAND_FLATNESS, PHI, crack_plane, study_dips  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "data" / "study3d-zone"
REPORT = ROOT / "docs" / "study-3d-zone.md"
N = 2000
SPEED = 2e-4   # scripts/study_3d.py's platen speed [d/t0]
MU_PP, MU_PW, R_OVER_R = 0.3, 0.5, 1.0   # the study's grain and platen friction, R/r
# Each variant: compress3d's keyword arguments, and R_over_r for the paste.
VARIANTS = {"paper": {"displacement": "paper", "velocity": SPEED},
            "objective": {"displacement": "objective", "velocity": SPEED},
            "paper-slow": {"displacement": "paper", "velocity": SPEED / 4},
            "platens-frictionless": {"displacement": "paper", "velocity": SPEED,
                                     "mu_pw": 0.0},
            "grain-friction-0.8": {"displacement": "paper", "velocity": SPEED, "mu_pp": 0.8},
            "R/r-2": {"displacement": "paper", "velocity": SPEED, "R_over_r": 2.0}}


def one_seed(seed: int, work: Path, code: str) -> list[dict]:
    import numba

    numba.set_num_threads(1)
    from cdem.engine.laws.cohesion import CohesionParams
    from cdem.experiments.uniaxial3d import compress3d
    from cdem.prep.packing3d import pack_grains

    work.mkdir(parents=True, exist_ok=True)
    packed, rows = None, []
    for name, kw in VARIANTS.items():
        done = work / f"seed{seed}-{name.replace('/', '')}.json"
        if done.exists():   # (rows from before the friction columns: the defaults)
            rows.append({"mu_pp": MU_PP, "mu_pw": MU_PW, "R_over_r": R_OVER_R,
                         **json.loads(done.read_text())})
            continue
        if packed is None:
            packed = pack_grains(N, PHI, "sphere", aspect_ratio=ASPECT, seed=seed)
        keep = {}

        def at_end(scene, keep=keep):
            keep.update(b=scene.breakages(), n=scene.n_steps)

        run = {"mu_pp": MU_PP, "mu_pw": MU_PW, **kw}
        r_over_r = run.pop("R_over_r", R_OVER_R)
        _, s = compress3d(packed, CohesionParams(E=1.0, nu=0.25, sigma_r=5e-3,
                                                 R_over_r=r_over_r),
                          seed=seed, on_end=at_end, **run)
        b = keep["b"]
        b = b.assign(step=b.step - (keep["n"] - int(s["steps"])))   # the compression's clock
        post = b[b.step > int(s["peak_step"])][["x", "y", "z"]].to_numpy()
        plane = crack_plane(post) if len(post) >= 10 else {}
        row = {"seed": seed, "variant": name, **run, "R_over_r": r_over_r, "n": N,
               "E_M": s["E_M"],
               "E_M_r2": s["E_M_r2"], "nu_M": s["nu_M"], "peak_stress": s["peak_stress"],
               "peak_step": int(s["peak_step"]), "steps": int(s["steps"]),
               "breakages": len(b), "post_peak_breakages": len(post),
               "shear_share": float((b["mode"] == "shear").mean()) if len(b) else np.nan,
               **{f"crack_{k}": v for k, v in plane.items() if k != "count"},
               "runs_commit": code}
        part = done.with_suffix(".json.part")
        part.write_text(json.dumps(row, default=float))
        part.replace(done)
        rows.append(row)
        print(f"seed {seed} {name}: dip {row.get('crack_dip', np.nan):.0f}", flush=True)
    return rows


def report() -> None:
    runs = pd.read_csv(DATA / "runs.csv", dtype=commit_columns(DATA / "runs.csv"))
    lines = ["# The bonded spheres' sub-horizontal zone: displacement form, loading rate, "
             "friction and cohesion triangle",
             "",
             f"Generated by `python scripts/study_3d_zone.py` at commit {commit()} from "
             f"`{DATA.relative_to(ROOT)}/` (the runs at "
             f"{', '.join(dict.fromkeys(runs.runs_commit.astype(str)))}, `python "
             f"scripts/study_3d_zone.py --run`). {runs.seed.nunique()} packings of {N} "
             f"spheres (phi {PHI}, H/W {ASPECT}, as docs/study-3d.md), the study's paste "
             f"(R/r {R_OVER_R:g}), grain friction {MU_PP:g}, platen friction {MU_PW:g}, "
             f"each compressed in {len(VARIANTS)} variants: the paper's displacement form "
             f"at the study's platen speed ({SPEED:g} d/t0; `paper`), the objective form at "
             f"that speed, the paper's form at a quarter of it ({SPEED / 4:g}), and the "
             "paper's form at the study's speed with one change each: frictionless "
             "platens, grain friction 0.8, R/r 2 (the bending stiffness four times, "
             "docs/model.md section 11); full speed from the first step. The zone: the "
             "plane fitted to the breakages after the peak (`study_3d.crack_plane`; dip "
             "from the horizontal, 0 a horizontal zone).", "",
             "| seed | variant | E_M | nu_M | peak | post-peak dip (deg) | thickness (d) | "
             "flatness | breakages after the peak | shear share |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in runs.sort_values(["seed", "variant"]).iterrows():
        lines.append(f"| {int(r.seed)} | {r.variant} | {r.E_M:.4f} | {r.nu_M:.3f} | "
                     f"{r.peak_stress:.5f} | {r.crack_dip:.0f} | {r.crack_thickness:.1f} | "
                     f"{r.crack_flatness:.2f} | {int(r.post_peak_breakages)} | "
                     f"{r.shear_share:.2f} |")
    lines += ["", "| variant | median dip | dips | median flatness | inclined bands (dip "
              f"{BAND_DIP[0]:g}-{BAND_DIP[1]:g}, flatness >= {BAND_FLATNESS:g}) | E_M against "
              "the paper's form at the study's speed | peak against it |",
              "|---|---|---|---|---|---|---|"]
    ref = runs[runs.variant == "paper"].set_index("seed")
    for name in VARIANTS:
        v = runs[runs.variant == name].set_index("seed")
        band = v.crack_dip.between(*BAND_DIP) & (v.crack_flatness >= BAND_FLATNESS)
        de = (v.E_M / ref.E_M - 1).dropna()
        dp = (v.peak_stress / ref.peak_stress - 1).dropna()
        lines.append(f"| {name} | {v.crack_dip.median():.0f} | "
                     f"{', '.join(f'{x:.0f}' for x in v.crack_dip)} | "
                     f"{v.crack_flatness.median():.2f} | {int(band.sum())} of {len(v)} | "
                     f"{de.min():+.1%} to {de.max():+.1%} | {dp.min():+.1%} to {dp.max():+.1%} |")
    lines += [""]
    shapes = study_dips(5000)
    if shapes:
        lines += ["At 5000 grains, the same law and the same cohesion triangle (docs/model.md "
                  "section 11), the post-peak dips: " + "; ".join(shapes) + ".", ""]
    REPORT.write_text("\n".join(lines))
    print(f"wrote {REPORT}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="store_true")
    ap.add_argument("--work", type=Path, default=ROOT / "runs" / "study3d-zone")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = ap.parse_args()
    if args.run:
        args.work.mkdir(parents=True, exist_ok=True)
        code = commit()
        rows = [r for s in args.seeds for r in one_seed(s, args.work, code)]
        DATA.mkdir(parents=True, exist_ok=True)
        part = DATA / "runs.csv.part"
        pd.DataFrame(rows).to_csv(part, index=False)
        part.replace(DATA / "runs.csv")
    report()


if __name__ == "__main__":
    main()
