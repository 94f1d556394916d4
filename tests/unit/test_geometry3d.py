"""3D geometry: the hull's mass properties against the analytic values of a box, a cube,
a regular tetrahedron, the five regular solids and a sphere; faces, edges and the
principal frame; bad input; the quaternion kernels (exact integration of a rotation
about a fixed axis)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdem.engine.rigid3d import rotate_quat
from cdem.geometry3d import (
    axis_angle_quat,
    box3,
    cube,
    matrix_to_quat,
    octahedron,
    platonic,
    polyhedron_properties,
    quat_multiply,
    quat_to_matrix,
    random_convex,
    sphere_properties,
    tetrahedron,
)

# Round-off of sums over a few dozen tetrahedra: a few hundred ulps is ample.
RTOL = 1e-12


def test_box_mass_properties_are_exact():
    """V = abc, I = V (b^2 + c^2) / 12 ... in the principal frame (sorted ascending)."""
    a, b, c = 1.0, 2.0, 3.0
    p = polyhedron_properties(box3(a, b, c) + [0.3, -0.2, 5.0])
    v = a * b * c
    assert p.volume == pytest.approx(v, rel=RTOL)
    np.testing.assert_allclose(p.centroid, [0.3, -0.2, 5.0], atol=1e-14 * 5)
    expected = sorted([v * (b * b + c * c) / 12, v * (a * a + c * c) / 12,
                       v * (a * a + b * b) / 12])
    np.testing.assert_allclose(p.inertia, expected, rtol=RTOL)
    assert len(p.faces) == 6 and all(len(f) == 4 for f in p.faces)
    assert len(p.edges) == 12
    assert np.linalg.det(p.rotation) == pytest.approx(1.0)
    # the principal frame: the body-frame second moment is diagonal
    second = np.einsum("ki,kj->ij", p.vertices, p.vertices)
    assert abs(second - np.diag(np.diag(second))).max() < 1e-12


def test_cube_keeps_the_given_frame():
    """An isotropic inertia keeps the given frame (no arbitrary eigenvectors)."""
    p = polyhedron_properties(cube(2.0))
    np.testing.assert_array_equal(p.rotation, np.eye(3))
    np.testing.assert_allclose(p.inertia, 8.0 * 8.0 / 12.0, rtol=RTOL)


def test_tetrahedron_mass_properties_are_exact():
    """Regular tetrahedron of edge a: V = a^3 / (6 sqrt 2), I = V a^2 / 20 (isotropic),
    centroid at the circumcentre."""
    p = polyhedron_properties(tetrahedron(1.0))
    a = math.sqrt(8.0 / 3.0)
    v = a ** 3 / (6.0 * math.sqrt(2.0))
    assert p.volume == pytest.approx(v, rel=RTOL)
    np.testing.assert_allclose(p.inertia, v * a * a / 20.0, rtol=1e-10)
    np.testing.assert_allclose(p.centroid, 0.0, atol=1e-15)
    assert len(p.faces) == 4 and len(p.edges) == 6


def test_octahedron_and_sphere():
    """Octahedron of circumradius r: V = 4 r^3 / 3, I = V r^2 / 5; sphere 4/3 pi r^3,
    2/5 V r^2."""
    p = polyhedron_properties(octahedron(1.0))
    assert p.volume == pytest.approx(4.0 / 3.0, rel=RTOL)
    np.testing.assert_allclose(p.inertia, 4.0 / 3.0 / 5.0, rtol=1e-10)
    v, i = sphere_properties(0.5)
    assert v == pytest.approx(math.pi / 6.0) and i == pytest.approx(0.4 * v * 0.25)


@pytest.mark.parametrize("name, faces, edge, volume", [
    # edge a of the solid inscribed in the unit sphere, and its volume in a^3
    ("tetrahedron", 4, math.sqrt(8.0 / 3.0), math.sqrt(2.0) / 12.0),
    ("cube", 6, 2.0 / math.sqrt(3.0), 1.0),
    ("octahedron", 8, math.sqrt(2.0), math.sqrt(2.0) / 3.0),
    ("dodecahedron", 12, 4.0 / (math.sqrt(3.0) * (1.0 + math.sqrt(5.0))),
     (15.0 + 7.0 * math.sqrt(5.0)) / 4.0),
    ("icosahedron", 20, 4.0 / math.sqrt(10.0 + 2.0 * math.sqrt(5.0)),
     5.0 * (3.0 + math.sqrt(5.0)) / 12.0),
])
def test_regular_solids_are_inscribed_with_their_analytic_volume(name, faces, edge, volume):
    """Every vertex on the circumscribed sphere, the face count, every edge of the
    textbook length for circumradius 1, and the volume (V = c a^3) to round-off; a regular
    solid's inertia is isotropic."""
    v = platonic(name, 1.0)
    h = polyhedron_properties(v)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, rtol=RTOL)
    assert len(h.faces) == faces
    lengths = np.linalg.norm(h.vertices[h.edges[:, 0]] - h.vertices[h.edges[:, 1]], axis=1)
    np.testing.assert_allclose(lengths, edge, rtol=1e-10)
    assert h.volume == pytest.approx(volume * edge ** 3, rel=RTOL)
    np.testing.assert_allclose(h.inertia, h.inertia.mean(), rtol=1e-10)
    with pytest.raises(ValueError, match="not a regular solid"):
        platonic("sphere")


