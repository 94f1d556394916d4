"""Pair bookkeeping of the detection: the Verlet list's rebuild and warm-start carry,
the pair groups of the parallel Gauss-Seidel, the bodies' odometers, and the world
geometry at the predicted configuration.

The skip bound of a pair (:func:`skip_bound`): the narrow phase leaves a lower bound
``s`` on the gap of any point the pair can give; while ``s`` minus the most that gap
can have shrunk since (the two bodies' travel plus their rotation times the lever
``2 (R_i + R_j) + alert + 2 skin``, a bound on any vertex's distance from the other
body's centroid while the Verlet list holds) stays beyond the step's row limit, the
pair is not tested again.

Sleeping pairs: evaluating that bound for every pair at every step costs what the
pair list costs, though in a quasi-static run a grain moves 1e-6 d a step. The motion
clock ``C`` (``clock[CLOCK]``, advanced by :func:`advance_odometers`) adds at each step
the largest reach any grain's motion adds (travel plus rotation times ``LEVER``, the
largest lever of a grain pair): a grain pair's gap shrinks by at most ``2 dC``. A grain
pair skipped with bound ``b`` at clock ``C0`` sleeps until ``C`` reaches ``C0 + (b -
limit) / 2`` (:func:`fall_asleep`): until then its bound stays beyond the limit, so
the skip test would skip it at every step, and it is not visited. Its ``floor``, ``b +
2 C0``, bounds its watch gap from below (``floor - 2 C``), which lets the watch check
the sleeping pairs at once (``solve.settle_watch``). Pairs with a platen or another
large body do not sleep (their lever is the platen's size). The rows are those of the
loop without sleeping, bit for bit.
"""

import numpy as np
from numba import njit, prange

from cdem.engine.detect.broadphase import build_pairs
from cdem.engine.detect.narrowphase import NO_REFERENCE
from cdem.engine.layout import (
    CLOCK,
    CLOCK_LEVER,
    FULL_INCIDENT,
    FULL_MARGIN,
    FULL_MAX_SEP,
    FULL_TRAVEL,
    FULL_TURN,
    KIND_POLYGON,
    S_NEEDED,
    S_NPAIRS,
    S_PAIR1,
    S_PAIR2,
    S_REBUILDS,
    SKIP_SEP,
    SKIP_TRAVEL,
    SKIP_TURN,
    STATUS_OK,
    STATUS_PAIR_OVERFLOW,
)
from cdem.engine.twins import njit_twin


@njit(cache=True, inline="always")
def rotation_lever(radius, bi, bj, alert, skin):
    """The lever that turns the bodies' rotation into a bound on a gap's change."""
    return 2.0 * (radius[bi] + radius[bj]) + alert + 2.0 * skin


@njit(cache=True, inline="always")
def skip_bound(pair_skip, p, odometer, bi, bj, lever):
    """The least gap pair ``p`` can have now (the module docstring)."""
    return (pair_skip[p, SKIP_SEP]
            - (odometer[bi, 0] + odometer[bj, 0] - pair_skip[p, SKIP_TRAVEL])
            - lever * (odometer[bi, 1] + odometer[bj, 1] - pair_skip[p, SKIP_TURN]))


@njit(cache=True, inline="always")
def remember_separation(pair_skip, p, odometer, bi, bj, low):
    """Start pair ``p``'s skip bound from the separation ``low`` found now."""
    pair_skip[p, SKIP_SEP] = low
    pair_skip[p, SKIP_TRAVEL] = odometer[bi, 0] + odometer[bj, 0]
    pair_skip[p, SKIP_TURN] = odometer[bi, 1] + odometer[bj, 1]


@njit(cache=True, inline="always")
def remember_full(pair_skip, p, odometer, bi, bj, max_sep, margin, inc):
    """Keep what a full polygon-polygon call found for pair ``p`` (its largest
    separation, margin and incident edge, and the bodies' odometers), for the cached
    calls that follow (``narrowphase.polygon_polygon_cached``)."""
    pair_skip[p, FULL_MAX_SEP] = max_sep
    pair_skip[p, FULL_MARGIN] = margin
    pair_skip[p, FULL_TRAVEL] = odometer[bi, 0] + odometer[bj, 0]
    pair_skip[p, FULL_TURN] = odometer[bi, 1] + odometer[bj, 1]
    pair_skip[p, FULL_INCIDENT] = inc


