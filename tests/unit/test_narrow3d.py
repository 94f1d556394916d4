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