def test_hull_drops_interior_points_and_faces_are_outward_ccw():
    rng = np.random.default_rng(1)
    pts = np.vstack((random_convex(15, rng), 0.01 * rng.normal(size=(5, 3))))
    p = polyhedron_properties(pts)
    assert len(p.vertices) == 15
    for face, n in zip(p.faces, p.normals, strict=True):
        v = p.vertices[face]
        # every vertex behind the face plane, the face counter-clockwise about n
        assert (p.vertices @ n - v[0] @ n).max() < 1e-12
        area = sum(np.cross(v[k], v[(k + 1) % len(v)]) for k in range(len(v)))
        assert area @ n > 0.0
    # Euler: V - E + F = 2
    assert len(p.vertices) - len(p.edges) + len(p.faces) == 2


@pytest.mark.parametrize("vertices, message", [
    (np.zeros((3, 3)), "k >= 4"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], "degenerate"),
    ([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], "degenerate"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.nan]], "finite"),
])
def test_degenerate_polyhedra_are_refused(vertices, message):
    with pytest.raises(ValueError, match=f"^vertices: .*{message}"):
        polyhedron_properties(vertices)


def test_quaternion_conversions_round_trip():
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q = q if q[0] >= 0 else -q
        np.testing.assert_allclose(matrix_to_quat(quat_to_matrix(q)), q, atol=1e-14)
    a, b = axis_angle_quat([1, 0, 0], 0.3), axis_angle_quat([0, 1, 0], 0.7)
    np.testing.assert_allclose(quat_to_matrix(quat_multiply(a, b)),
                               quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-15)


@pytest.mark.parametrize("rate", [1e-3, 3.0, 40.0])
def test_rotation_about_a_fixed_axis_is_integrated_exactly(rate):
    """n steps of exp(omega h / 2) q turn by exactly n |omega| h about omega: round-off
    only (a few ulps a step), including the small-angle series."""
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    q = axis_angle_quat([0.0, 1.0, 0.0], 0.4)
    h, n = 1e-3, 2000
    w = rate * axis
    cur = q.copy()
    for _ in range(n):
        cur = np.array(rotate_quat(*cur, *w, h))
    expected = quat_multiply(axis_angle_quat(axis, rate * h * n), q)
    assert abs(abs(cur @ expected) - 1.0) < 1e-13
    assert abs(np.linalg.norm(cur) - 1.0) < 1e-15


def test_clip_convex_keeps_the_part_on_the_normal_side_and_no_flake():
    """A unit cube cut at z = 0.2 keeps its 8 corners' part above (volume 0.3); a plane
    through its top face, or 1e-13 or 1e-6 below it, leaves no solid worth a grain (None:
    flat, or under MIN_CLIP_SHARE of the volume)."""
    from cdem.geometry3d import clip_convex, cube, polyhedron_properties

    c = cube(1.0)
    part = clip_convex(c, (0, 0, 0.2), (0, 0, 1))
    assert len(part) == 8 and polyhedron_properties(part).volume == pytest.approx(0.3)
    for below in (0.0, 1e-13, 1e-6):
        assert clip_convex(c, (0, 0, 0.5 - below), (0, 0, 1)) is None
