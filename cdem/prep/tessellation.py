"""Voronoi-cell rocks (``packing.shape: voronoi``; docs/model.md section 7.2,
docs/packing.md, *Voronoi rocks*): a Laguerre tessellation of the sample's box, each
cell shrunk by a gap, built in place (no deposit, no compression).

1. :func:`rsa_discs`: the generators, discs of diameters uniform in
   ``packing.size_range`` placed by random sequential addition (largest first, each at
   uniform random places until it overlaps no other) in a box of the target aspect ratio
   that they fill to :data:`RSA_FILL`.
2. :func:`laguerre_cells`: the power (Laguerre) diagram of the discs (weights ``r^2``),
   cut off at the box: every cell holds its disc, so no cell is empty; each edge knows
   the neighbour it faces. The neighbours are the pairs of the regular triangulation
   (the lifted points' lower convex hull), the dual of the diagram.
3. :func:`shrink`: every cell edge shared with a neighbour moves inward by half the
   gap (the cell is the intersection of its half-planes, each neighbour's moved); the
   edges on the box stay, so the top and bottom cells rest flat on the platens and two
   neighbours face each other across the gap ``g`` along their whole shared edge.
4. :func:`voronoi_rock`: the gap (relative to the tessellation, ``gamma``) that gives
   the target area fraction, or the one that gives ``packing.cell_gap`` in d, and the
   scale that makes the grains' mean equivalent diameter 1 (docs/model.md section 1):
   shrinking and scaling commute (``offset(s C, g / 2) = s offset(C, g / (2 s))``), so
   the fraction depends on ``gamma = g / s`` alone and the scale follows.

The network (docs/model.md section 6) is the tessellation's adjacency: the pairs whose
cells share an edge inside the box, each with the length of that edge (the section
rule ``edge``, docs/model.md section 5.2).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq
from scipy.spatial import ConvexHull

from cdem.geometry import clean_polygon, polygon_properties

__all__ = [
    "RSA_FILL",
    "Tessellation",
    "laguerre_cells",
    "rsa_discs",
    "shrink",
    "voronoi_rock",
]

# Area fraction of the generator discs in the box: random sequential addition of
# polydisperse discs jams near 0.55; below it every disc finds a place in a few tries.
RSA_FILL = 0.40
# Attempts to place one disc before random sequential addition gives up.
RSA_TRIES = 100_000
# A shrunk cell of fewer than 3 vertices, or of an area below this share of the mean
# cell's, is empty.
EMPTY_SHARE = 1e-9
# Vertices of a shrunk cell closer than this [tessellation units, about 1 d] are merged.
MERGE_TOL = 1e-9
# The relative precision of the gap's solve (on gamma = g / s).
GAP_XTOL = 1e-13
# Static reach of packing.phi for voronoi rocks (cdem.spec checks it): below, the gaps
# empty the small cells; above, the gaps (under 0.003 d) are below the contact solve's
# resolution of a touching pair.
PHI_RANGE = (0.5, 0.995)


def rsa_discs(diameters, aspect, rng, fill=RSA_FILL):
    """Random sequential addition of discs ``diameters`` in the box ``W x H`` (``H =
    aspect W``) that they fill to ``fill``; the largest first, each at uniform random
    places (inside the box) until it overlaps none placed before.

    Returns ``(centres (n, 2), (W, H))``; draws 2 numbers per try from ``rng``.
    """
    d = np.asarray(diameters, float)
    r = 0.5 * d
    area = float(np.pi * np.sum(r * r)) / fill
    w = math.sqrt(area / aspect)
    h = aspect * w
    cell = 2.0 * r.max()
    nx, ny = max(int(w / cell), 1), max(int(h / cell), 1)
    grid: dict[tuple[int, int], list[int]] = {}
    centres = np.zeros((len(d), 2))
    for k in np.argsort(-d, kind="stable"):
        rk = r[k]
        for _ in range(RSA_TRIES):
            x = rk + (w - 2.0 * rk) * rng.random()
            y = rk + (h - 2.0 * rk) * rng.random()
            gx, gy = min(int(x / w * nx), nx - 1), min(int(y / h * ny), ny - 1)
            ok = True
            for ix in (gx - 1, gx, gx + 1):
                for iy in (gy - 1, gy, gy + 1):
                    for j in grid.get((ix, iy), ()):
                        dx, dy = x - centres[j, 0], y - centres[j, 1]
                        if dx * dx + dy * dy < (rk + r[j]) ** 2:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                centres[k] = (x, y)
                grid.setdefault((gx, gy), []).append(int(k))
                break
        else:
            raise RuntimeError(f"rsa_discs: no place for disc {k} after {RSA_TRIES} tries")
    return centres, (w, h)


def regular_pairs(centres, weights) -> np.ndarray:
    """The edges ``(i < j)`` of the regular (weighted Delaunay) triangulation: the
    lower convex hull of the points lifted to ``x^2 + y^2 - w``."""
    p = np.asarray(centres, float)
    lifted = np.column_stack((p, (p * p).sum(axis=1) - np.asarray(weights, float)))
    hull = ConvexHull(lifted)
    lower = hull.simplices[hull.equations[:, 2] < 0]
    edges = lower[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2).astype(np.int64)
    edges.sort(axis=1)
    return np.unique(edges, axis=0)


def _clip(poly, labels, a0, a1, b, label):
    """Sutherland-Hodgman: the part of the convex polygon ``poly`` (list of (x, y))
    with ``a0 x + a1 y <= b``; ``labels[k]`` names the half-plane of edge ``k -> k + 1``,
    the new edge on the line gets ``label``."""
    out, out_labels = [], []
    k = len(poly)
    for m in range(k):
        px, py = poly[m]
        qx, qy = poly[(m + 1) % k]
        sp = a0 * px + a1 * py - b
        sq = a0 * qx + a1 * qy - b
        if sp <= 0.0:
            out.append((px, py))
            if sq <= 0.0:
                out_labels.append(labels[m])
            else:
                t = sp / (sp - sq)
                out_labels.append(labels[m])
                out.append((px + t * (qx - px), py + t * (qy - py)))
                out_labels.append(label)
        elif sq <= 0.0:
            t = sp / (sp - sq)
            out.append((px + t * (qx - px), py + t * (qy - py)))
            out_labels.append(labels[m])
    return out, out_labels


class Tessellation:
    """The Laguerre cells of discs in a box, as half-planes: ``planes[k]`` the list of
    ``(a0, a1, b, j)`` (unit normal ``a``, cell ``k`` on ``a . x <= b``, ``j`` the
    neighbour) of cell ``k``; ``box = (W, H)``; ``pairs (p, 2)`` and ``edge (p,)`` the
    neighbours whose cells share an edge in the box and its length (the unshrunk
    tessellation's)."""

    def __init__(self, centres, radii, box):
        self.centres = np.asarray(centres, float)
        self.radii = np.asarray(radii, float)
        self.box = (float(box[0]), float(box[1]))
        n = len(self.centres)
        w = self.radii ** 2
        cand = regular_pairs(self.centres, w)
        self.planes: list[list[tuple[float, float, float, int]]] = [[] for _ in range(n)]
        p = self.centres
        for i, j in cand:
            a = p[j] - p[i]
            norm = math.hypot(a[0], a[1])
            # power bisector: 2 x . (p_j - p_i) <= |p_j|^2 - |p_i|^2 - w_j + w_i
            b = 0.5 * ((p[j] @ p[j]) - (p[i] @ p[i]) - w[j] + w[i]) / norm
            a0, a1 = a[0] / norm, a[1] / norm
            self.planes[i].append((a0, a1, b, int(j)))
            self.planes[j].append((-a0, -a1, -b, int(i)))
        cells = self.cells(0.0)
        length: dict[tuple[int, int], list[float]] = {}
        for i, (poly, labels) in enumerate(cells):
            k = len(poly)
            for m in range(k):
                j = labels[m]
                if j < 0:
                    continue
                (px, py), (qx, qy) = poly[m], poly[(m + 1) % k]
                key = (min(i, j), max(i, j))
                length.setdefault(key, []).append(math.hypot(qx - px, qy - py))
        keys = sorted(length)
        self.pairs = np.array(keys, np.int64).reshape(-1, 2)
        # each edge is measured from both of its cells: their mean
        self.edge = np.array([sum(length[k]) / len(length[k]) for k in keys])

    def cells(self, half_gap: float) -> list:
        """Every cell with its neighbours' half-planes moved inward by ``half_gap`` (the
        box's sides stay): ``[(vertices [(x, y)], edge labels)]``, label ``j >= 0`` the
        neighbour an edge faces, ``-1`` the box."""
        w, h = self.box
        out = []
        for planes in self.planes:
            poly = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
            labels = [-1, -1, -1, -1]
            for a0, a1, b, j in planes:
                poly, labels = _clip(poly, labels, a0, a1, b - half_gap, j)
                if len(poly) < 3:
                    poly, labels = [], []
                    break
            out.append((poly, labels))
        return out

    def areas(self, half_gap: float) -> np.ndarray:
        """The cells' areas with their shared edges moved inward by ``half_gap``."""
        out = np.zeros(len(self.planes))
        for k, (poly, _) in enumerate(self.cells(half_gap)):
            if len(poly) >= 3:
                v = np.asarray(poly)
                x, y = v[:, 0], v[:, 1]
                out[k] = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
        return out


def laguerre_cells(centres, radii, box) -> Tessellation:
    """The Laguerre tessellation of the discs ``(centres, radii)`` in the box ``(W, H)``
    (with its lower-left corner at the origin)."""
    return Tessellation(centres, radii, box)


def shrink(tess: Tessellation, gamma: float) -> list:
    """The cells with every shared edge moved inward by ``gamma / 2`` (tessellation
    units), cleaned (vertices within :data:`MERGE_TOL` merged): a list of ``(k, 2)``
    arrays, or ``None`` for a cell the gap empties."""
    mean_area = tess.box[0] * tess.box[1] / len(tess.planes)
    out = []
    for poly, _ in tess.cells(0.5 * gamma):
        if len(poly) < 3:
            out.append(None)
            continue
        v = clean_polygon(np.asarray(poly), MERGE_TOL)
        try:
            area = polygon_properties(v)[1]
        except ValueError:
            out.append(None)
            continue
        out.append(v if area > EMPTY_SHARE * mean_area else None)
    return out


def _mean_eq_diameter(areas) -> float:
    return float(np.mean(np.sqrt(4.0 * np.maximum(areas, 0.0) / math.pi)))


def _empty_count(tess, gamma) -> int:
    mean_area = tess.box[0] * tess.box[1] / len(tess.planes)
    return int(np.count_nonzero(tess.areas(0.5 * gamma) <= EMPTY_SHARE * mean_area))


def _emptying_gap(tess, gamma_hi) -> float:
    """The smallest gamma (to 0.1 %) at which a cell empties, below ``gamma_hi`` (where
    one is empty)."""
    lo, hi = 0.0, gamma_hi
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        if _empty_count(tess, mid):
            hi = mid
        else:
            lo = mid
    return lo


class TessellationError(ValueError):
    """A voronoi rock that cannot be built (a gap that empties cells): its one line."""


def voronoi_rock(packing, rng):
    """The grains of a voronoi rock for the ``packing`` section: ``(shapes (world
    vertices), box (W, H), gap [d], phi, tessellation, scale)``; the tessellation's
    lengths times ``scale`` are in d. Raises :class:`TessellationError` when the gap
    leaves a cell empty, or (``cell_gap`` given) gives a phi out of :data:`PHI_RANGE`."""
    n = packing.n_particles
    lo, hi = packing.size_range
    d = rng.uniform(lo, hi, n)
    centres, box = rsa_discs(d, packing.aspect_ratio, rng)
    tess = laguerre_cells(centres, 0.5 * d, box)
    box_area = box[0] * box[1]

    def phi_of(gamma):
        return float(tess.areas(0.5 * gamma).sum()) / box_area

    def scale_of(gamma):
        return 1.0 / _mean_eq_diameter(tess.areas(0.5 * gamma))

    # a gap of the cells' mean size empties all of them: the search's upper end
    top = 2.0 * math.sqrt(box_area / n)
    if packing.cell_gap is None:
        target = float(packing.phi)
        gamma = brentq(lambda g: phi_of(g) - target, 0.0, top, xtol=GAP_XTOL * top)
        where = f"packing.phi: a voronoi rock at phi {target:g}"
    else:
        g_d = float(packing.cell_gap)

        def gap_in_d(gamma):
            areas = tess.areas(0.5 * gamma)
            m = _mean_eq_diameter(areas)
            return gamma / m - g_d if m > 0 else math.inf

        gamma = brentq(gap_in_d, 0.0, top, xtol=GAP_XTOL * top)
        where = f"packing.cell_gap: a gap of {g_d:g} d"
    empty = _empty_count(tess, gamma)
    if empty:
        edge = _emptying_gap(tess, gamma)
        lowest = phi_of(edge)
        widest = edge * scale_of(edge)
        raise TessellationError(
            f"{where} leaves {empty} of the {n} cells empty (this tessellation keeps every "
            f"cell down to phi {lowest:.3f}, a gap of {widest:.3g} d) (got "
            f"{packing.cell_gap if packing.cell_gap is not None else packing.phi})")
    phi = phi_of(gamma)
    lo, hi = PHI_RANGE
    if not lo <= phi <= hi:  # (a target phi is checked by the spec)
        raise TessellationError(
            f"{where} gives phi {phi:.4f}, beyond a voronoi rock's reach ({lo} to {hi}) "
            f"(got {packing.cell_gap})")
    scale = scale_of(gamma)
    cells = shrink(tess, gamma)
    shapes = [scale * v for v in cells]
    return {"shapes": shapes, "box": (scale * box[0], scale * box[1]), "gap": gamma * scale,
            "phi": phi, "tessellation": tess, "scale": scale, "gamma": gamma}
