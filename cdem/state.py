"""Flat arrays of the simulation state and the shape helpers that fill them.

Bodies (``n`` of them), body order = insertion order:

- ``pos[n, 2]`` centroid (length), ``ang[n]`` rotation (rad), ``vel[n, 3]``
  (vx, vy, omega);
- ``invm[n, 3]`` inverse mass and inverse polar inertia per degree of freedom,
  0 where the motion is prescribed; ``acc[n, 3]`` external acceleration of the
  free degrees of freedom (gravity + applied load / mass);
- ``radius[n]`` disc radius, or a polygon's circumradius (bounding circle);
  ``kind[n]`` 0 disc / 1 polygon; ``vstart[n]``, ``vcount[n]`` rows of the
  polygon in the vertex arrays; ``material[n]``; ``is_large[n]`` kept out of
  the cell grid; ``is_fixed[n]`` no free degree of freedom;
  ``reaction[n, 3]`` force and torque from contacts in the last step.

Polygon vertices ``verts[m, 2]`` and outward edge normals ``normals[m, 2]`` are in
the body frame (centroid at the origin, counter-clockwise); ``wverts`` and
``wnormals`` hold them in the world frame at the predicted configuration.

The tuples built here are what the kernels unpack; their order is fixed by
:data:`BODY_FIELDS`, :data:`SHAPE_FIELDS`, :data:`PAIR_FIELDS`, :data:`CONTACT_FIELDS`.
"""

from __future__ import annotations

import numpy as np

from cdem.kernels.contact import GS_BLOCK, N_CONTACT_FIELDS

BODY_FIELDS = ("pos", "ang", "vel", "invm", "acc", "radius", "kind", "vstart", "vcount",
               "material", "is_large", "is_fixed", "reaction")
SHAPE_FIELDS = ("verts", "normals", "wverts", "wnormals")
PAIR_FIELDS = ("pairs", "pair_ref", "pair_npts", "pair_feat", "pair_r", "ref_pos", "ref_ang")
CONTACT_FIELDS = ("cf", "cb", "c_pair", "c_slot", "c_feat", "c_order")

# Relative tolerance on the convexity and area checks of a polygon.
GEOMETRY_RTOL = 1e-12


def polygon_properties(vertices) -> tuple[np.ndarray, float, np.ndarray, float]:
    """Validate a convex counter-clockwise polygon; return its area properties.

    Returns ``(vertices about the centroid, area, centroid, polar second moment
    of area about the centroid)``. The second moment uses the standard
    triangle-fan formula (e.g. Bourke, "Calculating the area and centroid of
    a polygon"). Raises ``ValueError`` naming ``vertices`` for bad input.
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise ValueError(f"vertices: expected an array of shape (k >= 3, 2) (got shape {v.shape})")
    if not np.all(np.isfinite(v)):
        raise ValueError("vertices: must be finite (got NaN or infinity)")
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    size = np.ptp(v, axis=0).max()
    if size == 0.0 or abs(area) <= GEOMETRY_RTOL * size * size:
        raise ValueError(f"vertices: degenerate polygon (area {area:g})")
    if area < 0.0:
        raise ValueError(f"vertices: polygon must be counter-clockwise (signed area {area:g} < 0)")
    edges = np.roll(v, -1, axis=0) - v
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    if np.any(lengths <= GEOMETRY_RTOL * size):
        raise ValueError("vertices: degenerate polygon (repeated vertex)")
    turn = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
    if np.any(turn <= GEOMETRY_RTOL * size * size):
        raise ValueError("vertices: polygon must be strictly convex "
                         "(a reflex or collinear vertex was found)")
    cx = ((x + xn) * cross).sum() / (6.0 * area)
    cy = ((y + yn) * cross).sum() / (6.0 * area)
    second = ((x * x + x * xn + xn * xn + y * y + y * yn + yn * yn) * cross).sum() / 12.0
    polar = second - area * (cx * cx + cy * cy)
    centroid = np.array([cx, cy])
    return v - centroid, float(area), centroid, float(polar)


def edge_normals(vertices: np.ndarray) -> np.ndarray:
    """Outward unit normals of the edges ``k -> k + 1`` of a CCW polygon."""
    edges = np.roll(vertices, -1, axis=0) - vertices
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    return np.column_stack((edges[:, 1], -edges[:, 0])) / lengths[:, None]


def regular_polygon(n_vertices: int, circumradius: float, angle: float = 0.0) -> np.ndarray:
    """Counter-clockwise vertices of a regular polygon centred at the origin."""
    phi = angle + 2.0 * np.pi * np.arange(n_vertices) / n_vertices
    return circumradius * np.column_stack((np.cos(phi), np.sin(phi)))


def box(width: float, height: float) -> np.ndarray:
    """Counter-clockwise vertices of a ``width x height`` rectangle about the origin."""
    hw, hh = 0.5 * width, 0.5 * height
    return np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])


def empty_pairs(capacity: int, n_bodies: int) -> tuple:
    """Verlet-list arrays for ``capacity`` candidate pairs (warm-start memory)."""
    return (np.zeros((capacity, 2), np.int64), np.full(capacity, -1, np.int64),
            np.zeros(capacity, np.int64), np.zeros((capacity, 2), np.int64),
            np.zeros((capacity, 2, 2)), np.zeros((n_bodies, 2)), np.zeros(n_bodies))


def aligned_zeros(shape, alignment=64) -> np.ndarray:
    """Zeroed float64 array whose data starts on an ``alignment``-byte boundary."""
    count = int(np.prod(shape))
    raw = np.zeros(count + alignment // 8)
    offset = (-raw.ctypes.data % alignment) // 8
    return raw[offset:offset + count].reshape(shape)


def empty_contacts(capacity: int) -> tuple:
    """Contact-row arrays for ``capacity`` contact points (rows cache-line aligned)."""
    return (aligned_zeros((capacity, N_CONTACT_FIELDS)), np.zeros((capacity, 2), np.int64),
            np.zeros(capacity, np.int64), np.zeros(capacity, np.int64),
            np.zeros(capacity, np.int64), np.zeros(capacity // GS_BLOCK + 1, np.int64))
