"""Flat arrays of the simulation state and the shape helpers that fill them.

Bodies (``n`` of them), body order = insertion order:

- ``pos[n, 2]`` centroid (length), ``ang[n]`` rotation (rad), ``vel[n, 3]``
  (vx, vy, omega);
- ``invm[n, 3]`` inverse mass and inverse polar inertia per degree of freedom,
  0 where the motion is prescribed; ``fext[n, 3]`` external force and torque
  (gravity times mass + applied load) on the free degrees of freedom;
- ``radius[n]`` disc radius, or a polygon's circumradius (bounding circle);
  ``kind[n]`` 0 disc / 1 polygon; ``vstart[n]``, ``vcount[n]`` rows of the
  polygon in the vertex arrays; ``material[n]``; ``is_large[n]`` kept out of
  the cell grid; ``is_fixed[n]`` no free degree of freedom;
  ``reaction[n, 3]`` force and torque from contacts in the last step.

Polygon vertices ``verts[m, 2]`` and outward edge normals ``normals[m, 2]`` are in
the body frame (centroid at the origin, counter-clockwise); ``wverts`` and
``wnormals`` hold them in the world frame at the predicted configuration.

Cohesive interactions (``nb``): ``bb[nb, 2]`` bodies, ``bf[nb, :]`` rows of
:mod:`cdem.kernels.cohesion`, ``b_state[nb]`` alive / broken mode,
``b_event[nb, 3]`` breakage step and position, ``adj_start[n + 1]`` and
``adj[2 nb]`` each body's interactions (``2 k + side``), ``fcoh[n, 3]`` the
gathered cohesive force and torque, ``damp[n, 3]`` each body's own dashpot
coefficient, ``invm_eff[n, 3]`` the step's effective inverse mass (the same
array as ``invm`` unless damping is implicit), ``bpk[n, 8]`` the bodies packed
for the cohesion pass (kept: the last evaluation's input), ``bout[nb, :]`` the
interactions' last state (filled on demand) and ``acc[COHESION_PARTS, n, 3]`` the
per-part force accumulators (:mod:`cdem.kernels.cohesion`).

The tuples built here are what the kernels unpack; their order is fixed by
:data:`BODY_FIELDS`, :data:`SHAPE_FIELDS`, :data:`PAIR_FIELDS`, :data:`CONTACT_FIELDS`,
:data:`BOND_FIELDS`.
"""

from __future__ import annotations

import numpy as np

from cdem.kernels.cohesion import COHESION_PARTS, N_BOND_FIELDS, N_BOND_OUT, mirror_units
from cdem.kernels.contact import GS_BLOCK, N_CONTACT_FIELDS

BODY_FIELDS = ("pos", "ang", "vel", "invm", "fext", "radius", "kind", "vstart", "vcount",
               "material", "is_large", "is_fixed", "reaction")
SHAPE_FIELDS = ("verts", "normals", "wverts", "wnormals")
PAIR_FIELDS = ("pairs", "pair_ref", "pair_npts", "pair_feat", "pair_r", "ref_pos", "ref_ang",
               "pair_skip", "odometer", "prev_m", "watch", "watch_gap")
# Fields of PAIR_FIELDS indexed per pair (the others are per body; the watch list
# is rebuilt every step).
PER_PAIR_FIELDS = (0, 1, 2, 3, 4, 7, 10, 11)
CONTACT_FIELDS = ("cf", "cb", "c_pair", "c_slot", "c_feat", "c_order")
BOND_FIELDS = ("bb", "bf", "b_state", "b_event", "adj_start", "adj", "fcoh", "damp", "invm_eff",
               "bpk", "bout", "acc")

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


# pair_skip columns: 0-2 the skip bound's (separation, travel, rotation); then the
# last full polygon-polygon call's (see empty_pairs).
FULL_MAX_SEP, FULL_MARGIN, FULL_TRAVEL, FULL_TURN, FULL_INCIDENT = range(3, 8)
N_SKIP_FIELDS = 8


def empty_pairs(capacity: int, n_bodies: int) -> tuple:
    """Verlet-list arrays for ``capacity`` candidate pairs (warm-start memory).

    ``pair_skip[p]`` = (separation, summed odometers of the two bodies: travel,
    rotation) when the narrow phase last found the pair apart (separation
    -inf: evaluate it); ``odometer[b]`` = total travel and rotation of body
    ``b`` at the predicted configurations; columns ``FULL_*`` of ``pair_skip``: what
    the last full polygon-polygon call left for the cached one (its largest
    separation, incident-edge margin, the summed odometers then, and its incident
    edge, -1: none, make a full call); ``prev_m[b]`` = its last predicted
    position and angle; ``watch[k]``, ``watch_gap[k]`` the step's watched pairs
    and the least gap their rows could have.
    """
    skip = np.zeros((capacity, N_SKIP_FIELDS))
    skip[:, 0] = -np.inf
    skip[:, FULL_INCIDENT] = -1.0
    return (np.zeros((capacity, 2), np.int64), np.full(capacity, -1, np.int64),
            np.zeros(capacity, np.int64), np.zeros((capacity, 2), np.int64),
            np.zeros((capacity, 2, 2)), np.zeros((n_bodies, 2)), np.zeros(n_bodies),
            skip, np.zeros((n_bodies, 2)), np.zeros((n_bodies, 3)),
            np.zeros(capacity, np.int64), np.zeros(capacity))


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
            np.zeros(capacity, np.int64), np.zeros(capacity // GS_BLOCK + 4, np.int64))


N_BOND_ARRAYS = 14


def bond_arrays(bodies_ij: np.ndarray, rows: np.ndarray, n_bodies: int, invm: np.ndarray,
                implicit_damping: bool, state=None, events=None, bout=None) -> tuple:
    """The cohesion tuple for interactions ``bodies_ij[nb, 2]`` with rows ``rows``
    (:data:`N_BOND_ARRAYS` arrays; the last two: the mirror units of the objective
    form's pass and their rows, ``cohesion.mirror_units``)."""
    nb = len(bodies_ij)
    bb = np.ascontiguousarray(bodies_ij, dtype=np.int64).reshape(nb, 2)
    bf = np.ascontiguousarray(rows, dtype=float).reshape(nb, N_BOND_FIELDS)
    b_state = np.zeros(nb, np.int64) if state is None else np.asarray(state, np.int64).copy()
    b_event = np.full((nb, 3), np.nan) if events is None else np.asarray(events, float).copy()
    # Each body's interactions as 2 k + side (side 1: the body is j).
    codes = np.concatenate((2 * np.arange(nb), 2 * np.arange(nb) + 1)).astype(np.int64)
    owners = np.concatenate((bb[:, 0], bb[:, 1]))
    order = np.argsort(owners, kind="stable")
    adj = codes[order]
    adj_start = np.zeros(n_bodies + 1, np.int64)
    np.add.at(adj_start, owners + 1, 1)
    adj_start = np.cumsum(adj_start)
    invm_eff = invm.copy() if implicit_damping else invm
    units, unit_rows = mirror_units(bb, bf)
    return (bb, bf, b_state, b_event, adj_start, adj, np.zeros((n_bodies, 3)),
            np.zeros((n_bodies, 3)), invm_eff, aligned_zeros((n_bodies, 8)),
            np.zeros((nb, N_BOND_OUT)) if bout is None else np.asarray(bout, float).copy(),
            np.zeros((COHESION_PARTS, n_bodies, 3)), units, unit_rows)