@njit(cache=True, inline="always")
def forget_separation(pair_skip, p):
    """Pair ``p`` is tested, by a full call, at the next step."""
    pair_skip[p, SKIP_SEP] = -np.inf
    pair_skip[p, FULL_INCIDENT] = -1.0


# A sleeping pair wakes this much [d] before its bound could reach the limit (more
# than the rounding of the odometer sums, 1e-16 of their size).
SLEEP_MARGIN = 1e-12


@njit(cache=True, inline="always")
def fall_asleep(pairs_state, p, bound, limit, watched):
    """Pair ``p``, skipped with ``bound`` beyond ``limit`` at the current clock, sleeps
    (the module docstring); ``watched``: it can be on the watch list (its floor is
    then kept, else none)."""
    clock = pairs_state.clock[CLOCK]
    pairs_state.wake[p] = clock + 0.5 * (bound - limit) - SLEEP_MARGIN
    pairs_state.floor[p] = bound + 2.0 * clock if watched else np.inf


@njit(cache=True, inline="always")
def wake_up(pairs_state, p):
    """Pair ``p`` is awake: visited at every step until it falls asleep again."""
    pairs_state.wake[p] = -np.inf
    pairs_state.floor[p] = np.inf


@njit(cache=True)
def carry_pairs(old_pairs, n_old, old_ref, old_npts, old_feat, old_r,
                pairs, n_new, n_bodies, pair_ref, pair_npts, pair_feat, pair_r):
    """Copy the warm-start data of pairs that survive a rebuild (both lists sorted)."""
    q = 0
    for p in range(n_new):
        key = pairs[p, 0] * n_bodies + pairs[p, 1]
        while q < n_old and old_pairs[q, 0] * n_bodies + old_pairs[q, 1] < key:
            q += 1
        if q < n_old and old_pairs[q, 0] * n_bodies + old_pairs[q, 1] == key:
            pair_ref[p] = old_ref[q]
            pair_npts[p] = old_npts[q]
            for s in range(2):
                pair_feat[p, s] = old_feat[q, s]
                pair_r[p, s, 0] = old_r[q, s, 0]
                pair_r[p, s, 1] = old_r[q, s, 1]
        else:
            pair_ref[p] = NO_REFERENCE
            pair_npts[p] = 0


@njit(cache=True)
def group_pairs(pos_m, invm, pairs, n_pairs, pair_ref, pair_npts, pair_feat, pair_r, istate):
    """Order the pairs in three groups for a parallel Gauss-Seidel; returns nothing,
    sets ``istate[S_PAIR1]``, ``istate[S_PAIR2]``.

    The moving bodies (some inverse mass) are split in two halves at the median of
    their coordinate along the wider extent; the bodies without (walls, platens)
    belong to neither. The pairs within the first half come first, then those
    within the second, then the rest (across the split or with a body of neither):
    the rows of the first two groups touch disjoint sets of moving bodies. The
    order is stable, so each group keeps the (i, j) order of the list.
    """
    n = pos_m.shape[0]
    side = np.full(n, 2, np.int64)
    moving = np.empty(n, np.bool_)
    count = 0
    for b in range(n):
        moving[b] = invm[b, 0] > 0.0 or invm[b, 1] > 0.0 or invm[b, 2] > 0.0
        if moving[b]:
            count += 1
    if count > 0:
        xs = np.empty(count)
        ys = np.empty(count)
        c = 0
        for b in range(n):
            if moving[b]:
                xs[c] = pos_m[b, 0]
                ys[c] = pos_m[b, 1]
                c += 1
        axis = 0 if xs.max() - xs.min() >= ys.max() - ys.min() else 1
        split = np.median(xs if axis == 0 else ys)
        for b in range(n):
            if moving[b]:
                side[b] = 0 if pos_m[b, axis] < split else 1
    group = np.empty(n_pairs, np.int64)
    counts = np.zeros(3, np.int64)
    for p in range(n_pairs):
        si = side[pairs[p, 0]]
        g = si if si == side[pairs[p, 1]] else 2
        group[p] = g
        counts[g] += 1
    start = np.array([0, counts[0], counts[0] + counts[1]])
    dest = np.empty(n_pairs, np.int64)
    for p in range(n_pairs):
        dest[p] = start[group[p]]
        start[group[p]] += 1
    old_pairs = pairs[:n_pairs].copy()
    old_ref = pair_ref[:n_pairs].copy()
    old_npts = pair_npts[:n_pairs].copy()
    old_feat = pair_feat[:n_pairs].copy()
    old_r = pair_r[:n_pairs].copy()
    for p in range(n_pairs):
        d = dest[p]
        pairs[d, 0] = old_pairs[p, 0]
        pairs[d, 1] = old_pairs[p, 1]
        pair_ref[d] = old_ref[p]
        pair_npts[d] = old_npts[p]
        for q in range(2):
            pair_feat[d, q] = old_feat[p, q]
            pair_r[d, q, 0] = old_r[p, q, 0]
            pair_r[d, q, 1] = old_r[p, q, 1]
    istate[S_PAIR1] = counts[0]
    istate[S_PAIR2] = counts[0] + counts[1]


