"""Grain shapes beyond the regular polygon (docs/model.md section 7; docs/packing.md,
*Grain shapes*): seeded random convex polygons of a given elongation, mixtures of
shapes, and the per-grain measures a sample records (inscribed and circumscribed radius,
the share of its circumscribed disc, the elongation).

Every template is a counter-clockwise polygon about its centroid whose farthest vertex
is at distance 1 (its circumscribed disc about the centroid has radius 1), or ``None``
for a disc; the packing scales it by the radius of the disc drawn for the grain, so
``packing.size_range`` keeps its meaning (the circumscribed discs' diameters) for every
shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdem.geometry import polygon_properties, regular_polygon

__all__ = [
    "GrainTemplates",
    "elongation",
    "grain_measures",
    "inscribed_radius",
    "random_convex",
    "templates_for",
]

# The random hull's vertices lie on the unit circle at angles whose gaps are at least
# this share of the mean gap 2 pi / k: no edge is a sliver (shortest edge about
# 2 sin(MIN_GAP_SHARE pi / k) before the stretch).
MIN_GAP_SHARE = 0.3
# Regular shapes by name (the names cdem.spec.SHAPES gives), their vertex counts.
NAMED = {"triangle": 3, "square": 4, "pentagon": 5, "hexagon": 6}


def second_moments(vertices) -> np.ndarray:
    """The area second-moment tensor ``[[Jxx, Jxy], [Jxy, Jyy]]`` of a polygon about its
    centroid (``Jxx = int x^2 dA``; the triangle-fan formulas)."""
    v, area, _, _ = polygon_properties(vertices)
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    jxx = ((x * x + x * xn + xn * xn) * cross).sum() / 12.0
    jyy = ((y * y + y * yn + yn * yn) * cross).sum() / 12.0
    jxy = ((x * yn + 2.0 * x * y + 2.0 * xn * yn + xn * y) * cross).sum() / 24.0
    return np.array([[jxx, jxy], [jxy, jyy]])


def elongation(vertices) -> float:
    """The grain's elongation: the aspect ratio ``a / b`` of its equivalent inertia
    ellipse, ``sqrt(J1 / J2)`` with ``J1 >= J2`` the principal second moments of area
    (1 for a disc and for every regular polygon; ``L / W`` for an ``L x W`` rectangle)."""
    j2, j1 = np.linalg.eigvalsh(second_moments(vertices))
    return float(math.sqrt(j1 / j2))


def inscribed_radius(vertices) -> float:
    """Radius of the largest disc centred on the centroid inside the polygon: the
    centroid's distance to the nearest edge line (the inradius of a regular polygon)."""
    v = polygon_properties(vertices)[0]
    edges = np.roll(v, -1, axis=0) - v
    # distance of the origin (the centroid) to the line through v_k along edge k
    dist = np.abs(v[:, 0] * edges[:, 1] - v[:, 1] * edges[:, 0]) / np.hypot(*edges.T)
    return float(dist.min())


def random_convex(n_vertices: int, stretch: float, rng) -> np.ndarray:
    """A seeded random convex polygon of ``n_vertices`` vertices and elongation ``stretch``.

    The hull of ``n_vertices`` points on the unit circle (angles with gaps of at least
    :data:`MIN_GAP_SHARE` of the mean, the rest Dirichlet-distributed, and a random
    start), made isotropic (its second-moment tensor mapped to a multiple of the
    identity by the symmetric linear map ``J^(-1/2)``), stretched by ``sqrt(stretch)``
    along x and ``1 / sqrt(stretch)`` along y (so :func:`elongation` is ``stretch``
    exactly, the long axis along x), and scaled to a circumscribed radius 1 about its
    centroid. Linear maps keep the polygon convex with all its vertices. Draws
    ``n_vertices + 1`` numbers from ``rng``.
    """
    k = int(n_vertices)
    if k < 3:
        raise ValueError(f"n_vertices: must be >= 3 (got {n_vertices})")
    if not (math.isfinite(stretch) and stretch >= 1.0):
        raise ValueError(f"elongation: must be >= 1 (got {stretch})")
    share = rng.dirichlet(np.ones(k))
    gaps = 2.0 * math.pi * (MIN_GAP_SHARE + (1.0 - MIN_GAP_SHARE) * k * share) / k
    start = rng.uniform(0.0, 2.0 * math.pi)
    angles = start + np.concatenate(([0.0], np.cumsum(gaps[:-1])))
    v = np.column_stack((np.cos(angles), np.sin(angles)))
    v = polygon_properties(v)[0]
    w, q = np.linalg.eigh(second_moments(v))
    whiten = q @ np.diag(1.0 / np.sqrt(w)) @ q.T
    s = math.sqrt(stretch)
    v = v @ whiten.T @ np.diag([s, 1.0 / s])
    v = polygon_properties(v)[0]
    return v / np.hypot(v[:, 0], v[:, 1]).max()


