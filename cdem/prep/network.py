"""The cohesive network of a packed sample, in NumPy and SciPy (docs/model.md sections 5.2
and 6).

Pipeline of :func:`build_network`, each step a public function:

1. :func:`delaunay_pairs`: the edges of the Delaunay triangulation of the centres.
2. :func:`drop_hull_slivers`: remove the long edges a plain triangulation adds along
   the free surface. Default rule ``"mirror"``: triangulate the centres with their
   mirror images across the four sides of the sample box and keep the real-real
   edges. Equivalently (in general position), keep the pairs whose Voronoi dual,
   clipped to the box, is not empty.
3. :func:`voronoi_sections`: the length of each pair's Voronoi edge clipped to the
   box (the paste section of ``section: voronoi``); a pair with an empty clipped
   dual gets 0 and is dropped and counted by :func:`build_network`.
4. :func:`reduce_to_coordination`: remove pairs uniformly at random (seeded) down to
   a target mean coordination ``z = 2 n_pairs / N``.
5. :func:`coordination`: ``z`` over all particles and over the bulk ones.

Fabric statistics of pair or contact normals: :func:`fabric_anisotropy`,
:func:`orientation_histogram`.

Units: lengths in mean equivalent diameters ``d`` (docs/model.md section 1); a box is
``(xmin, ymin, xmax, ymax)`` [d]. Pair arrays are ``int64`` of shape
``(n_pairs, 2)`` with ``i < j`` in each row and rows sorted lexicographically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import Delaunay, QhullError, Voronoi

from cdem.engine.laws.cohesion import COHESION_PARAMETERS, CohesionParams
from cdem.engine.layout import N_PTS3

__all__ = [
    "SECTION_RULES",
    "SLIVER_RULES",
    "DroppedPairs",
    "Network",
    "build_network",
    "bulk_particles",
    "coordination",
    "default_box",
    "delaunay_pairs",
    "drop_hull_slivers",
    "fabric_anisotropy",
    "orientation_histogram",
    "pair_normals",
    "diameter_sections",
    "radius_sections",
    "reduce_to_coordination",
    "voronoi_sections",
]

SLIVER_RULES = ("mirror", "length", "none")
SECTION_RULES = ("diameter", "voronoi", "radius", "edge")

# Bulk particles: farther than this from every side of the box [mean diameters].
BULK_MARGIN = 2.0
# A clipped Voronoi edge shorter than this is empty: a round-off remnant of a
# degenerate (cocircular) configuration [mean diameters].
ZERO_SECTION = 1e-9


# --- geometry helpers -----------------------------------------------------------------------


def _as_centres(centres: Any) -> np.ndarray:
    """Centres ``(n, 2)`` or, in 3D, ``(n, 3)``."""
    points = np.asarray(centres, dtype=float)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise ValueError(f"centres: must have shape (n, 2) or (n, 3) (got shape {points.shape})")
    if not np.isfinite(points).all():
        raise ValueError("centres: must be finite")
    return points


def _as_radii(radii: Any, n: int) -> np.ndarray:
    r = np.asarray(radii, dtype=float)
    if r.shape != (n,):
        raise ValueError(f"radii: must have shape ({n},) (got shape {r.shape})")
    if not (np.isfinite(r).all() and (r > 0).all()):
        raise ValueError("radii: must be finite and > 0")
    return r


def _as_pairs(pairs: Any, n: int) -> np.ndarray:
    p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if p.size and (p.min() < 0 or p.max() >= n):
        raise ValueError(f"pairs: indices must be in [0, {n}) (got {p.min()}..{p.max()})")
    return p


def default_box(centres: Any, radii: Any) -> tuple[float, float, float, float]:
    """The centres' bounding box enlarged by the largest radius on every side.

    Parameters
    ----------
    centres : (n, 2) particle centres [d].
    radii : (n,) equivalent radii [d].

    Returns
    -------
    ``(xmin, ymin, xmax, ymax)`` [d] (3D: ``(xmin, ymin, zmin, xmax, ymax, zmax)``).
    """
    points = _as_centres(centres)
    margin = float(_as_radii(radii, len(points)).max())
    lo = points.min(axis=0) - margin
    hi = points.max(axis=0) + margin
    return tuple(float(v) for v in lo) + tuple(float(v) for v in hi)


def _resolve_box(points: np.ndarray, radii: Any, box: Any) -> tuple[float, float, float, float]:
    if box is None:
        if radii is None:
            raise ValueError("box: give the box or the radii (the default box needs them)")
        return default_box(points, radii)
    b = tuple(float(v) for v in np.asarray(box, dtype=float).ravel())
    dim = points.shape[1]
    if len(b) != 2 * dim or not all(b[a] < b[dim + a] for a in range(dim)):
        corners = "xmin, ymin, xmax, ymax" if dim == 2 else "xmin, ymin, zmin, xmax, ymax, zmax"
        raise ValueError(f"box: must be ({corners}) with min < max (got {box})")
    lo, hi = np.array(b[:dim]), np.array(b[dim:])
    outside = int(np.count_nonzero(~((points > lo) & (points < hi)).all(axis=1)))
    if outside:
        # A centre on a side would coincide with its own mirror image.
        raise ValueError(
            f"box: every centre must lie strictly inside (got {outside} outside or on a side)"
        )
    return b  # type: ignore[return-value]


def _with_mirrors(points: np.ndarray, box: tuple[float, ...]) -> np.ndarray:
    """(5 n, 2): the points, then their mirror images across x = xmin, xmax, y = ymin, ymax
    (3D: (7 n, 3), then across z = zmin, zmax).

    Row ``k`` of the result is a real particle when ``k < n``.
    """
    dim = points.shape[1]
    parts = [points]
    for axis in range(dim):
        for side in (box[axis], box[dim + axis]):
            image = points.copy()
            image[:, axis] = 2 * side - points[:, axis]
            parts.append(image)
    return np.concatenate(parts)


def _ridge_areas(vertices: np.ndarray, ridges: list, ridge_points: np.ndarray,
                 points: np.ndarray) -> np.ndarray:
    """The areas of 3D Voronoi ridges (convex planar polygons): the vertices ordered by
    angle about their centroid in the plane normal to the two points' line, then a fan."""
    areas = np.zeros(len(ridges))
    for k, ridge in enumerate(ridges):
        poly = vertices[np.asarray(ridge)]
        if len(poly) < 3:
            continue
        normal = points[ridge_points[k, 1]] - points[ridge_points[k, 0]]
        normal = normal / np.linalg.norm(normal)
        centre = poly.mean(axis=0)
        u = poly[0] - centre
        u = u - (u @ normal) * normal
        if not np.linalg.norm(u) > 0:
            continue
        u /= np.linalg.norm(u)
        w = np.cross(normal, u)
        rel = poly - centre
        order = np.argsort(np.arctan2(rel @ w, rel @ u))
        ring = rel[order]
        # counter-clockwise about the normal (w = normal x u): every term is >= 0
        areas[k] = 0.5 * float((np.cross(ring, np.roll(ring, -1, axis=0)) @ normal).sum())
    return areas


