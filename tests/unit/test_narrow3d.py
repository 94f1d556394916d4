"""The 3D narrow phase on known configurations: the rows a first step gives (no gravity,
bodies at rest, so q_m is the given configuration): face-face patches, their reduction
to four points, edge-edge contacts, a sphere on a cube's edge, the reference face kept
while a face wobbles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdem import Scene3D
from cdem.engine import layout as L
from cdem.engine.detect.narrowphase import REFERENCE_HYSTERESIS
from cdem.engine.detect.narrowphase3d import CLIP_RTOL
from cdem.geometry3d import axis_angle_quat, cube


def _rows(s):
    e = s.engine
    nc = int(e.istate[L.S_NCONTACTS])
    cf = e.contacts.cf[:nc]
    return cf[:, L.N3:L.N3 + 3], cf[:, L.GAP3], cf[:, L.PX3:L.PX3 + 3]


def _two_cubes(q_top=(1, 0, 0, 0), z_top=0.999, q_low=(1, 0, 0, 0)):
    s = Scene3D(dt=1e-3, tol=1e-10, alert_distance=0.01)
    s.add_polyhedron(cube(1.0), position=(0, 0, 0), orientation=q_low)
    s.add_polyhedron(cube(1.0), position=(0, 0, z_top), orientation=q_top)
    s.step(1)
    return s


def test_aligned_cubes_touch_on_their_four_corners():
    normal, gap, pts = _rows(_two_cubes())
    assert len(gap) == 4
    np.testing.assert_allclose(normal, np.tile([0, 0, 1.0], (4, 1)), atol=1e-15)
    np.testing.assert_allclose(gap, -0.001, atol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(pts[:, :2]), axis=0), 0.5, atol=1e-9)


def test_a_turned_face_gives_an_octagon_reduced_to_its_largest_square():
    """The upper cube turned 45 degrees about z: the clipped patch is the regular octagon
    of inradius 0.5; the four points kept span the largest quadrilateral of its corners,
    the square of area 2 R^2 (R = 0.5 / cos 22.5 deg)."""
    normal, gap, pts = _rows(_two_cubes(q_top=axis_angle_quat([0, 0, 1], math.pi / 4)))
    assert len(gap) == 4
    np.testing.assert_allclose(normal[:, 2], 1.0, atol=1e-15)
    xy = pts[:, :2]
    order = np.argsort(np.arctan2(xy[:, 1], xy[:, 0]))
    x, y = xy[order, 0], xy[order, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    r = 0.5 / math.cos(math.pi / 8)
    # the side planes are moved out by CLIP_RTOL times the bounding radius (0.87e-9), so
    # the corners move by about that and the area by the perimeter times it
    shift = CLIP_RTOL * math.sqrt(0.75)
    assert area == pytest.approx(2 * r * r, abs=4 * 2 * r * math.sqrt(2.0) * shift * 2)


def test_crossed_edges_touch_at_one_point():
    """The lower cube turned 45 deg about x (an edge on top, along x), the upper about y
    (an edge below, along y), overlapping by 1e-3: one point at the crossing, normal z."""
    d = math.sqrt(2.0) - 1e-3
    s = _two_cubes(q_low=axis_angle_quat([1, 0, 0], math.pi / 4),
                   q_top=axis_angle_quat([0, 1, 0], math.pi / 4), z_top=d)
    normal, gap, pts = _rows(s)
    assert len(gap) == 1
    np.testing.assert_allclose(normal[0], [0, 0, 1], atol=1e-12)
    assert gap[0] == pytest.approx(-1e-3, abs=1e-12)
    np.testing.assert_allclose(pts[0], [0, 0, 0.5 * d], atol=1e-12)


def test_a_sphere_on_a_cube_edge_has_the_diagonal_normal():
    s = Scene3D(dt=1e-3, alert_distance=0.01)
    s.add_polyhedron(cube(1.0))
    q = np.array([0.5, 0.1, 0.5])  # a point of the edge x = z = 0.5
    s.add_sphere(0.3, position=q + 0.299 * np.array([1.0, 0.0, 1.0]) / math.sqrt(2.0))
    s.step(1)
    normal, gap, pts = _rows(s)
    centre = s.positions[1]
    dist = np.linalg.norm(centre - q)
    assert len(gap) == 1
    np.testing.assert_allclose(normal[0], (centre - q) / dist, atol=1e-12)
    assert gap[0] == pytest.approx(dist - 0.3, abs=1e-12)


def test_the_reference_face_is_kept_while_a_face_wobbles():
    """The upper cube's bottom face rocks by +-1e-6 rad about x step after step: the
    reference face (the lower cube's top) and the contact normal stay."""
    s = Scene3D(dt=1e-3, tol=1e-10, alert_distance=0.01)
    s.add_polyhedron(cube(1.0), driven=True)
    top = s.add_polyhedron(cube(1.0), position=(0, 0, 0.9995), driven=True)
    refs, normals = [], []
    for k in range(20):
        s.set_velocity(top, (0, 0, 0), omega=(1e-3 * (-1) ** k, 0, 0))
        s.step(1)
        refs.append(int(s.engine.pairs.pair_ref[0]))
        normals.append(_rows(s)[0].copy())
    assert len(set(refs)) == 1
    for n in normals:
        np.testing.assert_array_equal(n, normals[0])


def test_reduce_patch_keeps_both_ends_of_an_edge_in_contact():
    """An edge resting on a face (both ends at gap -0.01) among four farther points of
    positive gap: both ends are kept (the farthest-point rule alone dropped one)."""
    from cdem.engine.detect.narrowphase3d import reduce_patch

    pts = np.array([[0.0, 0.0, 0, -0.01, 1], [0.3, 0.0, 0, -0.01, 2],
                    [-1.0, -1.0, 0, 0.01, 3], [1.0, -1.0, 0, 0.01, 4],
                    [1.0, 1.0, 0, 0.01, 5], [-1.0, 1.0, 0, 0.01, 6]])
    out = pts.copy()
    kept = reduce_patch(out, len(pts))
    assert kept == L.MAX_PATCH
    assert {1.0, 2.0} <= set(out[:kept, 4])


def _sat_axes(verts_a, hull_a, verts_b, hull_b):
    """Every face normal of both hulls and every edge-pair cross product, (k, 3)."""
    def edges(v, hull):
        es = {tuple(sorted((f[k], f[(k + 1) % len(f)]))) for f in hull.faces
              for k in range(len(f))}
        return np.array([v[b] - v[a] for a, b in es])
    axes = [np.cross(v[[f[1] for f in h.faces]] - v[[f[0] for f in h.faces]],
                     v[[f[2] for f in h.faces]] - v[[f[0] for f in h.faces]])
            for v, h in ((verts_a, hull_a), (verts_b, hull_b))]
    ea, eb = edges(verts_a, hull_a), edges(verts_b, hull_b)
    axes.append(np.cross(ea[:, None, :], eb[None, :, :]).reshape(-1, 3))
    axes = np.concatenate(axes)
    norm = np.linalg.norm(axes, axis=1)
    return axes[norm > 1e-9] / norm[norm > 1e-9, None]


def _sat_separation(axes, verts_a, verts_b):
    """Brute force: the largest separation over ``axes`` (negative: the overlap along the
    least-overlapping axis). Translation keeps the axes."""
    pa, pb = verts_a @ axes.T, verts_b @ axes.T
    return float(np.max(np.maximum(pb.min(0) - pa.max(0), pa.min(0) - pb.max(0))))


RANDOM_HULL_CASES = 300


def test_the_patch_is_as_deep_as_the_separating_axis_on_random_hulls():
    """Random convex hulls (8-20 vertices) at random orientations, brought to a small
    overlap or gap: the patch's deepest point has the separating-axis overlap, exactly
    (1e-9) when the patch's normal is the separating axis, else within the reference
    hysteresis. (A property check of one placement: the defects it guards against showed
    over time, in a settling pile, where a kept feature drifts; the 500-pile slow test
    catches those.)"""
    from cdem.geometry3d import polyhedron_properties, quat_to_matrix, random_convex

    rng = np.random.default_rng(7)
    checked = exact = 0
    for _ in range(RANDOM_HULL_CASES):
        hulls = [polyhedron_properties(random_convex(int(rng.integers(8, 21)), rng, 0.5))
                 for _ in range(2)]
        quats = [q / np.linalg.norm(q) for q in rng.normal(size=(2, 4))]
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        world = [h.vertices @ quat_to_matrix(q).T for h, q in zip(hulls, quats, strict=True)]
        # place b along direction at a separation drawn in [-0.03, 0.005] (bisection)
        target = rng.uniform(-0.03, 0.005)
        lo, hi = 0.0, 2.0
        axes = _sat_axes(world[0], hulls[0], world[1], hulls[1])
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            sep = _sat_separation(axes, world[0], world[1] + mid * direction)
            lo, hi = (mid, hi) if sep < target else (lo, mid)
        offset = 0.5 * (lo + hi) * direction
        sat = _sat_separation(axes, world[0], world[1] + offset)
        s = Scene3D(dt=1e-9, tol=1e-10, alert_distance=0.01)
        s.add_polyhedron(hulls[0].vertices, position=(0, 0, 0), orientation=quats[0])
        s.add_polyhedron(hulls[1].vertices, position=tuple(offset), orientation=quats[1])
        s.step(1)
        normal, gap, _ = _rows(s)
        assert len(gap) > 0
        # the reference feature is preferred (faces of i, of j, then edges) within
        # REFERENCE_HYSTERESIS of the smaller bounding radius (at most 0.5 here): the
        # patch's depth is the separating axis's to within that, and exactly (1e-9) when
        # the normal is the separating axis itself
        hyst = REFERENCE_HYSTERESIS * 0.5 + 1e-9
        along = _sat_separation(normal[:1], world[0], world[1] + offset)
        assert sat - hyst <= gap.min() <= sat + hyst, (gap, sat)
        if along >= sat - 1e-12:
            assert gap.min() <= sat + 1e-9, (gap, sat)
            exact += 1
        checked += 1
    assert checked == RANDOM_HULL_CASES and exact > 2 * checked // 3, exact


def test_a_box_past_a_ledge_tips_off_it():
    """A unit cube resting on a fixed one with its centre 0.1 beyond the lower cube's edge
    tips over that edge under gravity: no contact point may prop its overhanging corner
    in empty space. After 1.5 t0 it has turned by more than 0.3 rad, outwards (with the
    deepest vertex added whatever the separating axis, it did not turn at all: 6e-7 rad)."""
    s = Scene3D(dt=1e-3, gravity=(0.0, 0.0, -1.0), tol=1e-8, max_iter=1000)
    s.add_polyhedron(cube(1.0), position=(0, 0, 0), driven=True)
    top = s.add_polyhedron(cube(1.0), position=(0.6, 0, 1.0))
    s.step(1500)
    w = abs(s.orientations[top][0])
    angle = 2.0 * math.acos(min(1.0, w))
    assert angle > 0.3, angle
    assert s.positions[top][0] > 0.6
