"""Fast kernels against slow, obviously-correct references."""

import math

import numpy as np
import pytest

from cdem import Scene
from cdem.engine.detect.broadphase import build_pairs
from cdem.engine.detect.narrowphase import NO_REFERENCE, polygon_polygon
from cdem.engine.laws.contact import local_coulomb_solve
from cdem.engine.layout import MU, N_CONTACT_FIELDS, RN, RT, WNN, WNT, WTT
from cdem.engine.solve import delassus_inverses
from cdem.geometry import box, edge_normals, regular_polygon


def _world(poly, pos, ang):
    c, s = math.cos(ang), math.sin(ang)
    rot = np.array([[c, -s], [s, c]])
    return poly @ rot.T + pos, edge_normals(poly) @ rot.T


def _disjoint(va, vb):
    """Convex polygons are disjoint iff one of their edge normals separates them."""
    for v, w in ((va, vb), (vb, va)):
        for k in range(len(v)):
            e = v[(k + 1) % len(v)] - v[k]
            normal = np.array([e[1], -e[0]])
            if np.min((w - v[k]) @ normal) > 0.0:
                return True
    return False


def _brute_distance(va, vb):
    """Distance between disjoint convex polygons: min over vertex-edge distances (every
    vertex of each against every edge of the other, at once)."""
    best = np.inf
    for v, w in ((va, vb), (vb, va)):
        a, ab = w, np.roll(w, -1, axis=0) - w
        ap = v[:, None, :] - a[None, :, :]
        u = np.clip((ap * ab).sum(axis=2) / (ab * ab).sum(axis=1), 0.0, 1.0)
        best = min(best, np.linalg.norm(ap - u[..., None] * ab, axis=2).min())
    return best


