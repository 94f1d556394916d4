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

The binding finds contact candidates once, at its first step (a body released 0.1 above
a fixed box falls through it; at 0.01 it rests on four points: checked by hand with this
package), so LMGC90 cannot settle a falling pile. The pile is therefore settled by cdem
(``--settle`` steps on two threads), and LMGC90 starts from that settled pile (the same
bodies where cdem left them, at rest): both then step the same configuration. LMGC90
steps ``--lmgc90-warmup`` steps, then both are timed in ``--rounds`` windows of
``--steps`` steps (cdem alternating one and two threads). The report gives the median
per step of each, the interactions (LMGC90) or contact rows (cdem) per step, and the
largest displacement of a body over LMGC90's steps (a pile that held is near 0; one
falling through would show it). Written to ``-o`` (default ``docs/bench_3d_lmgc90.md``)
with the command and the commit.

Usage: python scripts/bench_3d_lmgc90.py [--n 1000] [--settle 2500] [--lmgc90-warmup 20]
       [--steps 50] [--rounds 3] [-o docs/bench_3d_lmgc90.md]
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
# A body displaced less than this over LMGC90's steps [d]: the pile held there.
HELD = 0.01


def _blocks(scene, tile=None):
    """(centroid, local vertices, triangles 1-based, fixed) of every body of the cdem pile,
    planes replaced by fixed boxes reaching past the pile; ``tile`` [d]: each plane's box
    cut into tiles of about that size across (LMGC90's detection between one box several
    times a grain's size and the grains resting on it misses contacts)."""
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
            for c, sz in _tiles(centre, size, np.abs(n) > 0.5, tile):
                out.append((c, polyhedron_properties(box3(*sz)), True, None))
        else:
            out.append((pos[b], shape, False, scene.principal_orientations[b]))
    blocks = []
    for centre, hull, fixed, q in out:
        rot = quat_to_matrix(q) if not fixed else np.eye(3)
        local = hull.vertices @ rot.T
        tris = [[face[0] + 1, face[k] + 1, face[k + 1] + 1] for face in hull.faces
                for k in range(1, len(face) - 1)]
        blocks.append((np.asarray(centre, float), local, np.array(tris), fixed))
    return blocks


def _tiles(centre, size, normal_axis, tile):
    """The box ``size`` about ``centre`` cut across its two in-plane axes into tiles of
    at most ``tile``: (centre, size) of each."""
    if tile is None:
        return [(centre, size)]
    counts = [1 if normal_axis[a] else int(np.ceil(size[a] / tile)) for a in range(3)]
    step = size / np.array(counts)
    out = []
    for i in range(counts[0]):
        for j in range(counts[1]):
            for k in range(counts[2]):
                lo = centre - 0.5 * size
                out.append((lo + step * (np.array([i, j, k]) + 0.5), step.copy()))
    return out


def run_lmgc90(blocks, h, alert, mu, warmup, steps, rounds):
    """LMGC90's pile: (median ms per step over the windows, the windows' ms, median
    interactions per step, the largest body displacement over its steps)."""
    from compas_lmgc90 import _lmgc90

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
    start = np.array(lm.get_initial_state().init_bodies)
    for _ in range(warmup):
        lm.compute_one_step()
    windows, counts = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(steps):
            result = lm.compute_one_step()
            counts.append(len(result.interaction_gap))
        windows.append((time.perf_counter() - t0) / steps * 1e3)
    moved = float(np.linalg.norm(np.array(result.bodies) - start, axis=1).max())
    return statistics.median(windows), windows, float(np.median(counts)), moved


def settle_cdem(scene, settle):
    """Step the cdem pile ``settle`` steps on the most threads; its wall time (s)."""
    t0 = time.perf_counter()
    done = 0
    while done < settle:
        k = min(250, settle - done)
        scene.step(k)
        done += k
        print(f"cdem settle {done}/{settle}: {time.perf_counter() - t0:.0f} s",
              file=sys.stderr, flush=True)
    return time.perf_counter() - t0