@njit(cache=True)
def rebuild_pairs(bodies, shapes, pairs_state, cutoff, istate, pos_m, ang_m):
    """A new Verlet list (pairs closer than ``cutoff``) at the predicted configuration,
    the surviving pairs' warm start carried over, in the groups of :func:`group_pairs`.
    Returns STATUS_OK, or STATUS_PAIR_OVERFLOW (with ``istate[S_NEEDED]``; the old list
    kept) when the pair arrays are too small."""
    pairs = pairs_state.pairs
    pair_ref = pairs_state.pair_ref
    pair_npts = pairs_state.pair_npts
    pair_feat = pairs_state.pair_feat
    pair_r = pairs_state.pair_r
    n = bodies.pos.shape[0]
    n_pairs = istate[S_NPAIRS]
    # The old list is in groups (group_pairs): back to (i, j) order for the carry.
    keep = np.argsort(pairs[: max(n_pairs, 0), 0] * n + pairs[: max(n_pairs, 0), 1])
    old_pairs = pairs[keep]
    old_ref = pair_ref[keep]
    old_npts = pair_npts[keep]
    old_feat = pair_feat[keep]
    old_r = pair_r[keep]
    got = build_pairs(pos_m, bodies.radius, bodies.is_large, bodies.is_fixed, bodies.kind,
                      bodies.vstart, bodies.vcount, shapes.wverts, shapes.wnormals, cutoff,
                      pairs)
    if got < 0:
        for m in range(keep.shape[0]):  # the failed build wrote over the list
            pairs[keep[m], 0] = old_pairs[m, 0]
            pairs[keep[m], 1] = old_pairs[m, 1]
        istate[S_NEEDED] = -got
        return STATUS_PAIR_OVERFLOW
    carry_pairs(old_pairs, old_pairs.shape[0], old_ref, old_npts, old_feat, old_r,
                pairs, got, n, pair_ref, pair_npts, pair_feat, pair_r)
    group_pairs(pos_m, bodies.invm, pairs, got, pair_ref, pair_npts, pair_feat, pair_r, istate)
    istate[S_NPAIRS] = got
    istate[S_REBUILDS] += 1
    ref_pos = pairs_state.ref_pos
    ref_ang = pairs_state.ref_ang
    for b in range(pos_m.shape[0]):  # loops, not array copies (no shape-error path to compile)
        ref_pos[b, 0] = pos_m[b, 0]
        ref_pos[b, 1] = pos_m[b, 1]
        ref_ang[b] = ang_m[b]
    pairs_state.pair_skip[:got, SKIP_SEP] = -np.inf
    pairs_state.pair_skip[:got, FULL_INCIDENT] = -1.0
    pairs_state.wake[:got] = -np.inf  # every pair of the new list is tested first
    pairs_state.floor[:got] = np.inf
    pairs_state.clock[CLOCK_LEVER] = grain_lever(bodies.radius, bodies.is_large, cutoff)
    return STATUS_OK


