"""Cohesion benchmark: a 5000-pentagon Delaunay-bonded sample under a small strain.

Until `cdem pack` lands, the sample is the settled pentagon packing of
`bench_contacts.py` (N regular pentagons, diameters uniform in [0.5, 1.5]),
rescaled to cdem's units (docs/model.md section 1: mean equivalent diameter 1, mean mass 1,
E = 1), with
its full Delaunay network (Voronoi sections, R/r = 1, critical damping: about
29 000 cohesive interactions for N = 5000), the lateral walls removed, the
bottom wall fixed and the top wall moving down at 2e-5 per unit time (dt 0.1).

Printed: per step (median of the measured steps, after a warm-up), the time of
the cohesion pass (forces at q_m, breakage, sums per body), the contact
detection and solve, ns per cohesive interaction per step on 1 and 2 threads
(the same steps replayed from the same state), the speed-up, the share of the
step spent in cohesion, and the damping treatment chosen.

Usage: python scripts/bench_cohesion.py [--n 5000] [--steps 200] [-o docs/bench_cohesion.md]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_contacts as bc  # noqa: E402

from cdem import Scene  # noqa: E402
from cdem.engine import layout as L  # noqa: E402
from cdem.engine.detect import detect  # noqa: E402
from cdem.engine.laws.cohesion import CohesionParams, cohesion_step  # noqa: E402
from cdem.engine.solve import solve  # noqa: E402
from cdem.engine.step import predict, update  # noqa: E402
from cdem.geometry import box, regular_polygon  # noqa: E402
from cdem.prep.network import bond_delaunay  # noqa: E402

PLATEN_SPEED = 2e-5
DT = 0.1


def bonded_sample(n, seed=0):
    positions, angles = bc.settled_sample(n, seed)
    rng = np.random.default_rng(seed)
    rc, _ = bc.grain_shapes(n, rng)
    area = bc.PENTAGON_AREA_PER_RC2 * rc**2
    d_mean = np.mean(2.0 * np.sqrt(area / math.pi))
    rc, positions = rc / d_mean, positions / d_mean
    area = area / d_mean**2
    density = 1.0 / area.mean()
    scene = Scene(dt=DT, gravity=(0.0, 0.0), tol=1.666e-4, max_iter=200, seed=seed)
    scene.set_friction("grain", "grain", 0.3)
    scene.set_friction("grain", "wall", 0.5)
    lo = positions - rc[:, None]
    hi = positions + rc[:, None]
    xmin, ymin = lo.min(axis=0)
    xmax, ymax = hi.max(axis=0)
    width = xmax - xmin
    thick = 2.0
    bottom = scene.add_polygon(box(width + 4, thick),
                               position=((xmin + xmax) / 2, ymin - thick / 2),
                               material="wall", driven=True)
    top = scene.add_polygon(box(width + 4, thick), position=((xmin + xmax) / 2, ymax + thick / 2),
                            material="wall", driven=True)
    grains = [scene.add_polygon(regular_polygon(5, rc[k]), position=positions[k], angle=angles[k],
                                density=density, material="grain") for k in range(n)]
    stats = bond_delaunay(scene, CohesionParams(R_over_r=1.0, E=1.0, nu=0.25, sigma_r=5e-3,
                                                damping_ratio=1.0),
                          bodies=grains, section="voronoi")
    scene.set_velocity(top, (0.0, -PLATEN_SPEED))
    return scene, stats, (bottom, top)


def timed(scene, n_steps):
    """Per step: (cohesion, detection, solve, rest) seconds, replayed kernel by kernel."""
    scene.step(0)
    rec = np.zeros((n_steps, 4))
    row = np.zeros(3)
    for s in range(n_steps):
        a = scene.engine
        b, fp, ip, ist = a.bodies, a.fparams, a.iparams, a.istate
        h, theta = fp[L.P_DT], fp[L.P_THETA]
        t0 = time.perf_counter()
        predict(b.pos, b.ang, b.vel, h, theta, a.pos_m, a.ang_m)
        t1 = time.perf_counter()
        cohesion_step(a.bonds, b.invm, fp, ip, ist, a.pos_m, a.ang_m, b.vel)
        t2 = time.perf_counter()
        status = detect(b, a.shapes, a.pairs, a.contacts, a.mu, a.e, fp, ist, a.pos_m, a.ang_m)
        if status != L.STATUS_OK:
            scene.grow_pairs(int(ist[L.S_NEEDED]))
            a = scene.engine
            detect(b, a.shapes, a.pairs, a.contacts, a.mu, a.e, fp, ist, a.pos_m, a.ang_m)
        t3 = time.perf_counter()
        solve(b, a.contacts, a.bonds, fp, ip, ist, row)
        t4 = time.perf_counter()
        update(b, a.pairs, a.contacts, a.bonds, fp, ist, a.pos_m, a.ang_m)
        ist[L.S_STEP] += 1
        t5 = time.perf_counter()
        rec[s] = (t2 - t1, t3 - t2, t4 - t3, (t1 - t0) + (t5 - t4))
    return rec


GROUPS = ("bodies", "pairs", "contacts", "bonds")


def snapshot(scene):
    a = scene.engine
    return {k: [x.copy() for x in getattr(a, k)] for k in GROUPS} | {"istate": a.istate.copy()}


def restore(scene, snap):
    a = scene.engine
    for k in GROUPS:
        for dst, src in zip(getattr(a, k), snap[k], strict=True):
            dst[...] = src
    a.istate[...] = snap["istate"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=5000)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("-o", "--out", default=None)
    args = ap.parse_args(argv)
    scene, stats, _ = bonded_sample(args.n)
    scene.step(args.warmup)
    snap = snapshot(scene)
    results = {}
    for threads in (1, 2):
        numba.set_num_threads(threads)
        restore(scene, snap)
        timed(scene, 5)  # compile and warm the thread pool
        restore(scene, snap)
        results[threads] = timed(scene, args.steps)
    nb = scene.n_interactions
    lines = [
        f"Sample: {args.n} pentagons, {stats['n_after_reduction']} bonded pairs, {nb} cohesive "
        f"interactions (z = {stats['z']:.2f}, z_bulk = {stats['z_bulk']:.2f}), dt = {DT}, "
        f"damping treatment: {scene.bond_damping_used}; {args.steps} steps after {args.warmup}.",
        "",
        "| threads | cohesion ms / step | ns / interaction / step | detection ms | solve ms "
        "| step ms | cohesion share of step |",
        "|---|---|---|---|---|---|---|",
    ]
    for threads, rec in results.items():
        coh_t, det, sol, rest = (np.median(c) for c in rec.T)
        step = np.median(rec.sum(axis=1))
        lines.append(f"| {threads} | {coh_t * 1e3:.3f} | {coh_t / nb * 1e9:.2f} | {det * 1e3:.2f} "
                     f"| {sol * 1e3:.2f} | {step * 1e3:.2f} | {coh_t / step:.1%} |")
    speed = np.median(results[1][:, 0]) / np.median(results[2][:, 0])
    lines.append("")
    lines.append(f"Cohesion speed-up on 2 threads: {speed:.2f}x.")
    print("\n".join(lines))
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp")
        tmp.write_text("# Cohesion benchmark\n\nGenerated by `python scripts/bench_cohesion.py "
                       f"{' '.join(argv if argv is not None else sys.argv[1:])}` on "
                       f"{time.strftime('%Y-%m-%d')} ({os.cpu_count()} cores).\n\n"
                       + "\n".join(lines) + "\n")
        tmp.replace(out)


if __name__ == "__main__":
    main()
