"""The cached polygon-polygon call gives the full call's result, bit for bit, or
declines.

``polygon_polygon_cached`` stands in for ``polygon_polygon_full`` when the last full
call's choices (reference face, incident edge) provably still hold after a bounded
motion (narrowphase.polygon_polygon_cached). The reference is the full call on the
moved configuration with the same previous reference face; the comparison is exact,
since the cached call runs the same manifold code on the same choices. If a bound
were wrong the two would differ in the points, the gaps or the feature ids.
"""

import numpy as np

from cdem.engine.detect.narrowphase import (
    NO_REFERENCE,
    polygon_polygon_cached,
    polygon_polygon_full,
)
from cdem.geometry import regular_polygon

ALERT = 0.05


def _normals(v):
    e = np.roll(v, -1, axis=0) - v
    length = np.hypot(e[:, 0], e[:, 1])
    return np.column_stack((e[:, 1], -e[:, 0])) / length[:, None]


def _world(local, centre, angle):
    c, s = np.cos(angle), np.sin(angle)
    v = local @ np.array([[c, s], [-s, c]]) + centre
    return v, _normals(v)


def _pair(rng):
    """Two random regular polygons (3-7 sides) near contact: gap in [-0.02, 0.04]."""
    na, nb = rng.integers(3, 8, size=2)
    ra, rb = rng.uniform(0.3, 0.8, size=2)
    pa, pb = regular_polygon(na, ra), regular_polygon(nb, rb)
    ang_a, ang_b = rng.uniform(0, 2 * np.pi, size=2)
    u = rng.normal(size=2)
    u /= np.linalg.norm(u)
    va, nma = _world(pa, np.zeros(2), ang_a)
    target = rng.uniform(-0.02, 0.04)
    lo, hi = 0.0, ra + rb + 0.1
    for _ in range(60):  # bisect the centre distance to the target SAT separation
        mid = 0.5 * (lo + hi)
        vb, nmb = _world(pb, mid * u, ang_b)
        sep = polygon_polygon_full(np.vstack((va, vb)), np.vstack((nma, nmb)), 0, na, na, nb,
                                   min(ra, rb), 1.0, NO_REFERENCE)[2]
        lo, hi = (mid, hi) if sep < target else (lo, mid)
    return pa, pb, ra, rb, ang_a, ang_b, hi * u


def test_cached_call_is_the_full_call_or_declines():
    """2000 pairs, each moved by a random translation and rotations log-uniform in
    [1e-8, 1e-2] (a Verlet-list pair moves far less than 1e-2 between full calls in a
    quasi-static run): every accepted cached call equals the full call exactly, and
    both outcomes occur often (so neither branch is a dead test)."""
    rng = np.random.default_rng(11)
    accepted = declined = 0
    for _ in range(2000):
        pa, pb, ra, rb, ang_a, ang_b, cb = _pair(rng)
        na, nb = len(pa), len(pb)
        scale = min(ra, rb)
        va, nma = _world(pa, np.zeros(2), ang_a)
        vb, nmb = _world(pb, cb, ang_b)
        first = polygon_polygon_full(np.vstack((va, vb)), np.vstack((nma, nmb)), 0, na, na, nb,
                                     scale, ALERT, NO_REFERENCE)
        count, ref, _, max_sep, inc, margin = first[:6]
        if inc < 0:
            continue  # returned before choosing a face: no cache
        size = 10.0 ** rng.uniform(-8, -2, size=4)
        sign = rng.choice((-1.0, 1.0), size=4)
        da = rng.normal(size=2) * size[0]
        db = rng.normal(size=2) * size[1]
        ta, tb = sign[2] * size[2], sign[3] * size[3]
        va, nma = _world(pa, da, ang_a + ta)
        vb, nmb = _world(pb, cb + db, ang_b + tb)
        verts, normals = np.vstack((va, vb)), np.vstack((nma, nmb))
        turned = abs(ta) + abs(tb)
        lever = 2.0 * (ra + rb) + ALERT  # the engine's lever with no Verlet skin
        moved = np.linalg.norm(da) + np.linalg.norm(db) + lever * turned
        cached = polygon_polygon_cached(verts, normals, 0, na, na, nb, scale, ALERT, ref, inc,
                                        max_sep, margin, moved, turned)
        if cached[0] < 0:
            declined += 1
            continue
        accepted += 1
        full = polygon_polygon_full(verts, normals, 0, na, na, nb, scale, ALERT, ref)
        assert full[1] == ref  # the full call keeps the reference face
        k = cached[0]
        assert full[0] == k
        assert full[2] == cached[1]  # the separation, bit for bit
        assert not full[6]  # no separated-corner correction
        assert full[7:9] == cached[2:4]  # the normal
        assert full[9:9 + 4 * k] == cached[4:4 + 4 * k]  # points, gaps, feature ids
    assert accepted > 300 and declined > 800, (accepted, declined)  # measured 446, 1554


