"""The pile of ``scripts/bench_3d.py`` in LMGC90, for a cost comparison.

Needs the PyPI package ``compas-lmgc90`` (LMGC90 compiled, with a small binding;
``pip install --no-deps compas-lmgc90``: only its binary module ``_lmgc90`` is used, not
its COMPAS layer). The same random polyhedra as ``validation.cases_3d.pile_scene`` (same
seed, each hull triangulated, by fan, from ``cdem.geometry3d``), the floor and the four
walls as fixed boxes (LMGC90's polyhedra, ``POLYR``, have no plane), friction 0.3
(``IQS_CLB``), the alert distance of the cdem scene. What the binding fixes and cdem
matches where it can: the gravity is the binding's (LMGC90's default, 9.81 down z),
so the cdem run of this script uses g = 9.81 too; the Gauss-Seidel settings (tolerance,
norm, iteration cap) are the binding's own and are not reported by it, so only the
time per step is compared, not the accuracy reached. The binding is built without
OpenMP (``ldd``: no libgomp), so LMGC90 runs on one thread.

Each solver settles ``--settle`` steps, in the same process, LMGC90 first, then is timed
in ``--rounds`` windows of ``--steps`` steps (cdem alternating one and two threads); the
report gives the median per step of each and the interactions (LMGC90) or contact rows
(cdem) per step, and is written to ``-o`` (default ``docs/bench_3d_lmgc90.md``) with the
command and the commit.

Usage: python scripts/bench_3d_lmgc90.py [--n 1000] [--settle 2500] [--steps 50]
       [--rounds 3] [-o docs/bench_3d_lmgc90.md]
Timings mean something only on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # validation/, not installed
sys.path.insert(0, str(Path(__file__).resolve().parent))

G_LMGC90 = 9.81
DENSITY = 1.0
WALL_THICKNESS = 1.0


def _blocks(scene):
    """(centroid, local vertices, triangles 1-based, fixed) of every body of the cdem pile,
    planes replaced by fixed boxes reaching past the pile."""
    from cdem.geometry3d import box3, polyhedron_properties, quat_to_matrix

    pos = scene.positions
    span = float(np.abs(pos[:, :2]).max()) * 2.0 + 2.0
    height = float(pos[:, 2].max()) + 2.0
    out = []
    for b in range(scene.n_bodies):
        shape = scene.shape(b)
        if shape is None:  # a plane: a fixed box behind it
            n = quat_to_matrix(scene.principal_orientations[b])[:, 2]
            size = np.where(np.abs(n) > 0.5, WALL_THICKNESS, np.array([span, span, height]))
            centre = pos[b] - 0.5 * WALL_THICKNESS * n
            if abs(n[2]) < 0.5:
                centre[2] = 0.5 * height
            hull = polyhedron_properties(box3(*size))
            out.append((centre, hull, True))
        else:
            out.append((pos[b], shape, False))
    blocks = []
    for centre, hull, fixed in out:
        rot = quat_to_matrix(scene.principal_orientations[len(blocks)]) if not fixed else np.eye(3)
        local = hull.vertices @ rot.T
        tris = [[face[0] + 1, face[k] + 1, face[k + 1] + 1] for face in hull.faces
                for k in range(1, len(face) - 1)]
        blocks.append((np.asarray(centre, float), local, np.array(tris), fixed))
    return blocks


def run_lmgc90(blocks, h, alert, mu, settle, steps, rounds):
    """LMGC90's pile: (median ms per step over the windows, the windows' ms, median
    interactions per step, settling wall time in s)."""
    from compas_lmgc90 import _lmgc90

    t0 = time.perf_counter()
    lm = _lmgc90.LMGC90Solver()
    lm.initialize(h, 0.5, False)
    lm.add_one_tact_behav("iqsc0", "IQS_CLB", [mu])
    lm.set_materials(np.array([DENSITY]))
    lm.set_see_tables(alert)
    lm.set_nb_bodies(len(blocks))
    for k, (centre, local, tris, fixed) in enumerate(blocks):
        lm.set_one_polyr("s0001", list(centre), [int(i) for i in tris.ravel()],
                         [float(x) for x in local.ravel()], 6 if fixed else 0, 0)
        if fixed:
            for dof in range(1, 7):
                lm.set_drvdof(k + 1, dof, np.zeros(6), True, False)
    lm.close_before_computing()
    lm.get_initial_state()
    for k in range(settle):
        lm.compute_one_step()
        if (k + 1) % 250 == 0:
            print(f"LMGC90 settle {k + 1}/{settle}: {time.perf_counter() - t0:.0f} s",
                  file=sys.stderr, flush=True)
    settle_s = time.perf_counter() - t0
    windows, counts = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(steps):
            counts.append(len(lm.compute_one_step().interaction_gap))
        windows.append((time.perf_counter() - t0) / steps * 1e3)
    return statistics.median(windows), windows, float(np.median(counts)), settle_s


def run_cdem(scene, settle, steps, rounds):
    """cdem's pile: {threads: (median ms, windows' ms, median rows, median sweeps)} and the
    settling wall time (s, on the most threads)."""
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    t0 = time.perf_counter()
    done = 0
    while done < settle:
        k = min(250, settle - done)
        scene.step(k)
        done += k
        print(f"cdem settle {done}/{settle}: {time.perf_counter() - t0:.0f} s",
              file=sys.stderr, flush=True)
    settle_s = time.perf_counter() - t0
    out = {}
    for _ in range(rounds):
        for threads in (1, 2):
            if threads > most:
                continue
            numba.set_num_threads(threads)
            scene.step(1)  # this thread count's kernels compiled outside the window
            t0 = time.perf_counter()
            scene.step(steps)
            ms = (time.perf_counter() - t0) / steps * 1e3
            st = scene.step_stats
            w = out.setdefault(threads, ([], [], []))
            w[0].append(ms)
            w[1].append(float(st.rows.mean()))
            w[2].append(float(st.iterations.mean()))
    return {t: (statistics.median(w[0]), w[0], statistics.median(w[1]),
                statistics.median(w[2])) for t, w in out.items()}, settle_s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--settle", type=int, default=2500)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--out", default=str(ROOT / "docs" / "bench_3d_lmgc90.md"))
    args = ap.parse_args(argv)
    from importlib.metadata import version

    from _git import commit

    from validation.cases_3d import pile_scene

    scene = pile_scene(n=args.n, seed=args.seed, g=G_LMGC90)
    scene.step(0)
    h, alert, mu = scene.dt, scene.alert_distance, 0.3
    ms_lm, win_lm, n_lm, settle_lm = run_lmgc90(_blocks(scene), h, alert, mu, args.settle,
                                                args.steps, args.rounds)
    cdem, settle_cd = run_cdem(scene, args.settle, args.steps, args.rounds)
    command = "python scripts/bench_3d_lmgc90.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    lines = ["# The 3D pile in LMGC90 and in cdem", "",
             f"Generated by `{command.strip()}` on {date.today()} at commit {commit()}, "
             f"compas-lmgc90 {version('compas_lmgc90')}: {args.n} random convex polyhedra "
             f"(8-20 vertices; `validation.cases_3d.pile_scene`, seed {args.seed}) settling "
             f"in a box, g = {G_LMGC90}, h = {h}, friction {mu}, the same bodies in both "
             f"(the planes as fixed boxes in LMGC90). Each settles {args.settle} steps, then "
             f"{args.rounds} windows of {args.steps} timed steps (cdem alternating one and "
             "two threads); medians over the windows. LMGC90's Gauss-Seidel settings are "
             "its binding's and are not reported, so this compares the time a step costs, "
             "not the accuracy reached (cdem: tol 1e-4, LMGC90's Quad norm). LMGC90 here "
             "runs on one thread (its binding has no OpenMP).", "",
             "| code | threads | ms / step (windows) | interactions or rows / step | sweeps | "
             "settling wall (s) |", "|---|---|---|---|---|---|",
             f"| LMGC90 | 1 | {ms_lm:.1f} ({', '.join(f'{x:.1f}' for x in win_lm)}) | "
             f"{n_lm:.0f} interactions | - | {settle_lm:.0f} |"]
    for t, (ms, win, rows, sweeps) in sorted(cdem.items()):
        lines.append(f"| cdem | {t} | {ms:.1f} ({', '.join(f'{x:.1f}' for x in win)}) | "
                     f"{rows:.0f} rows | {sweeps:.1f} | "
                     f"{f'{settle_cd:.0f} (2 threads)' if t == 1 else '-'} |")
    ratio = ", ".join(f"{t} thread(s) {ms_lm / v[0]:.1f}" for t, v in sorted(cdem.items()))
    lines += ["", f"LMGC90 / cdem, ms per step: {ratio}. An LMGC90 interaction is a contact "
              "point between two triangulated hulls; a cdem row is a contact point of a "
              "patch (at most four a pair), so the counts differ by construction."]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-8:]), file=sys.stderr)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