def _unique_edges(simplices: np.ndarray) -> np.ndarray:
    """Sorted unique edges ``(i < j)`` of triangles ``(m, 3)`` or tetrahedra ``(m, 4)``."""
    if len(simplices) == 0:
        return np.empty((0, 2), dtype=np.int64)
    corners = simplices.shape[1]
    which = [[a, b] for a in range(corners) for b in range(a + 1, corners)]
    edges = simplices[:, which].reshape(-1, 2).astype(np.int64)
    edges.sort(axis=1)
    return np.unique(edges, axis=0)


def _pair_keys(pairs: np.ndarray, n: int) -> np.ndarray:
    """One int64 per pair (i < j): ``i n + j``, sorted like the pairs."""
    return pairs[:, 0] * np.int64(n) + pairs[:, 1]


def pair_normals(centres: Any, pairs: Any) -> np.ndarray:
    """(n_pairs, 2) unit vectors from ``centres[i]`` to ``centres[j]`` for each pair (i, j)."""
    points = _as_centres(centres)
    p = _as_pairs(pairs, len(points))
    branch = points[p[:, 1]] - points[p[:, 0]]
    return branch / np.linalg.norm(branch, axis=1, keepdims=True)


# --- 1. Delaunay pairs ----------------------------------------------------------------------