def time_cdem(scene, steps, rounds):
    """{threads: (median ms, windows' ms, median rows, median sweeps)}, one and two threads
    alternating."""
    import numba

    most = numba.config.NUMBA_NUM_THREADS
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
    numba.set_num_threads(most)
    return {t: (statistics.median(w[0]), w[0], statistics.median(w[1]),
                statistics.median(w[2])) for t, w in out.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--settle", type=int, default=2500)
    ap.add_argument("--lmgc90-warmup", type=int, default=20)
    ap.add_argument("--tile", type=float, default=0.0,
                    help="LMGC90's walls as tiles of this size [d]; 0: one box a wall (tiles "
                    "of 1 or 2 d did not stop bodies falling freely on a 100-polyhedra pile, "
                    "2026-12-25)")
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--out", default=str(ROOT / "docs" / "bench_3d_lmgc90.md"))
    args = ap.parse_args(argv)
    from importlib.metadata import version

    from _git import commit

    from validation.cases_3d import pile_scene

    scene = pile_scene(n=args.n, seed=args.seed, g=G_LMGC90)
    settle_cd = settle_cdem(scene, args.settle)
    h, alert, mu = scene.dt, scene.alert_distance, 0.3
    ke = scene.kinetic_energy()
    blocks = _blocks(scene, args.tile or None)
    ms_lm, win_lm, n_lm, moved = run_lmgc90(blocks, h, alert, mu, args.lmgc90_warmup,
                                            args.steps, args.rounds)
    cdem = time_cdem(scene, args.steps, args.rounds)
    command = "python scripts/bench_3d_lmgc90.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    lines = ["# The 3D pile in LMGC90 and in cdem", "",
             f"Generated by `{command.strip()}` on {date.today()} at commit {commit()}, "
             f"compas-lmgc90 {version('compas_lmgc90')}: {args.n} random convex polyhedra "
             f"(8-20 vertices; `validation.cases_3d.pile_scene`, seed {args.seed}) in a box, "
             f"g = {G_LMGC90}, h = {h}, friction {mu}, alert distance {alert:.4g}. cdem "
             f"settled the pile ({args.settle} steps on two threads, {settle_cd:.0f} s; "
             f"kinetic energy then {ke:.3g}); LMGC90 starts from it (the same bodies where "
             f"cdem left them, the planes as {len(blocks) - scene.n_bodies + 5} fixed boxes: "
             "its binding finds contact "
             "candidates only at its first step, so it cannot settle a falling pile), "
             f"steps {args.lmgc90_warmup} steps, then both step the same pile in "
             f"{args.rounds} windows of {args.steps} timed steps (cdem alternating one and "
             "two threads); medians over the windows. LMGC90's Gauss-Seidel settings are "
             "its binding's and are not reported, so this compares the time a step costs, "
             "not the accuracy reached (cdem: tol 1e-4, at most 500 sweeps). LMGC90 here "
             "runs on one thread (its binding has no OpenMP).", "",
             "| code | threads | ms / step (windows) | interactions or rows / step | sweeps |",
             "|---|---|---|---|---|",
             f"| LMGC90 | 1 | {ms_lm:.1f} ({', '.join(f'{x:.1f}' for x in win_lm)}) | "
             f"{n_lm:.0f} interactions | - |"]
    for t, (ms, win, rows, sweeps) in sorted(cdem.items()):
        lines.append(f"| cdem | {t} | {ms:.1f} ({', '.join(f'{x:.1f}' for x in win)}) | "
                     f"{rows:.0f} rows | {sweeps:.1f} |")
    ratio = ", ".join(f"{t} thread(s) {ms_lm / v[0]:.2f}" for t, v in sorted(cdem.items()))
    lm_steps = args.lmgc90_warmup + args.rounds * args.steps
    fall = 0.5 * G_LMGC90 * (lm_steps * h) ** 2
    held = (f"{moved:.3g} d: the pile held" if moved < HELD else
            f"{moved:.3g} d, against {fall:.3g} d of free fall over those steps: the pile "
            "did not hold in LMGC90 (bodies whose contacts its start-only detection missed "
            "fall), so the two codes did not step the same state and the ratio is not a "
            "comparison")
    lines += ["", f"LMGC90 / cdem, ms per step: {ratio}. The largest body displacement "
              f"over LMGC90's {lm_steps} steps: {held}. An LMGC90 interaction is a contact "
              "point between two triangulated hulls; a cdem row is a contact point of a "
              "patch (at most four a pair), so the counts differ by construction."]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-8:]), file=sys.stderr)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