@njit(cache=True)
def grain_lever(radius, is_large, cutoff):
    """The largest rotation lever of a pair of grains (no large body): ``4 R_max +
    alert + 2 skin``, with ``cutoff = alert + skin``, at least :func:`rotation_lever`
    of any such pair."""
    r_max = 0.0
    for b in range(radius.shape[0]):
        if not is_large[b] and radius[b] > r_max:
            r_max = radius[b]
    return 4.0 * r_max + 2.0 * cutoff


@njit(cache=True)
def advance_odometers(pos_m, ang_m, odometer, prev_m, is_large, clock):
    """Add each body's travel and rotation since the last predicted configuration, and
    the largest reach of a grain's (not large) motion to the motion clock."""
    lever = clock[CLOCK_LEVER]
    reach = 0.0
    for b in range(pos_m.shape[0]):
        dx = pos_m[b, 0] - prev_m[b, 0]
        dy = pos_m[b, 1] - prev_m[b, 1]
        travel = np.sqrt(dx * dx + dy * dy)
        turn = abs(ang_m[b] - prev_m[b, 2])
        odometer[b, 0] += travel
        odometer[b, 1] += turn
        prev_m[b, 0] = pos_m[b, 0]
        prev_m[b, 1] = pos_m[b, 1]
        prev_m[b, 2] = ang_m[b]
        if not is_large[b]:
            reach = max(reach, travel + lever * turn)
    clock[CLOCK] += reach


@njit(cache=True)
def move_rows(contacts, src, dst, count):
    """Move rows ``src .. src + count`` down to ``dst`` (``dst <= src``)."""
    cf = contacts.cf
    cb = contacts.cb
    for r in range(count):
        a = src + r
        b = dst + r
        cf[b, :] = cf[a, :]
        cb[b, 0] = cb[a, 0]
        cb[b, 1] = cb[a, 1]
        contacts.c_pair[b] = contacts.c_pair[a]
        contacts.c_slot[b] = contacts.c_slot[a]
        contacts.c_feat[b] = contacts.c_feat[a]


@njit(cache=True, inline="always")
def world_body(b, pos_m, ang_m, vstart, vcount, verts, normals, wverts, wnormals):
    """Polygon ``b``'s world-frame vertices and edge normals at q_m."""
    c = np.cos(ang_m[b])
    s = np.sin(ang_m[b])
    for k in range(vstart[b], vstart[b] + vcount[b]):
        x = verts[k, 0]
        y = verts[k, 1]
        wverts[k, 0] = pos_m[b, 0] + c * x - s * y
        wverts[k, 1] = pos_m[b, 1] + s * x + c * y
        nx = normals[k, 0]
        ny = normals[k, 1]
        wnormals[k, 0] = c * nx - s * ny
        wnormals[k, 1] = s * nx + c * ny


@njit(cache=True)
def refresh_world(b, step, wstamp, vstart, vcount, verts, normals, wverts, wnormals, pos_m,
                  ang_m):
    """Polygon ``b``'s world geometry, stamped with this ``step``: the narrow phase asks
    for that of the polygons it tests whose stamp is older (a quasi-static run tests a
    few, and the others' geometry is not needed). Not inlined, and without the test: the
    caller passes its own arrays, and a leaf call's reference counts are pruned, where
    an inlined copy's arrays are new variables whose counts stay (``detect_range``)."""
    world_body(b, pos_m, ang_m, vstart, vcount, verts, normals, wverts, wnormals)
    wstamp[b] = step


def _make_world_geometry(parallel):
    """World-frame vertices and edge normals at q_m of every polygon (a rebuild of the
    pair list needs them), over the bodies in parallel or not (the same arithmetic
    either way)."""

    @njit_twin(parallel)
    def world_geometry(pos_m, ang_m, kind, vstart, vcount, verts, normals, wverts, wnormals,
                       wstamp, step):
        for b in prange(pos_m.shape[0]):
            if kind[b] != KIND_POLYGON:
                continue
            world_body(b, pos_m, ang_m, vstart, vcount, verts, normals, wverts, wnormals)
            wstamp[b] = step
    return world_geometry


world_geometry = _make_world_geometry(False)
world_geometry_parallel = _make_world_geometry(True)