def test_cached_call_declines_without_a_cache():
    va, nma = _world(regular_polygon(5, 0.5), np.zeros(2), 0.1)
    vb, nmb = _world(regular_polygon(5, 0.5), np.array([0.0, 0.85]), 0.3)
    verts, normals = np.vstack((va, vb)), np.vstack((nma, nmb))
    full = polygon_polygon_full(verts, normals, 0, 5, 5, 5, 0.5, ALERT, NO_REFERENCE)
    assert full[0] > 0 and full[4] >= 0
    args = (verts, normals, 0, 5, 5, 5, 0.5, ALERT)
    assert polygon_polygon_cached(*args, full[1], full[4], full[3], full[5], 0.0, 0.0)[0] > 0
    assert polygon_polygon_cached(*args, NO_REFERENCE, full[4], full[3], full[5], 0, 0)[0] < 0
    assert polygon_polygon_cached(*args, full[1], -1, full[3], full[5], 0.0, 0.0)[0] < 0
    # a motion bound that could bring the largest separation past the alert distance
    assert polygon_polygon_cached(*args, full[1], full[4], full[3], full[5], 1.0, 0.0)[0] < 0
    # a rotation that could change the incident edge
    assert polygon_polygon_cached(*args, full[1], full[4], full[3], full[5], 0.0,
                                  full[5])[0] < 0


def test_cached_call_tracks_a_corner_turning_on_a_face():
    """A corner of B on a face of A, B tilted by eps (log-uniform in [1e-7, 1e-4]) from
    the symmetric position where its two edges at that corner are equally anti-parallel
    to the face: the incident edge's margin is about eps. Rotations of the same order
    can swap the incident edge; a cached call that ignored the rotation would keep the
    old edge and differ from the full call in the feature ids and points."""
    rng = np.random.default_rng(12)
    accepted = declined = swapped = 0
    for _ in range(1500):
        n = int(rng.integers(3, 8))
        ra, rb = rng.uniform(0.3, 0.8, size=2)
        pa, pb = regular_polygon(n, ra), regular_polygon(n, rb)
        turn = rng.uniform(0, 2 * np.pi)  # the whole configuration's orientation
        rot = np.array([[np.cos(turn), np.sin(turn)], [-np.sin(turn), np.cos(turn)]])
        ang_a = 0.5 * np.pi - np.pi / n + turn  # face 0 of A faces +y (before the turn)
        eps = rng.choice((-1.0, 1.0)) * 10.0 ** rng.uniform(-7, -4)
        ang_b = -0.5 * np.pi + turn + eps  # vertex 0 of B points down at it
        gap = rng.uniform(-0.01, 0.03)
        cb = np.array([rng.uniform(-0.3, 0.3) * ra, ra * np.cos(np.pi / n) + rb + gap]) @ rot
        va, nma = _world(pa, np.zeros(2), ang_a)
        vb, nmb = _world(pb, cb, ang_b)
        first = polygon_polygon_full(np.vstack((va, vb)), np.vstack((nma, nmb)), 0, n, n, n,
                                     min(ra, rb), ALERT, NO_REFERENCE)
        ref, max_sep, inc, margin = first[1], first[3], first[4], first[5]
        assert first[0] >= 1 and inc >= 0
        tb = rng.choice((-1.0, 1.0)) * abs(eps) * 10.0 ** rng.uniform(-1.5, 0.5)
        vb, nmb = _world(pb, cb, ang_b + tb)
        verts, normals = np.vstack((va, vb)), np.vstack((nma, nmb))
        lever = 2.0 * (ra + rb) + ALERT
        cached = polygon_polygon_cached(verts, normals, 0, n, n, n, min(ra, rb), ALERT, ref,
                                        inc, max_sep, margin, lever * abs(tb), abs(tb))
        full = polygon_polygon_full(verts, normals, 0, n, n, n, min(ra, rb), ALERT, ref)
        swapped += full[4] != inc
        if cached[0] < 0:
            declined += 1
            continue
        accepted += 1
        k = cached[0]
        assert full[4] == inc and full[0] == k and full[2] == cached[1]
        assert not full[6] and full[7:9 + 4 * k] == cached[2:4 + 4 * k]
    # measured: 959 accepted, 541 declined, 177 swaps of the incident edge
    assert accepted > 600 and declined > 300 and swapped > 100, (accepted, declined, swapped)
