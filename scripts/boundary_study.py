"""Why breakage gathered under one platen: the sample's boundaries, variant by variant.

Issue 24 found the benchmark's breakage gathering under a platen. This script holds the
tools of that diagnosis and the table it is read from (docs/model-choices.md, section 3;
docs/packing.md, *The press*):

    python scripts/boundary_study.py flip SAMPLE.h5 OUT.h5
        the sample mirrored top to bottom (y -> y0 + y1 - y, angles negated, vertices
        mirrored): if breakage follows the sample's old top, the cause is in the sample,
        not in which platen moves;
    python scripts/boundary_study.py cut SAMPLE.h5 OUT.h5 --depth 1.0 --keep 0.3
        the sample cut by lines ``depth`` inside its faces, as a core is cut from a block:
        grains keeping less than ``keep`` of their area inside are removed, the others
        clipped flat (the network is rebuilt from the sample's spec);
    python scripts/boundary_study.py table RUN_DIR [RUN_DIR ...] -o docs/data/boundary/runs.csv
        one row per compression run: E_M, nu_M, the peak, the touching share and the
        grains per d on each platen of its sample, the pre-peak breakages and their
        shares in the bottom and top fifths of the height (at the peak and at the
        stop), the diagonal concentration, and the platens' interval-mean mismatch up
        to 90 % of the peak.

The variants of the table (2000 grains, the benchmark's material and the paper's law,
seeds 0-2; `cdem pack configs/paper/benchmark.yaml --set packing.n_particles=2000 --set
seed=S --set packing.press_layer=P --set packing.final_mix_travel=T`, then `cdem compress`
on the sample): the label's ``p3``, ``p1``, ``p0`` is the press layer P in d, ``L`` a
final mix of 75 d (else 30 d), ``flip`` the mirrored sample, ``mu0`` frictionless platens
(``--set contact.mu_pw=0``), ``cutK`` a cut at 1 d keeping grains with at least K of their
area.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _git import commit  # noqa: E402

# Shares of the height at the top and at the bottom read as "under a platen".
END_SHARE = 0.2
# The mismatch is read on the rows before the top stress first reaches this share of the
# peak (issue 24's "up to 90 % of the peak").
MISMATCH_UP_TO = 0.9


def flip(src: Path, dst: Path) -> None:
    import h5py

    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        g = f["grains"]
        _, y0, _, y1 = f["box/faces"][()]
        pos = g["position"][()]
        pos[:, 1] = y0 + y1 - pos[:, 1]
        g["position"][...] = pos
        g["angle"][...] = -g["angle"][()]
        verts, start, count = g["vertices"][()], g["vstart"][()], g["vcount"][()]
        for k in range(len(start)):
            block = verts[start[k]:start[k] + count[k]].copy()
            block[:, 1] = -block[:, 1]
            verts[start[k]:start[k] + count[k]] = block[::-1]  # counter-clockwise again
        g["vertices"][...] = verts
        if "contacts" in f and "ny" in f["contacts"]:
            f["contacts"]["ny"][...] = -f["contacts"]["ny"][()]


def cut(src: Path, dst: Path, depth: float, keep: float) -> dict:
    import tempfile

    import yaml

    from cdem.geometry import polygon_properties
    from cdem.io.sample import read_sample, write_sample
    from cdem.prep.packing import Packed, clip_below, world_outline
    from cdem.prep.sample import sample_contents
    from cdem.spec import load_spec

    s = read_sample(src)
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        yaml.safe_dump(yaml.safe_load(s.spec_yaml), f)
    spec = load_spec(f.name, [])
    x0, y0, x1, y1 = s.box
    lo, hi = y0 + depth, y1 - depth
    shapes, pos, ang = [], [], []
    for k in range(s.n_particles):
        shape = s.shape(k)
        world = world_outline(shape, s.position[k], s.angle[k])
        if world[:, 1].max() <= hi and world[:, 1].min() >= lo:
            shapes.append(shape)
            pos.append(s.position[k])
            ang.append(s.angle[k])
            continue
        area0 = polygon_properties(world)[1]
        poly = clip_below(world, hi) if world[:, 1].max() > hi else world
        if len(poly) >= 3 and poly[:, 1].min() < lo:
            poly = -clip_below(-poly, -lo)
        if len(poly) < 3:
            continue
        local, area, centroid, _ = polygon_properties(poly)
        if area < keep * area0:
            continue
        c, sn = math.cos(s.angle[k]), math.sin(s.angle[k])
        shapes.append(local @ np.array([[c, -sn], [sn, c]]))
        pos.append(centroid)
        ang.append(s.angle[k])
    packed = Packed(shapes=shapes, positions=np.array(pos), angles=np.array(ang),
                    density=s.density, box=(x0, lo, x1, hi), contacts=np.zeros((0, 4)))
    contents = sample_contents(packed, spec)
    write_sample(dst, spec_yaml=s.spec_yaml, **contents)
    return {"n_particles": len(shapes), "phi": contents["attrs"]["phi"]}


def run_row(run: Path) -> dict:
    import h5py

    from cdem.analysis.behaviour import diagonal_concentration

    s = json.loads((run / "summary.json").read_text())
    with h5py.File(run / "run.h5", "r") as f:
        b = f["breakages"]
        xy = np.column_stack((b["x"][()], b["y"][()]))
        step = b["step"][()]
    with h5py.File(run / "sample.h5", "r") as f:
        box = f["box/faces"][()]
        stats = dict(f["statistics"].attrs)
        attrs = dict(f.attrs)
    table = pd.read_csv(run / "stress_strain.csv")
    peak, peak_step = s["peak_stress"], s["peak_step"]
    height, width = box[3] - box[1], box[2] - box[0]

    def ends(mask):
        y = xy[mask, 1]
        if len(y) == 0:
            return math.nan, math.nan
        return (float(np.mean(y < box[1] + END_SHARE * height)),
                float(np.mean(y > box[3] - END_SHARE * height)))

    first = table.step[table.stress_top >= MISMATCH_UP_TO * peak].min()
    before = table[table.step < first]
    mismatch = float((before.stress_top_mean - before.stress_bottom_mean).abs().max() / peak)
    pre = step <= peak_step
    bottom_pk, top_pk = ends(pre)
    bottom_end, top_end = ends(step >= 0)
    touching = stats.get("pairs_within_1e-04", math.nan)
    variant = run.parent.name if run.name == "run" else run.name
    return {"variant": variant, "n_particles": int(attrs["n_particles"]), "E_M": s["E_M"],
            "nu_M": s["nu_M"], "peak_stress": peak, "peak_step": peak_step,
            "touching_share": touching / attrs["n_interactions"],
            "bottom_platen_per_d": stats.get("n_bottom_platen", math.nan) / width,
            "top_platen_per_d": stats.get("n_top_platen", math.nan) / width,
            "breakages_to_peak": int(pre.sum()), "breakages": len(step),
            "bottom_fifth_to_peak": bottom_pk, "top_fifth_to_peak": top_pk,
            "bottom_fifth_at_stop": bottom_end, "top_fifth_at_stop": top_end,
            "diagonal_to_peak": diagonal_concentration(xy[pre], box),
            "diagonal_at_stop": diagonal_concentration(xy, box),
            "mismatch_to_90pct": mismatch}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    a = sub.add_parser("flip")
    a.add_argument("src", type=Path)
    a.add_argument("dst", type=Path)
    a = sub.add_parser("cut")
    a.add_argument("src", type=Path)
    a.add_argument("dst", type=Path)
    a.add_argument("--depth", type=float, default=1.0)
    a.add_argument("--keep", type=float, default=0.3)
    a = sub.add_parser("table")
    a.add_argument("runs", nargs="+", type=Path)
    a.add_argument("-o", "--out", type=Path, default=Path("docs/data/boundary/runs.csv"))
    a.add_argument("--runs-commit", default=None,
                   help="the commit the runs were made with (default: this tree's)")
    args = ap.parse_args(argv)
    if args.what == "flip":
        flip(args.src, args.dst)
    elif args.what == "cut":
        print(cut(args.src, args.dst, args.depth, args.keep))
    else:
        df = pd.DataFrame([run_row(r) for r in args.runs])
        df["runs_commit"] = args.runs_commit or commit()
        args.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.out.with_suffix(".tmp")
        df.to_csv(tmp, index=False, float_format="%.6g")
        tmp.replace(args.out)
        print(f"wrote {args.out} ({len(df)} rows)")


if __name__ == "__main__":
    main()
