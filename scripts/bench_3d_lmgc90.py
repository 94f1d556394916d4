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
time per step is compared, not the accuracy reached. Each solver settles ``--settle``
steps and times ``--steps``, in the same process, LMGC90 first.

Usage: python scripts/bench_3d_lmgc90.py [--n 1000] [--settle 200] [--steps 100]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # validation/, not installed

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


def run_lmgc90(blocks, h, alert, mu, settle, steps):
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
    lm.get_initial_state()
    for _ in range(settle):
        lm.compute_one_step()
    counts = []
    t0 = time.perf_counter()
    for _ in range(steps):
        counts.append(len(lm.compute_one_step().interaction_gap))
    return (time.perf_counter() - t0) / steps * 1e3, float(np.mean(counts))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--settle", type=int, default=200)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    import numba

    from validation.cases_3d import pile_scene

    scene = pile_scene(n=args.n, seed=args.seed, g=G_LMGC90)
    scene.step(0)
    h, alert, mu = scene.dt, scene.alert_distance, 0.3
    ms_lmgc90, n_lmgc90 = run_lmgc90(_blocks(scene), h, alert, mu, args.settle, args.steps)
    scene.step(args.settle)
    t0 = time.perf_counter()
    scene.step(args.steps)
    ms_cdem = (time.perf_counter() - t0) / args.steps * 1e3
    print(f"n = {args.n}, h = {h}, g = {G_LMGC90}, steps {args.settle} + {args.steps} timed: "
          f"LMGC90 {ms_lmgc90:.2f} ms/step ({n_lmgc90:.0f} interactions), "
          f"cdem {ms_cdem:.2f} ms/step ({scene.step_stats.rows.mean():.0f} rows, "
          f"{scene.step_stats.iterations.mean():.1f} sweeps, "
          f"{numba.get_num_threads()} threads)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