def delaunay_pairs(centres: Any) -> np.ndarray:
    """Unique edges of the Delaunay triangulation of the centres (``scipy.spatial.Delaunay``).

    Parameters
    ----------
    centres : (n, 2) particle centres [d], distinct.

    Returns
    -------
    (n_pairs, 2) int64, ``i < j`` per row, rows sorted. Cocircular points (a square
    lattice) get one of the valid triangulations (Qhull's ``Qt``). Fewer than three
    points, or collinear points, give the chain of neighbours along the line.
    """
    points = _as_centres(centres)
    n = len(points)
    if len(np.unique(points, axis=0)) != n:
        raise ValueError("centres: two particles share a centre")
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    try:
        simplices = Delaunay(points).simplices
    except QhullError:
        # Qhull refuses flat input; every point then lies on one line.
        spread = points - points.mean(axis=0)
        if np.linalg.matrix_rank(spread, tol=1e-12 * np.abs(spread).max()) > 1:
            raise
        _, _, vt = np.linalg.svd(spread)
        order = np.argsort(spread @ vt[0])
        chain = np.sort(np.column_stack([order[:-1], order[1:]]), axis=1).astype(np.int64)
        return np.unique(chain, axis=0)
    return _unique_edges(simplices)


# --- 2. hull slivers ------------------------------------------------------------------------


@dataclass(frozen=True)
class DroppedPairs:
    """What a hull-sliver rule removed.

    Attributes
    ----------
    rule : ``"mirror"``, ``"length"`` or ``"none"``.
    pairs : (n_dropped, 2) int64, the removed pairs.
    """

    rule: str
    pairs: np.ndarray

    @property
    def count(self) -> int:
        """Number of removed pairs."""
        return len(self.pairs)


def drop_hull_slivers(
    centres: Any,
    pairs: Any,
    radii: Any = None,
    box: Any = None,
    rule: str = "mirror",
    max_bond_length_factor: float = 2.5,
) -> tuple[np.ndarray, DroppedPairs]:
    """Remove the long edges a plain triangulation adds along the free surface
    (docs/model.md section 6).

    Rules
    -----
    ``"mirror"`` (default): triangulate the centres together with their mirror images
        across the four sides of ``box``; keep the given pairs that are also real-real
        edges of that triangulation. A pair survives when some circle through both
        centres is empty of the other particles and of every mirror image, which
        is (in general position) when its Voronoi edge clipped to the box is not
        empty. Needs ``box`` or ``radii`` (default box: :func:`default_box`).
    ``"length"``: drop pairs with ``|x_j - x_i| > max_bond_length_factor (r_i + r_j)``;
        needs ``radii``.
    ``"none"``: keep everything.

    Parameters
    ----------
    centres : (n, 2) [d]. pairs : (n_pairs, 2) int, ``i < j``, sorted (as from
    :func:`delaunay_pairs`). radii : (n,) [d]. box : ``(xmin, ymin, xmax, ymax)`` [d],
    every centre strictly inside.

    Returns
    -------
    kept : (n_kept, 2) int64, in the input order; dropped : :class:`DroppedPairs`.
    """
    points = _as_centres(centres)
    n = len(points)
    p = _as_pairs(pairs, n)
    if rule == "none":
        keep = np.ones(len(p), dtype=bool)
    elif rule == "length":
        if radii is None:
            raise ValueError("radii: the length rule needs the particle radii")
        if not max_bond_length_factor > 0:
            raise ValueError(
                f"max_bond_length_factor: must be > 0 (got {max_bond_length_factor!r})"
            )
        r = _as_radii(radii, n)
        length = np.linalg.norm(points[p[:, 1]] - points[p[:, 0]], axis=1)
        keep = length <= max_bond_length_factor * (r[p[:, 0]] + r[p[:, 1]])
    elif rule == "mirror":
        b = _resolve_box(points, radii, box)
        mirrored = _unique_edges(Delaunay(_with_mirrors(points, b)).simplices)
        real = mirrored[(mirrored < n).all(axis=1)]
        keep = np.isin(_pair_keys(p, n), _pair_keys(real, n))
    else:
        raise ValueError(f"rule: must be one of {', '.join(SLIVER_RULES)} (got {rule!r})")
    return p[keep], DroppedPairs(rule=rule, pairs=p[~keep])


# --- 3. sections ----------------------------------------------------------------------------