@dataclass
class GrainTemplates:
    """The grains' shapes before they are sized: ``templates[k]`` a polygon of
    circumscribed radius 1 about its centroid (or ``None``, a disc), ``component[k]``
    the index of its entry in the mixture (0 without one), ``turn[k]`` the angle period
    of a random orientation (``2 pi / n`` for a regular n-gon, ``2 pi`` otherwise) and
    ``disc_share[k]`` the grain's area over its circumscribed disc's."""

    templates: list
    component: np.ndarray
    turn: np.ndarray
    disc_share: np.ndarray


def _components(packing) -> list[dict]:
    """The mixture's entries as dicts ``shape, fraction, n_vertices, elongation`` (one
    entry for a single shape)."""
    if packing.shape == "mixture":
        return [c.model_dump() for c in packing.mixture]
    return [{"shape": packing.shape, "fraction": 1.0, "n_vertices": packing.n_vertices,
             "elongation": packing.elongation}]


def component_counts(fractions, n: int) -> np.ndarray:
    """Grains per entry: ``fraction x n`` rounded by largest remainders (ties to the
    earlier entry), so the counts sum to ``n``."""
    f = np.asarray(fractions, float)
    exact = f / f.sum() * n
    counts = np.floor(exact).astype(np.int64)
    order = np.argsort(-(exact - counts), kind="stable")
    counts[order[: n - int(counts.sum())]] += 1
    return counts


def _stretch(value, rng) -> float:
    if value is None:
        return 1.0
    if isinstance(value, (list, tuple)):
        lo, hi = value
        return float(rng.uniform(lo, hi)) if hi > lo else float(lo)
    return float(value)


def templates_for(packing, n: int, rng) -> GrainTemplates:
    """The templates of ``n`` grains of the ``packing`` section (``random_convex`` or a
    ``mixture``): each mixture entry gets its share of the grains
    (:func:`component_counts`), the entries are shuffled among the grains (one
    permutation drawn from ``rng``), then each grain's shape is drawn in grain order."""
    comps = _components(packing)
    counts = component_counts([c["fraction"] for c in comps], n)
    component = np.repeat(np.arange(len(comps)), counts)
    if len(comps) > 1:
        component = component[rng.permutation(n)]
    templates, turn, share = [], np.empty(n), np.empty(n)
    for k in range(n):
        c = comps[component[k]]
        shape = c["shape"]
        if shape == "disc":
            templates.append(None)
            turn[k], share[k] = 2.0 * math.pi, 1.0
            continue
        if shape == "random_convex":
            v = random_convex(c["n_vertices"], _stretch(c["elongation"], rng), rng)
            turn[k] = 2.0 * math.pi
        else:
            m = NAMED.get(shape, c["n_vertices"])
            v = regular_polygon(m, 1.0)
            turn[k] = 2.0 * math.pi / m
        templates.append(v)
        share[k] = polygon_properties(v)[1] / math.pi
    return GrainTemplates(templates, component.astype(np.int64), turn, share)


def grain_measures(shapes) -> dict:
    """Per grain: ``inscribed_radius`` (:func:`inscribed_radius`; a disc's radius),
    ``circumradius`` (the farthest vertex from the centroid), ``disc_fraction`` (the
    area over the circumscribed disc's about the centroid) and ``elongation``
    (:func:`elongation`; 1 for a disc)."""
    n = len(shapes)
    out = {key: np.empty(n) for key in ("inscribed_radius", "circumradius", "disc_fraction",
                                          "elongation")}
    for k, s in enumerate(shapes):
        if isinstance(s, float):
            values = (s, s, 1.0, 1.0)
        else:
            v, area, _, _ = polygon_properties(s)
            r = float(np.hypot(v[:, 0], v[:, 1]).max())
            values = (inscribed_radius(v), r, area / (math.pi * r * r), elongation(v))
        for key, value in zip(out, values, strict=True):
            out[key][k] = value
    return out