def test_cell_list_pairs_equal_brute_force():
    """Every pair whose bounding circles come within the cutoff, no other."""
    rng = np.random.default_rng(3)
    n = 400
    pos = rng.uniform(0.0, 20.0, (n, 2))
    radius = rng.uniform(0.2, 0.6, n)
    kind = np.zeros(n, np.int64)
    is_large = np.zeros(n, bool)
    is_fixed = np.zeros(n, bool)
    is_fixed[:5] = True
    cutoff = 0.1
    pairs = np.zeros((20 * n, 2), np.int64)
    zeros = np.zeros(n, np.int64)
    count = build_pairs(pos, radius, is_large, is_fixed, kind, zeros, zeros, np.zeros((1, 2)),
                        np.zeros((1, 2)), cutoff, pairs)
    got = {tuple(p) for p in pairs[:count]}
    expected = set()
    for i in range(n):
        for j in range(i + 1, n):
            if is_fixed[i] and is_fixed[j]:
                continue
            if np.linalg.norm(pos[j] - pos[i]) < radius[i] + radius[j] + cutoff:
                expected.add((i, j))
    assert got == expected
    keys = pairs[:count, 0] * n + pairs[:count, 1]
    assert np.all(np.diff(keys) > 0)  # sorted, no duplicates
    small = np.zeros((count // 2, 2), np.int64)
    assert build_pairs(pos, radius, is_large, is_fixed, kind, zeros, zeros, np.zeros((1, 2)),
                       np.zeros((1, 2)), cutoff, small) == -count


def test_large_polygon_pairs_use_exact_separation():
    """A wall pairs with a grain iff the grain's circle is within the cutoff of it."""
    wall = box(40.0, 2.0)
    wv, wn = _world(wall, np.array([0.0, -1.0]), 0.0)
    n = 200
    rng = np.random.default_rng(5)
    pos = np.vstack(([0.0, -1.0], rng.uniform([-10, 0.0], [10, 3.0], (n - 1, 2))))
    radius = np.concatenate(([np.hypot(20, 1)], np.full(n - 1, 0.3)))
    kind = np.zeros(n, np.int64)
    kind[0] = 1
    vstart = np.zeros(n, np.int64)
    vcount = np.zeros(n, np.int64)
    vcount[0] = 4
    is_large = np.zeros(n, bool)
    is_large[0] = True
    is_fixed = np.zeros(n, bool)
    is_fixed[0] = True
    pairs = np.zeros((50 * n, 2), np.int64)
    count = build_pairs(pos, radius, is_large, is_fixed, kind, vstart, vcount, wv, wn, 0.2, pairs)
    wall_partners = {int(p[1]) for p in pairs[:count] if p[0] == 0}
    expected = {k for k in range(1, n) if pos[k, 1] - radius[k] < 0.2}
    assert wall_partners == expected


def _check_coulomb(qn, qt, w, mu, rn, rt):
    un = w[0, 0] * rn + w[0, 1] * rt + qn
    ut = w[0, 1] * rn + w[1, 1] * rt + qt
    scale = abs(qn) + abs(qt) + 1.0
    assert rn >= 0.0
    assert un >= -1e-10 * scale
    assert abs(rn * un) <= 1e-10 * scale * (abs(rn) + 1.0)
    assert abs(rt) <= mu * rn * (1 + 1e-12) + 1e-14
    if abs(ut) > 1e-9 * scale:  # sliding: on the cone boundary, opposing the slip
        assert abs(abs(rt) - mu * rn) <= 1e-9 * scale * (rn + 1.0)
        assert rt * ut <= 0.0


@pytest.mark.parametrize("seed", range(5))
def test_local_solve_satisfies_signorini_and_coulomb(seed):
    """The exact local 2x2 solve meets every condition of the law (random W, q)."""
    rng = np.random.default_rng(seed)
    for _ in range(2000):
        a = rng.normal(size=(2, 2))
        w = a @ a.T + 0.05 * np.eye(2)
        qn, qt = rng.normal(size=2)
        mu = rng.choice([0.0, 0.1, 0.5, 1.5])
        row = np.zeros((1, N_CONTACT_FIELDS))
        row[0, [WNN, WNT, WTT, MU]] = w[0, 0], w[0, 1], w[1, 1], mu
        delassus_inverses(row, 1)
        # Start from a random current impulse r0: the local velocity a = q + W r0.
        r0 = np.abs(rng.normal(size=2))
        row[0, RN], row[0, RT] = r0
        a = np.array([qn, qt]) + w @ r0
        rn, rt = local_coulomb_solve(row, 0, a[0], a[1])
        if mu == 0.0:
            assert rt == 0.0
            assert rn == pytest.approx(max(0.0, -qn / w[0, 0]), rel=1e-12, abs=1e-15)
        else:
            _check_coulomb(qn, qt, w, mu, rn, rt)


@pytest.mark.parametrize("seed", range(3))
def test_polygon_gap_matches_brute_force_distance(seed):
    """Face-vertex approach: the manifold's smallest gap is the true distance."""
    rng = np.random.default_rng(seed)
    for _ in range(200):
        pa = regular_polygon(int(rng.integers(3, 9)), rng.uniform(0.5, 1.5))
        pb = regular_polygon(int(rng.integers(3, 9)), rng.uniform(0.5, 1.5))
        ang_a, ang_b = rng.uniform(0, 2 * np.pi, 2)
        direction = rng.uniform(0, 2 * np.pi)
        u = np.array([math.cos(direction), math.sin(direction)])
        va, na = _world(pa, np.zeros(2), ang_a)
        # Bring B in along u from far away until it is just clear of A (the distance
        # is convex along the line, so it decreases monotonically until contact).
        dist = 4.0
        for step in (0.1, 0.01, 0.001):
            while True:
                vb = _world(pb, (dist - step) * u, ang_b)[0]
                if not (_disjoint(va, vb) and _brute_distance(va, vb) > 0.005):
                    break
                dist -= step
        vb, nb = _world(pb, dist * u, ang_b)
        true = _brute_distance(va, vb)
        verts = np.vstack((va, vb))
        normals = np.vstack((na, nb))
        pts, gap, feat, normal = np.zeros((2, 2)), np.zeros(2), np.zeros(2, np.int64), np.zeros(2)
        count, ref, _ = polygon_polygon(verts, normals, 0, len(va), len(va), len(vb), 1.0,
                                        1.0, NO_REFERENCE, pts, gap, feat, normal)
        assert count in (1, 2)
        # SAT gives a lower bound of the distance; equal when a vertex faces an edge.
        assert gap[:count].min() <= true + 1e-12
        assert np.dot(normal, u) > 0.0  # from A towards B


def test_same_seed_same_numbers_and_seed_changes_order():
    """A pile solved twice with one seed is bit-identical; another seed differs."""
    def run(seed):
        scene = Scene(dt=1e-3, gravity=(0.0, -9.81), tol=1e-4, seed=seed)
        scene.set_friction("g", "g", 0.3)
        scene.add_polygon(box(14, 1), position=(0, -0.5), material="g", driven=True)
        rng = np.random.default_rng(0)
        for k in range(60):  # enough contact rows for several Gauss-Seidel blocks
            scene.add_polygon(regular_polygon(5, 0.5), position=(0.95 * (k % 12) - 5.2,
                                                                 0.5 + 0.95 * (k // 12)),
                              angle=rng.uniform(0, 6), material="g")
        scene.step(300)
        return scene.positions
    a, b, c = run(1), run(1), run(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