def voronoi_sections(centres: Any, pairs: Any, box: Any = None, radii: Any = None) -> np.ndarray:
    """Length of each pair's dual Voronoi edge, clipped to the box [d] (3D: the area of its
    dual Voronoi facet [d^2]).

    Computed as the ridges of ``scipy.spatial.Voronoi`` of the centres plus their
    mirror images across the four sides of the box: a point of the box is nearer
    to any real centre than to that centre's mirror image, and a point outside is
    nearer to the mirror across the side it lies beyond. So every real cell is the
    real Voronoi cell clipped to the box, and the ridge between two real centres is
    their clipped dual edge, exactly.

    Parameters
    ----------
    centres : (n, 2) particle centres [d].
    pairs : (n_pairs, 2) int, ``i < j``.
    box : ``(xmin, ymin, xmax, ymax)`` [d], every centre strictly inside; default
        :func:`default_box` (then ``radii`` is needed).
    radii : (n,) [d], only for the default box.

    Returns
    -------
    (n_pairs,) float, ``>= 0``. ``0`` marks a pair whose clipped dual is empty (not
    a Voronoi neighbour inside the box: a hull sliver, or a diagonal of cocircular
    points); :func:`build_network` drops and counts those.
    """
    points = _as_centres(centres)
    n = len(points)
    p = _as_pairs(pairs, n)
    b = _resolve_box(points, radii, box)
    sections = np.zeros(len(p))
    if len(p) == 0:
        return sections
    mirrored = _with_mirrors(points, b)
    diagram = Voronoi(mirrored)
    ridge_points = np.sort(diagram.ridge_points.astype(np.int64), axis=1)
    real = (ridge_points < n).all(axis=1)
    ridge_points = ridge_points[real]
    if points.shape[1] == 3:   # a ridge is a polygon: its area
        ridges = [diagram.ridge_vertices[k] for k in np.flatnonzero(real)]
        if any(min(r) < 0 for r in ridges):
            raise RuntimeError("voronoi_sections: an unbounded ridge between two real particles")
        ridge_length = _ridge_areas(diagram.vertices, ridges, ridge_points, mirrored)
    else:
        ridge_vertices = np.asarray(diagram.ridge_vertices, dtype=np.int64).reshape(-1, 2)
        ridge_vertices = ridge_vertices[real]
        if (ridge_vertices < 0).any():
            raise RuntimeError("voronoi_sections: an unbounded ridge between two real particles")
        a, c = diagram.vertices[ridge_vertices[:, 0]], diagram.vertices[ridge_vertices[:, 1]]
        ridge_length = np.linalg.norm(c - a, axis=1)
    ridge_keys = _pair_keys(ridge_points, n)
    order = np.argsort(ridge_keys)
    ridge_keys, ridge_length = ridge_keys[order], ridge_length[order]
    keys = _pair_keys(p, n)
    where = np.searchsorted(ridge_keys, keys)
    found = where < len(ridge_keys)
    found[found] = ridge_keys[where[found]] == keys[found]
    sections[found] = ridge_length[where[found]]
    return sections


def radius_sections(R: Any, n_pts: int, dimension: int = 2) -> np.ndarray:
    """``section: radius`` (docs/model.md section 5.2): ``S = 2 R / n_pts`` per interaction [d]
    (3D, section 11: ``pi R^2 / n_pts`` [d^2]).

    Parameters
    ----------
    R : (n_pairs,) cohesion-point radius of each pair [d].
    n_pts : cohesive interactions per pair (2 in 2D, 3 in 3D).
    """
    R = np.asarray(R, dtype=float)
    return (math.pi * R ** 2 if dimension == 3 else 2.0 * R) / n_pts


def diameter_sections(r_min: Any, n_pts: int, dimension: int = 2) -> np.ndarray:
    """``section: diameter``: ``S = 2 r_min / n_pts`` per interaction [d], the smaller
    grain's equivalent diameter shared by its ``n_pts`` cohesion points.

    Independent of ``l0`` (the paper's phi effect, "decreasing l0 will increase the
    cohesive interaction stiffnesses") and of ``R`` (the paper's ``R/r = 0`` keeps its
    paste, "no resistance to rotation"); equal to ``radius`` at ``R/r = 1``.

    Parameters
    ----------
    r_min : (n_pairs,) the smaller equivalent radius of each pair [d].
    n_pts : cohesive interactions per pair (2 in 2D, 3 in 3D).
    dimension : 3: the area ``pi r_min^2 / n_pts`` [d^2] (docs/model.md section 11).
    """
    r_min = np.asarray(r_min, dtype=float)
    return (math.pi * r_min ** 2 if dimension == 3 else 2.0 * r_min) / n_pts


