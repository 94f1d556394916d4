"""Shapes: convex polygon checks and mass properties, edge normals, and the vertex
helpers (regular polygons, boxes) scenes are built from.

Vertices are counter-clockwise ``(k, 2)`` arrays in the body frame.
"""

from __future__ import annotations

import numpy as np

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


def clean_polygon(poly, tol=1e-7):
    """Drop repeated and collinear vertices (a cut passing near a vertex): a vertex
    within ``tol`` of the one before it, or whose turn is at most ``tol^2``."""
    changed = True
    while changed and len(poly) > 3:
        changed = False
        k = len(poly)
        for a in range(k):
            p, q, r = poly[a - 1], poly[a], poly[(a + 1) % k]
            turn = (q[0] - p[0]) * (r[1] - q[1]) - (q[1] - p[1]) * (r[0] - q[0])
            if np.hypot(*(q - p)) < tol or turn <= tol * tol:
                poly = np.delete(poly, a, axis=0)
                changed = True
                break
    return poly