# --- 4. reduced coordination ----------------------------------------------------------------


def _mean_coordination(n_pairs: int, n_particles: int) -> float:
    return 2.0 * n_pairs / n_particles


def reduce_to_coordination(
    pairs: Any, n_particles: int, z_target: float, seed: int | np.random.Generator = 0
) -> np.ndarray:
    """Remove pairs uniformly at random until ``z = 2 n_pairs / N`` reaches ``z_target``.

    The kept count is ``round(z_target N / 2)``, so the reached ``z`` is within
    ``1 / N`` of the target. The kept pairs are a uniformly random subset of that
    size (the same law as removing one uniformly random pair at a time), drawn
    with ``numpy.random.default_rng(seed)``, and keep their input order.

    Parameters
    ----------
    pairs : (n_pairs, 2) int. n_particles : ``N``, the particle count (all
    particles, bonded or not). z_target : in ``[0, z of pairs]``. seed : int or Generator.

    Returns
    -------
    (n_kept, 2) int64.

    Raises
    ------
    ValueError : ``z: must be between 0 and <z of the full network> (got <value>)``.
    """
    if n_particles < 1:
        raise ValueError(f"n_particles: must be >= 1 (got {n_particles})")
    p = _as_pairs(pairs, n_particles)
    z_full = _mean_coordination(len(p), n_particles)
    value = z_target if isinstance(z_target, int) else float(z_target)
    if not (math.isfinite(value) and 0 <= value <= z_full * (1 + 1e-12)):
        # Printed rounded down, so that the bound itself is accepted.
        bound = f"{math.floor(z_full * 1e4) / 1e4:g}"
        raise ValueError(f"z: must be between 0 and {bound} (got {value!r})")
    n_keep = min(len(p), int(round(value * n_particles / 2.0)))
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    keep = np.sort(rng.choice(len(p), size=n_keep, replace=False))
    return p[keep]


def bulk_particles(
    centres: Any, radii: Any, box: Any = None, margin: float = BULK_MARGIN
) -> np.ndarray:
    """(n,) bool: particles whose centre is farther than ``margin`` mean diameters
    (``2 mean(r)``) from every side of ``box`` (default :func:`default_box`)."""
    points = _as_centres(centres)
    r = _as_radii(radii, len(points))
    b = _resolve_box(points, r, box)
    dim = points.shape[1]
    to_side = np.minimum.reduce(
        [d for a in range(dim) for d in (points[:, a] - b[a], b[dim + a] - points[:, a])]
    )
    return to_side > margin * 2.0 * r.mean()


def coordination(
    pairs: Any,
    n_particles: int,
    bulk_mask: Any = None,
    *,
    centres: Any = None,
    radii: Any = None,
    box: Any = None,
) -> tuple[float, float]:
    """Mean coordination ``z = 2 n_pairs / N`` over all particles and over the bulk.

    Parameters
    ----------
    pairs : (n_pairs, 2) int. n_particles : ``N``.
    bulk_mask : (N,) bool, the bulk particles. Default :func:`bulk_particles` of
        ``centres``, ``radii`` and ``box`` (keywords), which are then required.

    Returns
    -------
    ``(z, z_bulk)``: ``z_bulk`` is the mean number of pairs per bulk particle (pairs
    to non-bulk particles included); ``nan`` when there is no bulk particle.
    """
    if n_particles < 1:
        raise ValueError(f"n_particles: must be >= 1 (got {n_particles})")
    p = _as_pairs(pairs, n_particles)
    if bulk_mask is None:
        if centres is None or radii is None:
            raise ValueError("bulk_mask: give the mask, or centres and radii to derive it")
        bulk_mask = bulk_particles(centres, radii, box)
    bulk = np.asarray(bulk_mask, dtype=bool)
    if bulk.shape != (n_particles,):
        raise ValueError(f"bulk_mask: must have shape ({n_particles},) (got shape {bulk.shape})")
    degree = np.bincount(p.ravel(), minlength=n_particles)
    z_bulk = float(degree[bulk].mean()) if bulk.any() else math.nan
    return _mean_coordination(len(p), n_particles), z_bulk


# --- 5. the whole network -------------------------------------------------------------------


@dataclass(frozen=True)
class Network:
    """A cohesive network ready to bond.

    Attributes
    ----------
    pairs : (n_pairs, 2) int64, bonded particle pairs ``(i, j)``, ``i < j``.
    section : (n_pairs,) float, paste section ``S`` of each of the pair's ``n_pts``
        interactions [d] (2D: a length; stiffness per unit thickness ``kn = E S / l0``).
    R : (n_pairs,) float, radius of the pair's cohesion points,
        ``R = R_over_r min(r_i, r_j)`` [d].
    stats : how the network was built: ``n_particles``, ``n_delaunay``,
        ``sliver_rule``, ``max_bond_length_factor``, ``n_dropped_slivers``,
        ``n_zero_section`` (pairs dropped for an empty clipped Voronoi dual),
        ``n_full`` and ``z_full`` (before reduction), ``z_target``,
        ``n_after_reduction``, ``z``, ``z_bulk``, ``n_bulk``, ``section``,
        ``n_pts``, ``R_over_r``, ``seed``, ``box``.
    edge : (n_pairs,) float, a tessellation's shared edge of each pair over ``n_pts``
        (the section ``edge`` takes) [d], whatever the section rule; ``None`` without
        an adjacency.
    """

    pairs: np.ndarray
    section: np.ndarray
    R: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)
    edge: np.ndarray | None = None

    @property
    def n_pairs(self) -> int:
        """Number of bonded pairs."""
        return len(self.pairs)


def build_network(
    centres: Any,
    radii: Any,
    box: Any = None,
    section: str = "voronoi",
    z: float | None = None,
    R_over_r: float = 1.0,
    n_pts: int = 2,
    seed: int = 0,
    rule: str = "mirror",
    max_bond_length_factor: float = 2.5,
    bulk_mask: Any = None,
    adjacency: Any = None,
) -> Network:
    """The cohesive network of a packed sample (docs/model.md sections 5.2 and 6).

    Delaunay pairs of the centres, minus hull slivers (``rule``), minus pairs with an
    empty clipped Voronoi dual when ``section="voronoi"`` (they would carry no
    paste), then reduced at random to mean coordination ``z`` (``None``: the full
    network). Sections are those of the full tessellation: removing a pair does
    not widen its neighbours' paste.

    With ``adjacency = (pairs, edge)`` (a voronoi rock: its cells' neighbours, ``i < j``
    and sorted, and their shared edges' lengths [d]) those pairs replace the Delaunay
    ones and no sliver rule applies (``sliver_rule`` is recorded as ``tessellation``);
    pairs whose edge is empty (shorter than :data:`ZERO_SECTION` of a mean diameter: a
    round-off remnant of four cells meeting at a point) are dropped and counted as
    ``n_zero_section``, whatever the section rule, so every rule bonds the same pairs.
    ``section="edge"`` (only with ``adjacency``) takes ``S = edge / n_pts``.

    Parameters
    ----------
    centres : (N, 2) particle centres [d].
    radii : (N,) equivalent radii [d].
    box : ``(xmin, ymin, xmax, ymax)`` [d], the sample's bounding box, every centre
        strictly inside; default :func:`default_box`.
    In 3D (centres ``(N, 3)``, box ``(xmin, ymin, zmin, xmax, ymax, zmax)``) the same
    steps on the Delaunay tetrahedralisation, with the mirrors across the six faces, the
    sections areas (the Voronoi facet's over 3, ``pi min(r_i, r_j)^2 / 3``, ``pi R^2 /
    3``) and three interactions a pair (docs/model.md section 11).

    section : ``"diameter"`` (``S = 2 min(r_i, r_j) / n_pts``), ``"voronoi"`` (``S`` =
        clipped Voronoi edge length / ``n_pts``), ``"radius"`` (``S = 2 R / n_pts``) or
        ``"edge"`` (``S`` = the tessellation's shared edge / ``n_pts``, with ``adjacency``).
    z : target mean coordination ``2 n_pairs / N``, or ``None``.
    R_over_r : cohesion-point radius over the smaller particle radius [-], ``>= 0``.
    n_pts : cohesive interactions per pair (1 or 2 in 2D; 3D pairs have 3, whatever given).
    (Both checked as :data:`cdem.engine.laws.cohesion.COHESION_PARAMETERS` declares.)
    seed : seed of the random reduction.
    rule, max_bond_length_factor : hull-sliver rule, see :func:`drop_hull_slivers`.
    bulk_mask : (N,) bool for ``z_bulk``; default :func:`bulk_particles`.

    Raises
    ------
    ValueError : a bad option, or ``z`` outside ``[0, z of the filtered network]``.
    """
    points = _as_centres(centres)
    n = len(points)
    r = _as_radii(radii, n)
    if section not in SECTION_RULES:
        raise ValueError(f"section: must be one of {', '.join(SECTION_RULES)} (got {section!r})")
    if rule not in SLIVER_RULES:
        raise ValueError(f"rule: must be one of {', '.join(SLIVER_RULES)} (got {rule!r})")
    R_over_r = COHESION_PARAMETERS["R_over_r"].check("R_over_r", R_over_r)
    dim = points.shape[1]
    if dim == 3:   # three interactions a pair (docs/model.md section 11)
        if adjacency is not None or section == "edge":
            raise ValueError("section: edge and adjacency are 2D's (voronoi rocks)")
        n_pts = N_PTS3
    else:
        n_pts = COHESION_PARAMETERS["n_pts"].check("n_pts", n_pts)
    if section == "radius" and R_over_r == 0:
        raise ValueError("R_over_r: section radius needs R_over_r > 0, S = 2 R / n_pts (got 0)")
    b = _resolve_box(points, r, box)

    n_zero = 0
    if adjacency is not None:
        all_pairs = _as_pairs(adjacency[0], n)
        length = np.asarray(adjacency[1], dtype=float).reshape(-1)
        if len(length) != len(all_pairs):
            raise ValueError(f"adjacency: {len(all_pairs)} pairs and {len(length)} edges")
        if section == "voronoi":
            raise ValueError("section: voronoi is a deposited sample's; a tessellation's "
                             "is edge (got 'voronoi')")
        rule, dropped = "tessellation", DroppedPairs(rule="tessellation",
                                                     pairs=np.empty((0, 2), np.int64))
        nonzero = length > ZERO_SECTION * 2.0 * r.mean()
        n_zero = int((~nonzero).sum())
        pairs, length = all_pairs[nonzero], length[nonzero]
    else:
        if section == "edge":
            raise ValueError("section: edge needs a tessellation's adjacency (a voronoi rock)")
        all_pairs = delaunay_pairs(points)
        pairs, dropped = drop_hull_slivers(points, all_pairs, r, b, rule,
                                           max_bond_length_factor)
    if section == "voronoi":
        length = voronoi_sections(points, pairs, b)
        nonzero = length > ZERO_SECTION * (2.0 * r.mean()) ** (dim - 1)
        n_zero = int((~nonzero).sum())
        pairs, length = pairs[nonzero], length[nonzero]
    n_full = len(pairs)
    z_full = _mean_coordination(n_full, n)
    if z is not None:
        reduced = reduce_to_coordination(pairs, n, z, seed)
        kept = np.isin(_pair_keys(pairs, n), _pair_keys(reduced, n))
        pairs = pairs[kept]
        if section == "voronoi" or adjacency is not None:
            length = length[kept]

    r_min = np.minimum(r[pairs[:, 0]], r[pairs[:, 1]])
    R = R_over_r * r_min
    if section in ("voronoi", "edge"):
        S = length / n_pts
    elif section == "diameter":
        S = diameter_sections(r_min, n_pts, dim)
    else:
        S = radius_sections(R, n_pts, dim)
    if bulk_mask is None:
        bulk_mask = bulk_particles(points, r, b)
    z_all, z_bulk = coordination(pairs, n, bulk_mask)
    stats = {
        "n_particles": n,
        "n_delaunay": len(all_pairs),
        "sliver_rule": rule,
        "max_bond_length_factor": float(max_bond_length_factor),
        "n_dropped_slivers": dropped.count,
        "n_zero_section": n_zero,
        "n_full": n_full,
        "z_full": z_full,
        "z_target": None if z is None else float(z),
        "n_after_reduction": len(pairs),
        "z": z_all,
        "z_bulk": z_bulk,
        "n_bulk": int(np.count_nonzero(bulk_mask)),
        "section": section,
        "n_pts": int(n_pts),
        "R_over_r": float(R_over_r),
        "seed": seed,
        "box": b,
    }
    edge = length / n_pts if adjacency is not None else None
    return Network(pairs=pairs, section=S, R=R, stats=stats, edge=edge)


def bond_delaunay(scene, cohesion=None, *, bodies=None, section="voronoi", z=None, seed=0,
                  box=None, rule="mirror", max_bond_length_factor=2.5, replace=False):
    """Bond the Delaunay neighbours among ``bodies`` of ``scene`` (default: every body
    with a free degree of freedom) with the constants ``cohesion`` (a
    :class:`cdem.engine.laws.cohesion.CohesionParams`; default its defaults).

    The network is :func:`build_network`'s: Delaunay pairs of the centres, hull slivers
    dropped (``rule``), sections from the clipped Voronoi edges (``section="voronoi"``,
    per interaction the edge length / ``n_pts``), ``2 min(r_i, r_j) / n_pts``
    (``"diameter"``) or ``2 R / n_pts`` (``"radius"``), randomly reduced to mean
    coordination ``z`` (seeded; ``None`` = full network). Returns the network's
    statistics (counts, ``z``, ``z_bulk``, rules). A pair of the network bonded already
    raises ``ValueError`` unless ``replace=True`` (see ``Scene.bond``).
    """
    cohesion = CohesionParams() if cohesion is None else cohesion
    if bodies is None:
        driven = np.asarray(scene.driven)
        bodies = np.flatnonzero(~(driven.all(axis=1) if driven.ndim == 2 else driven))
    bodies = np.asarray(bodies, dtype=np.int64).reshape(-1)
    if len(bodies) and (bodies.min() < 0 or bodies.max() >= scene.n_bodies):
        raise ValueError(f"bodies: body indices must be in [0, {scene.n_bodies}) "
                         f"(got {bodies.min()} to {bodies.max()})")
    pos = scene.positions
    radii = np.array([scene.equivalent_radius(int(b)) for b in bodies])
    net = build_network(pos[bodies], radii, box=box, section=section, z=z,
                        R_over_r=cohesion.R_over_r, n_pts=cohesion.n_pts, seed=seed,
                        rule=rule, max_bond_length_factor=max_bond_length_factor)
    scene.bond_pairs(bodies[net.pairs], cohesion,
                     section=None if section == "radius" else net.section, replace=replace)
    return net.stats


# --- fabric ---------------------------------------------------------------------------------


def _unit(normals: Any) -> np.ndarray:
    v = np.asarray(normals, dtype=float).reshape(-1, 2)
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    if len(v) == 0 or not (norm > 0).all():
        raise ValueError("normals: need at least one nonzero vector, and no zero vector")
    return v / norm


def fabric_anisotropy(normals: Any) -> float:
    """Deviatoric anisotropy of the second-order fabric tensor ``F = <n n>``.

    ``a = 2 (F1 - F2) / (F1 + F2)`` with ``F1 >= F2`` the eigenvalues of ``F``
    (Rothenburg and Bathurst 1989: the density of normals at angle ``theta`` is then
    ``(1 + a cos 2 (theta - theta_a)) / (2 pi)`` to second order). ``F1 + F2 = 1`` for
    unit vectors, so ``a = 2 (F1 - F2)``: 0 for an isotropic set, 2 when all normals
    are parallel (or antiparallel). Vectors are normalised first; ``n`` and ``-n``
    count the same.

    Parameters
    ----------
    normals : (n, 2) directions (pair branch vectors or contact normals).
    """
    n = _unit(normals)
    fabric = n.T @ n / len(n)
    f2, f1 = np.linalg.eigvalsh(fabric)
    return float(2.0 * (f1 - f2) / (f1 + f2))


def orientation_histogram(normals: Any, bins: int = 36) -> tuple[np.ndarray, np.ndarray]:
    """Histogram of normal orientations ``theta = atan2(n_y, n_x)`` folded into [0, pi).

    Parameters
    ----------
    normals : (n, 2) directions; ``n`` and ``-n`` fall in the same bin.
    bins : number of equal bins over [0, pi).

    Returns
    -------
    counts : (bins,) int. edges : (bins + 1,) bin edges [rad].
    """
    n = _unit(normals)
    theta = np.mod(np.arctan2(n[:, 1], n[:, 0]), np.pi)
    theta[theta >= np.pi] = 0.0  # mod can round up to pi
    counts, edges = np.histogram(theta, bins=bins, range=(0.0, np.pi))
    return counts, edges
