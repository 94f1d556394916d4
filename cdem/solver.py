"""The time loop: Moreau-Jean steps run in compiled chunks.

One step (SPEC section 3), as implemented by :func:`run_chunk`::

    q_m    = q_n + (1 - theta) h v_n                  predict            (predict)
    F_coh  = cohesive forces at q_m with v_n; breakage                  (cohesion)
    world vertices and normals at q_m                                     (detect)
    if a body moved more than skin / 2 since the last list: rebuild the
        Verlet list of candidate pairs (cell list), carry the warm start over
    narrow phase at q_m on every candidate pair -> contact rows with
        gap, normal, lever arms, feature id, warm-start impulse, target
    shuffle the row blocks (seeded) -> Gauss-Seidel order
    v_free = v_n + h M^-1 (F_ext + F_coh)                                 (solve)
    v      = v_free + M^-1 H r_warm                   warm start
    Gauss-Seidel sweeps until the relative impulse change < tol
    Coulomb projection residual at the final velocities
    q_{n+1} = q_m + theta h v_{n+1}                                       (update)
    store impulses per pair feature, reactions per body

Python sees the state only between chunks. The arrays are grouped in the
named tuples built by :mod:`cdem.state`; this module does not know about
polygons or discs beyond dispatching to :mod:`cdem.kernels.narrowphase`.
"""

import numpy as np
from numba import njit, prange

from cdem.kernels.broadphase import KIND_POLYGON, build_pairs, max_displacement
from cdem.kernels.cohesion import (
    MODE_OBJECTIVE,
    cohesive_forces,
    cohesive_forces_units,
    drop_broken_damping,
    own_damping,
    pack_bodies,
    sum_parts,
)
from cdem.kernels.contact import (
    GAP,
    GS_BLOCK,
    GS_SUPERBLOCK,
    MU,
    NX,
    NY,
    PX,
    PY,
    RIN,
    RIT,
    RJN,
    RJT,
    RN,
    RT,
    TARGET,
    coulomb_residual,
    coulomb_residual_parallel,
    delassus,
    delassus_parallel,
    gauss_seidel,
    gauss_seidel_parallel,
    gauss_seidel_relaxed,
    gauss_seidel_relaxed_parallel,
    warm_start,
)
from cdem.kernels.narrowphase import (
    NO_REFERENCE,
    REFERENCE_HYSTERESIS,
    disc_disc,
    disc_disc_point,
    polygon_disc,
    polygon_disc_point,
    polygon_polygon,
    polygon_polygon_cached,
    polygon_polygon_full,
    separated_corners,
)
from cdem.state import FULL_INCIDENT, FULL_MARGIN, FULL_MAX_SEP, FULL_TRAVEL, FULL_TURN

# Indices into the float parameter array.
(P_DT, P_THETA, P_TOL, P_ALERT, P_SKIN, P_REC_RATE, P_REC_SPEED, P_WATCH,
 P_RELAX) = range(9)
N_FLOAT_PARAMS = 9
# Indices into the integer parameter array.
# I_THREADS: the Numba threads of this call (1: the serial twins of the parallel
# kernels run), set by the caller at each call.
I_MAX_ITER, I_BOND_MODE, I_IMPLICIT_DAMPING, I_NARROW_SKIP, I_THREADS = range(5)
N_INT_PARAMS = 5
# Indices into the integer state array.
# S_GROUPS .. S_GROUPS + 5: the step's row groups for Gauss-Seidel (r1, r2, and the
# blocks of each group, see group_block_order); S_PAIR1, S_PAIR2: the pair groups.
(S_NPAIRS, S_NCONTACTS, S_RNG, S_STEP, S_REBUILDS, S_NEEDED, S_BROKEN, S_DAMP_DIRTY,
 S_NARROW_TESTS, S_NWATCH, S_WATCH_ROWS, S_GROUPS, _S_G1, _S_G2, _S_G3, _S_G4, S_PAIR1,
 S_PAIR2) = range(18)
N_INT_STATE = 18
# Per-step statistics columns.
(ST_ITER, ST_CHANGE, ST_RESIDUAL, ST_ROWS, ST_ACTIVE, ST_PAIRS, ST_REBUILT,
 ST_BROKEN) = range(8)
N_STATS = 8
# run_chunk status codes.
STATUS_OK = 0
STATUS_PAIR_OVERFLOW = 1
STATUS_NONFINITE = 2
# A state value beyond this magnitude counts as a blow-up (stops the run before the
# broad phase meets overflowing coordinates).
RUNAWAY = 1e100


@njit(cache=True)
def _rng_next(state):
    """Next 31 random bits of a 64-bit LCG kept in ``state[S_RNG]`` (seeded order)."""
    x = state[S_RNG] * 6364136223846793005 + 1442695040888963407  # wraps modulo 2^64
    state[S_RNG] = x
    return (x >> 33) & 0x7FFFFFFF


@njit(cache=True)
def _shuffle(order, first, count, state):
    for b in range(count - 1, 0, -1):
        m = _rng_next(state) % (b + 1)
        tmp = order[first + b]
        order[first + b] = order[first + m]
        order[first + m] = tmp


@njit(cache=True)
def block_order(order, n_blocks, state):
    """Seeded Gauss-Seidel order of the row blocks, shuffled on two levels.

    Blocks are grouped in consecutive super-blocks of ``GS_SUPERBLOCK``; the
    blocks are shuffled within each super-block and the super-blocks among
    themselves, so the random jumps of a sweep stay within a cache-sized
    stretch of rows most of the time.
    """
    n_super = (n_blocks + GS_SUPERBLOCK - 1) // GS_SUPERBLOCK
    supers = np.arange(n_super)
    _shuffle(supers, 0, n_super, state)
    pos = 0
    for a in range(n_super):
        first = supers[a] * GS_SUPERBLOCK
        count = min(GS_SUPERBLOCK, n_blocks - first)
        for b in range(count):
            order[pos + b] = first + b
        _shuffle(order, pos, count, state)
        pos += count


@njit(cache=True)
def group_block_order(block_start, r1, r2, nc, state):
    """Seeded Gauss-Seidel order of the three row groups ``0 .. r1``, ``r1 .. r2`` and
    ``r2 .. nc``: each group's blocks of ``GS_BLOCK`` rows in :func:`block_order`'s
    order, as their first rows, group after group in ``block_start``; the group
    bounds and block counts in ``state[S_GROUPS:S_GROUPS + 5]`` (the ``groups`` of
    ``contact.gauss_seidel``)."""
    pos = 0
    lo = 0
    for g in range(3):
        hi = r1 if g == 0 else (r2 if g == 1 else nc)
        nb = (hi - lo + GS_BLOCK - 1) // GS_BLOCK
        block_order(block_start[pos:], nb, state)
        for b in range(pos, pos + nb):
            block_start[b] = lo + block_start[b] * GS_BLOCK
        state[S_GROUPS + 2 + g] = nb
        pos += nb
        lo = hi
    state[S_GROUPS] = r1
    state[S_GROUPS + 1] = r2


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
def predict(pos, ang, vel, h, theta, pos_m, ang_m):
    c = (1.0 - theta) * h
    for b in range(pos.shape[0]):
        pos_m[b, 0] = pos[b, 0] + c * vel[b, 0]
        pos_m[b, 1] = pos[b, 1] + c * vel[b, 1]
        ang_m[b] = ang[b] + c * vel[b, 2]


@njit(cache=True)
def _carry_pairs(old_pairs, n_old, old_ref, old_npts, old_feat, old_r,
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
def advance_odometers(pos_m, ang_m, odometer, prev_m):
    """Add each body's travel and rotation since the last predicted configuration."""
    for b in range(pos_m.shape[0]):
        dx = pos_m[b, 0] - prev_m[b, 0]
        dy = pos_m[b, 1] - prev_m[b, 1]
        odometer[b, 0] += np.sqrt(dx * dx + dy * dy)
        odometer[b, 1] += abs(ang_m[b] - prev_m[b, 2])
        prev_m[b, 0] = pos_m[b, 0]
        prev_m[b, 1] = pos_m[b, 1]
        prev_m[b, 2] = ang_m[b]


@njit(cache=True)
def _narrow(p, bi, bj, pos_m, radius, kind, vstart, vcount, wverts, wnormals, pair_ref, alert,
            pts, gap, feat, normal):
    """Narrow phase of pair ``p`` at q_m: (points within ``alert``, lower bound).

    The lower bound is at most the gap of any point the pair can give, now or
    after the bodies move, less that motion (see :func:`detect`).
    """
    dx = pos_m[bj, 0] - pos_m[bi, 0]
    dy = pos_m[bj, 1] - pos_m[bi, 1]
    reach = radius[bi] + radius[bj] + alert
    if dx * dx + dy * dy > reach * reach:
        pair_ref[p] = NO_REFERENCE
        return 0, np.sqrt(dx * dx + dy * dy) - radius[bi] - radius[bj]
    ki = kind[bi]
    kj = kind[bj]
    if ki == KIND_POLYGON and kj == KIND_POLYGON:
        scale = min(radius[bi], radius[bj])
        count, ref, sep = polygon_polygon(wverts, wnormals, vstart[bi], vcount[bi],
                                          vstart[bj], vcount[bj], scale, alert,
                                          pair_ref[p], pts, gap, feat, normal)
        pair_ref[p] = ref
        if count == 0:  # the next call, with no reference face, may lose the hysteresis
            return 0, sep - REFERENCE_HYSTERESIS * scale
        return count, sep  # the reference face's separation, kept or beaten next time
    if ki == KIND_POLYGON:
        count = polygon_disc(wverts, wnormals, vstart[bi], vcount[bi], pos_m[bj, 0],
                             pos_m[bj, 1], radius[bj], alert, pts, gap, feat, normal)
    elif kj == KIND_POLYGON:
        count = polygon_disc(wverts, wnormals, vstart[bj], vcount[bj], pos_m[bi, 0],
                             pos_m[bi, 1], radius[bi], alert, pts, gap, feat, normal)
        normal[0] = -normal[0]
        normal[1] = -normal[1]
    else:
        count = disc_disc(pos_m[bi, 0], pos_m[bi, 1], radius[bi], pos_m[bj, 0],
                          pos_m[bj, 1], radius[bj], alert, pts, gap, feat, normal)
    return count, gap[0]  # the signed distance (one point, or none beyond alert)


@njit(cache=True)
def _append_rows(p, bi, bj, count, pts, gap, feat, normal, mu, e, vel, pos_m, pair_npts,
                 pair_feat, pair_r, cf, cb, c_pair, c_slot, c_feat, theta, h, rec_rate,
                 rec_speed, nc):
    """Contact rows of pair ``p``'s points from row ``nc``; returns the new row count."""
    nx = normal[0]
    ny = normal[1]
    kept = 0
    for s in range(count):
        g = gap[s]
        if g > 0.0 and e > 0.0:
            continue  # an elastic impact is resolved once the surfaces meet
        rix = pts[s, 0] - pos_m[bi, 0]
        riy = pts[s, 1] - pos_m[bi, 1]
        rjx = pts[s, 0] - pos_m[bj, 0]
        rjy = pts[s, 1] - pos_m[bj, 1]
        row = nc
        cf[row, NX] = nx
        cf[row, NY] = ny
        cf[row, RIN] = rix * ny - riy * nx
        cf[row, RIT] = rix * nx + riy * ny  # r x t with t = (-n_y, n_x)
        cf[row, RJN] = rjx * ny - rjy * nx
        cf[row, RJT] = rjx * nx + rjy * ny
        cf[row, MU] = mu
        cf[row, GAP] = g
        cf[row, PX] = pts[s, 0]
        cf[row, PY] = pts[s, 1]
        # Warm start from the same feature in the previous step.
        rn0 = 0.0
        rt0 = 0.0
        for q in range(pair_npts[p]):
            if pair_feat[p, q] == feat[s]:
                rn0 = pair_r[p, q, 0]
                rt0 = pair_r[p, q, 1]
        if g > 0.0:
            target = -g / (theta * h)  # active only if it would close in the step
        else:
            target = 0.0
            if e > 0.0:
                dvx = vel[bj, 0] - vel[bi, 0]
                dvy = vel[bj, 1] - vel[bi, 1]
                un_minus = (nx * dvx + ny * dvy + vel[bj, 2] * cf[row, RJN]
                            - vel[bi, 2] * cf[row, RIN])
                # Newton's law u_n+ >= -e u_n-. A contact that carried an impulse
                # in the previous step is a lasting one: only an approach rebounds
                # (else a body at rest on an overlap chatters). A newly active
                # contact takes u_n- whatever its sign, so that a separating
                # contact closed by a neighbour's impact gains no energy.
                if rn0 > 0.0:
                    target = -e * min(un_minus, 0.0)
                else:
                    target = -e * un_minus
            if rec_speed > 0.0:
                rec = min(rec_rate * (-g) / (theta * h), rec_speed)
                target = max(target, rec)
        cf[row, TARGET] = target
        cf[row, RN] = rn0
        cf[row, RT] = rt0 if mu > 0.0 else 0.0
        cb[row, 0] = bi
        cb[row, 1] = bj
        c_pair[row] = p
        c_slot[row] = kept
        c_feat[row] = feat[s]
        kept += 1
        nc += 1
    pair_npts[p] = 0  # refilled with this step's impulses after the solve
    return nc


@njit(cache=True)
def _detect_range(p0, p1, nc, nw, bodies, shapes, pairs_state, contacts, mu_table, e_table,
                  fparams, pos_m, narrow_skip):
    """The narrow phase of pairs ``p0 .. p1`` (see :func:`detect`): their rows from
    row ``nc`` and their watched pairs from slot ``nw``. Returns (row end, watch end,
    narrow tests)."""
    (pos, ang, vel, invm, fext, radius, kind, vstart, vcount, material, is_large, is_fixed,
     reaction) = bodies
    verts, normals, wverts, wnormals = shapes
    (pairs, pair_ref, pair_npts, pair_feat, pair_r, ref_pos, ref_ang, pair_skip, odometer,
     prev_m, watch, watch_gap) = pairs_state
    cf, cb, c_pair, c_slot, c_feat, c_order = contacts
    h = fparams[P_DT]
    theta = fparams[P_THETA]
    alert = fparams[P_ALERT]
    skin = fparams[P_SKIN]
    rec_rate = fparams[P_REC_RATE]
    rec_speed = fparams[P_REC_SPEED]
    watch_limit = min(fparams[P_WATCH], alert) if fparams[P_WATCH] > 0.0 else alert
    pts = np.empty((2, 2))
    gap = np.empty(2)
    feat = np.empty(2, np.int64)
    normal = np.empty(2)
    tests = 0
    for p in range(p0, p1):
        bi = pairs[p, 0]
        bj = pairs[p, 1]
        e = e_table[material[bi], material[bj]]
        limit = alert if e > 0.0 else watch_limit  # rows only for points within it
        if narrow_skip:
            lever = 2.0 * (radius[bi] + radius[bj]) + alert + 2.0 * skin
            bound = (pair_skip[p, 0] - (odometer[bi, 0] + odometer[bj, 0] - pair_skip[p, 1])
                     - lever * (odometer[bi, 1] + odometer[bj, 1] - pair_skip[p, 2]))
            if bound > limit:
                if bound <= alert:  # could have rows within the alert distance: watched
                    watch[nw] = p
                    watch_gap[nw] = bound
                    nw += 1
                    pair_npts[p] = 0
                continue  # apart: no point within the limit, pair_npts 0 from its test
        tests += 1
        # The narrow phase and the rows are written out here, as in _narrow and
        # _append_rows (which settle_watch calls): called in this loop, even inlined,
        # they made detection 2x slower (9.1 against 5.1 ms at N = 5000, settled box).
        dx = pos_m[bj, 0] - pos_m[bi, 0]
        dy = pos_m[bj, 1] - pos_m[bi, 1]
        reach = radius[bi] + radius[bj] + alert
        count = 0
        if dx * dx + dy * dy > reach * reach:
            pair_ref[p] = NO_REFERENCE
            low = np.sqrt(dx * dx + dy * dy) - radius[bi] - radius[bj]
        else:
            ki = kind[bi]
            kj = kind[bj]
            if ki == KIND_POLYGON and kj == KIND_POLYGON:
                scale = min(radius[bi], radius[bj])
                count = -1
                if narrow_skip and pair_skip[p, FULL_INCIDENT] >= 0.0:  # see polygon_polygon_cached
                    turned = odometer[bi, 1] + odometer[bj, 1] - pair_skip[p, FULL_TURN]
                    lever = 2.0 * (radius[bi] + radius[bj]) + alert + 2.0 * skin
                    moved = (odometer[bi, 0] + odometer[bj, 0] - pair_skip[p, FULL_TRAVEL]
                             + lever * turned)
                    (count, low, nx, ny, x0, y0, g0, f0, x1, y1, g1,
                     f1) = polygon_polygon_cached(
                        wverts, wnormals, vstart[bi], vcount[bi], vstart[bj], vcount[bj],
                        scale, alert, pair_ref[p], int(pair_skip[p, FULL_INCIDENT]),
                        pair_skip[p, FULL_MAX_SEP], pair_skip[p, FULL_MARGIN], moved, turned)
                    ref = pair_ref[p]
                if count < 0:
                    (count, ref, low, max_sep, inc, margin, corner, nx, ny, x0, y0, g0, f0, x1,
                     y1, g1, f1) = polygon_polygon_full(wverts, wnormals, vstart[bi],
                                                        vcount[bi], vstart[bj], vcount[bj],
                                                        scale, alert, pair_ref[p])
                    if corner:
                        g0, g1 = separated_corners(wverts, vstart[bi], vcount[bi], vstart[bj],
                                                   vcount[bj], count, g0, g1)
                    pair_skip[p, FULL_MAX_SEP] = max_sep
                    pair_skip[p, FULL_MARGIN] = margin
                    pair_skip[p, FULL_TRAVEL] = odometer[bi, 0] + odometer[bj, 0]
                    pair_skip[p, FULL_TURN] = odometer[bi, 1] + odometer[bj, 1]
                    pair_skip[p, FULL_INCIDENT] = inc
                normal[0] = nx
                normal[1] = ny
                pts[0, 0] = x0
                pts[0, 1] = y0
                gap[0] = g0
                feat[0] = f0
                pts[1, 0] = x1
                pts[1, 1] = y1
                gap[1] = g1
                feat[1] = f1
                pair_ref[p] = ref
                if count == 0:  # a call with no reference face may lose the hysteresis
                    low -= REFERENCE_HYSTERESIS * scale
            else:
                # The disc kernels return their point as scalars (see narrowphase).
                if ki == KIND_POLYGON:
                    count, low, nx, ny, x0, y0 = polygon_disc_point(
                        wverts, wnormals, vstart[bi], vcount[bi], pos_m[bj, 0], pos_m[bj, 1],
                        radius[bj], alert)
                elif kj == KIND_POLYGON:
                    count, low, nx, ny, x0, y0 = polygon_disc_point(
                        wverts, wnormals, vstart[bj], vcount[bj], pos_m[bi, 0], pos_m[bi, 1],
                        radius[bi], alert)
                    nx = -nx
                    ny = -ny
                else:
                    count, low, nx, ny, x0, y0 = disc_disc_point(
                        pos_m[bi, 0], pos_m[bi, 1], radius[bi], pos_m[bj, 0], pos_m[bj, 1],
                        radius[bj], alert)
                gap[0] = low
                normal[0] = nx
                normal[1] = ny
                pts[0, 0] = x0
                pts[0, 1] = y0
                feat[0] = 0
        if narrow_skip:
            pair_skip[p, 0] = low
            pair_skip[p, 1] = odometer[bi, 0] + odometer[bj, 0]
            pair_skip[p, 2] = odometer[bi, 1] + odometer[bj, 1]
        if count > 0 and limit < alert:
            nearest = gap[0] if count == 1 else min(gap[0], gap[1])
            if nearest > limit:
                watch[nw] = p
                watch_gap[nw] = nearest
                nw += 1
                pair_npts[p] = 0
                continue
        mu = mu_table[material[bi], material[bj]]
        nx = normal[0]
        ny = normal[1]
        kept = 0
        for s in range(count):
            g = gap[s]
            if g > 0.0 and e > 0.0:
                continue  # an elastic impact is resolved once the surfaces meet
            rix = pts[s, 0] - pos_m[bi, 0]
            riy = pts[s, 1] - pos_m[bi, 1]
            rjx = pts[s, 0] - pos_m[bj, 0]
            rjy = pts[s, 1] - pos_m[bj, 1]
            row = nc
            cf[row, NX] = nx
            cf[row, NY] = ny
            cf[row, RIN] = rix * ny - riy * nx
            cf[row, RIT] = rix * nx + riy * ny  # r x t with t = (-n_y, n_x)
            cf[row, RJN] = rjx * ny - rjy * nx
            cf[row, RJT] = rjx * nx + rjy * ny
            cf[row, MU] = mu
            cf[row, GAP] = g
            cf[row, PX] = pts[s, 0]
            cf[row, PY] = pts[s, 1]
            # Warm start from the same feature in the previous step.
            rn0 = 0.0
            rt0 = 0.0
            for q in range(pair_npts[p]):
                if pair_feat[p, q] == feat[s]:
                    rn0 = pair_r[p, q, 0]
                    rt0 = pair_r[p, q, 1]
            if g > 0.0:
                target = -g / (theta * h)  # active only if it would close in the step
            else:
                target = 0.0
                if e > 0.0:
                    dvx = vel[bj, 0] - vel[bi, 0]
                    dvy = vel[bj, 1] - vel[bi, 1]
                    un_minus = (nx * dvx + ny * dvy + vel[bj, 2] * cf[row, RJN]
                                - vel[bi, 2] * cf[row, RIN])
                    # Newton's law u_n+ >= -e u_n-. A contact that carried an impulse
                    # in the previous step is a lasting one: only an approach rebounds
                    # (else a body at rest on an overlap chatters). A newly active
                    # contact takes u_n- whatever its sign, so that a separating
                    # contact closed by a neighbour's impact gains no energy.
                    if rn0 > 0.0:
                        target = -e * min(un_minus, 0.0)
                    else:
                        target = -e * un_minus
                if rec_speed > 0.0:
                    rec = min(rec_rate * (-g) / (theta * h), rec_speed)
                    target = max(target, rec)
            cf[row, TARGET] = target
            cf[row, RN] = rn0
            cf[row, RT] = rt0 if mu > 0.0 else 0.0
            cb[row, 0] = bi
            cb[row, 1] = bj
            c_pair[row] = p
            c_slot[row] = kept
            c_feat[row] = feat[s]
            kept += 1
            nc += 1
        pair_npts[p] = 0  # refilled with this step's impulses after the solve
    return nc, nw, tests


@njit(cache=True)
def _move_rows(contacts, src, dst, count):
    """Move rows ``src .. src + count`` down to ``dst`` (``dst <= src``)."""
    cf, cb, c_pair, c_slot, c_feat, c_order = contacts
    for r in range(count):
        a = src + r
        b = dst + r
        cf[b, :] = cf[a, :]
        cb[b, 0] = cb[a, 0]
        cb[b, 1] = cb[a, 1]
        c_pair[b] = c_pair[a]
        c_slot[b] = c_slot[a]
        c_feat[b] = c_feat[a]


def _make_world_geometry(parallel):
    """World-frame vertices and edge normals at q_m, over the bodies in parallel or
    not (the same arithmetic either way)."""

    @njit(cache=True, parallel=parallel)
    def world_geometry(pos_m, ang_m, kind, vstart, vcount, verts, normals, wverts, wnormals):
        for b in prange(pos_m.shape[0]):
            if kind[b] != KIND_POLYGON:
                continue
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
    return world_geometry


world_geometry = _make_world_geometry(False)
world_geometry_parallel = _make_world_geometry(True)


@njit(cache=True, parallel=True)
def _narrow_parts(p1, p2, bodies, shapes, pairs_state, contacts, mu_table, e_table,
                  fparams, pos_m, narrow_skip, ends):
    """:func:`_detect_range` on the pairs ``0 .. p1`` and ``p1 .. p2`` in parallel, the
    second writing its rows from ``2 p1`` and its watched pairs from ``p1`` (a pair
    gives at most two rows), into ``ends[0]``, ``ends[1]``."""
    for q in prange(2):
        p0 = 0 if q == 0 else p1
        nc, nw, tests = _detect_range(p0, p1 if q == 0 else p2, 2 * p0, p0, bodies, shapes,
                                      pairs_state, contacts, mu_table, e_table, fparams,
                                      pos_m, narrow_skip)
        ends[q, 0] = nc
        ends[q, 1] = nw
        ends[q, 2] = tests


@njit(cache=True)
def detect(bodies, shapes, pairs_state, contacts, mu_table, e_table, fparams, istate,
           pos_m, ang_m, narrow_skip=1, threads=1):
    """Broad and narrow phase at the predicted configuration; fills contact rows.

    Skip (``narrow_skip``): the narrow phase of a pair gives a lower bound ``s``
    on the gap of any point it can give (a separating-axis distance less the
    reference-face hysteresis, or a signed distance). The pair is not tested
    again while ``s`` minus the most that gap can have shrunk since (the two
    bodies' travel, plus their rotation times the lever ``2 (R_i + R_j) +
    alert + 2 skin``, a bound on any vertex's distance from the other body's
    centroid while the Verlet list holds) stays beyond the step's row limit.
    With the limit at the alert distance, a skipped test would have found no
    point: the rows are the same as without skipping, bit for bit.

    Watch (``fparams[P_WATCH]`` below the alert distance, inelastic pairs): a
    pair whose nearest point is farther than the watch distance gives no rows;
    it goes to the watch list with its gap (or the bound, if skipped) and
    :func:`settle_watch` checks it against the solved velocities.

    Returns STATUS_OK, or STATUS_PAIR_OVERFLOW (with ``istate[S_NEEDED]``)
    before anything is changed when the pair arrays are too small.
    """
    (pos, ang, vel, invm, fext, radius, kind, vstart, vcount, material, is_large, is_fixed,
     reaction) = bodies
    verts, normals, wverts, wnormals = shapes
    (pairs, pair_ref, pair_npts, pair_feat, pair_r, ref_pos, ref_ang, pair_skip, odometer,
     prev_m, watch, watch_gap) = pairs_state
    cf, cb, c_pair, c_slot, c_feat, c_order = contacts
    alert = fparams[P_ALERT]
    skin = fparams[P_SKIN]
    n = pos.shape[0]
    # One thread runs the serial twins: a parallel region costs its scheduling even then.
    threaded = threads > 1
    if threaded:
        world_geometry_parallel(pos_m, ang_m, kind, vstart, vcount, verts, normals, wverts,
                                wnormals)
    else:
        world_geometry(pos_m, ang_m, kind, vstart, vcount, verts, normals, wverts, wnormals)
    n_pairs = istate[S_NPAIRS]
    if n_pairs < 0 or 2.0 * max_displacement(pos_m, ang_m, ref_pos, ref_ang, radius) > skin:
        # The old list is in groups (group_pairs): back to (i, j) order for the carry.
        keep = np.argsort(pairs[: max(n_pairs, 0), 0] * n + pairs[: max(n_pairs, 0), 1])
        old_pairs = pairs[keep]
        old_ref = pair_ref[keep]
        old_npts = pair_npts[keep]
        old_feat = pair_feat[keep]
        old_r = pair_r[keep]
        got = build_pairs(pos_m, radius, is_large, is_fixed, kind, vstart, vcount, wverts,
                          wnormals, alert + skin, pairs)
        if got < 0:
            for m in range(keep.shape[0]):  # the failed build wrote over the list
                pairs[keep[m], 0] = old_pairs[m, 0]
                pairs[keep[m], 1] = old_pairs[m, 1]
            istate[S_NEEDED] = -got
            return STATUS_PAIR_OVERFLOW
        _carry_pairs(old_pairs, old_pairs.shape[0], old_ref, old_npts, old_feat, old_r,
                     pairs, got, n, pair_ref, pair_npts, pair_feat, pair_r)
        group_pairs(pos_m, invm, pairs, got, pair_ref, pair_npts, pair_feat, pair_r, istate)
        n_pairs = got
        istate[S_NPAIRS] = got
        istate[S_REBUILDS] += 1
        ref_pos[:, :] = pos_m
        ref_ang[:] = ang_m
        pair_skip[:got, 0] = -np.inf
        pair_skip[:got, FULL_INCIDENT] = -1.0
    advance_odometers(pos_m, ang_m, odometer, prev_m)
    # The pair groups of group_pairs, their rows in the same groups (the Gauss-Seidel
    # groups): the first two groups at once with more than one thread (the second's
    # rows and watched pairs then moved down after the first's, so the rows are those
    # of one serial loop, in the same order), then the third.
    p1 = istate[S_PAIR1]
    p2 = istate[S_PAIR2]
    if threaded:
        ends = np.empty((2, 3), np.int64)
        _narrow_parts(p1, p2, bodies, shapes, pairs_state, contacts, mu_table, e_table,
                      fparams, pos_m, narrow_skip, ends)
        r1 = ends[0, 0]
        nw = ends[0, 1]
        count = ends[1, 0] - 2 * p1
        if count > 0 and r1 != 2 * p1:
            _move_rows(contacts, 2 * p1, r1, count)
        r2 = r1 + count
        for w in range(ends[1, 1] - p1):
            watch[nw + w] = watch[p1 + w]
            watch_gap[nw + w] = watch_gap[p1 + w]
        nw += ends[1, 1] - p1
        tests = ends[0, 2] + ends[1, 2]
    else:
        r1, nw, tests = _detect_range(0, p1, 0, 0, bodies, shapes, pairs_state, contacts,
                                      mu_table, e_table, fparams, pos_m, narrow_skip)
        r2, nw, t2 = _detect_range(p1, p2, r1, nw, bodies, shapes, pairs_state, contacts,
                                   mu_table, e_table, fparams, pos_m, narrow_skip)
        tests += t2
    nc, nw, t3 = _detect_range(p2, n_pairs, r2, nw, bodies, shapes, pairs_state, contacts,
                               mu_table, e_table, fparams, pos_m, narrow_skip)
    tests += t3
    group_block_order(c_order, r1, r2, nc, istate)
    istate[S_NCONTACTS] = nc
    istate[S_NWATCH] = nw
    istate[S_NARROW_TESTS] += tests
    return STATUS_OK


@njit(cache=True)
def settle_watch(bodies, shapes, pairs_state, contacts, bonds, mu_table, e_table, fparams,
                 iparams, istate, pos_m, stats_row):
    """Check the watched pairs against the solved velocities; give rows to any
    that could have closed in the step, and solve again until none can.

    A watched pair's rows would have a target ``-g / (theta h)`` with ``g`` at
    least its watch gap. Its normal velocity is at most ``|v_i| + |v_j| +
    |omega_i| (R_i + alert) + |omega_j| (R_j + alert)``; while ``theta h`` times
    that is below the gap, the rows would carry no impulse, and the solution
    without them solves the problem with them. Returns the rows added.
    """
    (pos, ang, vel, invm, fext, radius, kind, vstart, vcount, material, is_large, is_fixed,
     reaction) = bodies
    verts, normals, wverts, wnormals = shapes
    (pairs, pair_ref, pair_npts, pair_feat, pair_r, ref_pos, ref_ang, pair_skip, odometer,
     prev_m, watch, watch_gap) = pairs_state
    cf, cb, c_pair, c_slot, c_feat, c_order = contacts
    nw = istate[S_NWATCH]
    if nw == 0:
        return 0
    h = fparams[P_DT]
    theta = fparams[P_THETA]
    alert = fparams[P_ALERT]
    invm_eff = bonds[8]  # the step's effective inverse masses, as in solve
    pts = np.empty((2, 2))
    gap = np.empty(2)
    feat = np.empty(2, np.int64)
    normal = np.empty(2)
    added = 0
    while True:
        nc0 = istate[S_NCONTACTS]
        nc = nc0
        for w in range(nw):
            if watch_gap[w] == np.inf:
                continue  # already given its rows
            p = watch[w]
            bi = pairs[p, 0]
            bj = pairs[p, 1]
            speed = (np.sqrt(vel[bi, 0] ** 2 + vel[bi, 1] ** 2)
                     + np.sqrt(vel[bj, 0] ** 2 + vel[bj, 1] ** 2)
                     + abs(vel[bi, 2]) * (radius[bi] + alert)
                     + abs(vel[bj, 2]) * (radius[bj] + alert))
            if theta * h * speed * (1.0 + 1e-9) < watch_gap[w]:
                continue
            watch_gap[w] = np.inf
            count, low = _narrow(p, bi, bj, pos_m, radius, kind, vstart, vcount, wverts,
                                 wnormals, pair_ref, alert, pts, gap, feat, normal)
            pair_skip[p, 0] = -np.inf  # tested in the next step
            pair_skip[p, FULL_INCIDENT] = -1.0  # by a full call (the reference may change)
            nc = _append_rows(p, bi, bj, count, pts, gap, feat, normal,
                              mu_table[material[bi], material[bj]],
                              e_table[material[bi], material[bj]], vel, pos_m, pair_npts,
                              pair_feat, pair_r, cf, cb, c_pair, c_slot, c_feat, theta, h,
                              fparams[P_REC_RATE], fparams[P_REC_SPEED], nc)
        if nc == nc0:
            return added
        added += nc - nc0
        istate[S_NCONTACTS] = nc
        delassus(cf, cb, nc, invm_eff, nc0)  # the new rows start with no impulse
        # The new rows join the third group (they may touch bodies of both halves).
        group_block_order(c_order, istate[S_GROUPS], istate[S_GROUPS + 1], nc, istate)
        iters, change = _gauss_seidel(cf, cb, nc, c_order, vel, invm_eff, fparams, iparams,
                                      istate)
        stats_row[0] += iters
        stats_row[1] = change
        stats_row[2] = _residual(cf, cb, nc, vel, iparams)


@njit(cache=True)
def _residual(cf, cb, nc, vel, iparams):
    if iparams[I_THREADS] > 1:
        return coulomb_residual_parallel(cf, cb, nc, vel)
    return coulomb_residual(cf, cb, nc, vel)


@njit(cache=True)
def cohesion(bonds, invm, fparams, iparams, istate, pos_m, ang_m, vel):
    """Cohesive forces at q_m with the velocities v_n, gathered per body.

    With implicit damping, each body's own dashpot coefficient ``c`` enters
    the step's effective mass ``m + h c`` (``invm_eff``), recomputed when an
    interaction breaks (only its two bodies are updated). A scene without
    bonds returns at once. Returns the
    number of interactions broken in this step.
    """
    (bb, bf, b_state, b_event, adj_start, adj, fcoh, damp, invm_eff, bpk, bout, acc, units,
     unit_rows) = bonds
    if bb.shape[0] == 0:
        return 0
    pack_bodies(pos_m, ang_m, vel, bpk)
    if iparams[I_BOND_MODE] == MODE_OBJECTIVE:  # by pairs of mirror interactions
        broke = cohesive_forces_units(bpk, bb, unit_rows, units, b_state, bout, acc, 1.0,
                                      istate[S_STEP], b_event)
    else:
        broke = cohesive_forces(bpk, bb, bf, b_state, bout, acc, iparams[I_BOND_MODE], 1.0,
                                istate[S_STEP], b_event)
    sum_parts(acc, fcoh)
    if iparams[I_IMPLICIT_DAMPING] == 1:
        h = fparams[P_DT]
        if istate[S_DAMP_DIRTY] == 1:
            own_damping(adj_start, adj, bf, b_state, damp)
            for b in range(invm.shape[0]):
                for d in range(3):
                    invm_eff[b, d] = invm[b, d] / (1.0 + h * damp[b, d] * invm[b, d])
            istate[S_DAMP_DIRTY] = 0
        elif broke > 0:
            drop_broken_damping(bb, bf, b_state, b_event, istate[S_STEP], damp, invm,
                                invm_eff, h)
    istate[S_BROKEN] += broke
    return broke


@njit(cache=True)
def _gauss_seidel(cf, cb, nc, c_order, vel, invm, fparams, iparams, istate):
    """Plain Gauss-Seidel, or the relaxed kernel when ``solver.relaxation`` is not 1, on
    the row groups of ``istate`` (their first two at once with more than one thread)."""
    omega = fparams[P_RELAX]
    groups = istate[S_GROUPS:S_GROUPS + 5]
    tol = fparams[P_TOL]
    max_iter = iparams[I_MAX_ITER]
    if iparams[I_THREADS] > 1:
        if omega == 1.0:
            return gauss_seidel_parallel(cf, cb, nc, c_order, groups, vel, invm, tol,
                                         max_iter, 1.0)
        return gauss_seidel_relaxed_parallel(cf, cb, nc, c_order, groups, vel, invm, tol,
                                             max_iter, omega)
    if omega == 1.0:
        return gauss_seidel(cf, cb, nc, c_order, groups, vel, invm, tol, max_iter, 1.0)
    return gauss_seidel_relaxed(cf, cb, nc, c_order, groups, vel, invm, tol, max_iter, omega)


def _make_free_velocity(parallel):
    @njit(cache=True, parallel=parallel)
    def free_velocity(vel, invm, fext, fcoh, h):
        """v_free = v_n + h M^-1 (F_ext + F_coh) (``invm`` is 0 on prescribed motions)."""
        for b in prange(vel.shape[0]):
            for d in range(3):
                vel[b, d] += h * invm[b, d] * (fext[b, d] + fcoh[b, d])
    return free_velocity


free_velocity = _make_free_velocity(False)
free_velocity_parallel = _make_free_velocity(True)


@njit(cache=True)
def solve(bodies, contacts, bonds, fparams, iparams, istate, stats_row):
    """Free velocity, warm start, Gauss-Seidel and the residual of one step.

    The mass matrix is the step's effective one (``invm_eff``: the body masses,
    plus each body's own dashpot under implicit damping).
    """
    vel = bodies[2]
    fext = bodies[4]
    fcoh = bonds[6]
    invm = bonds[8]
    cf, cb, c_pair, c_slot, c_feat, c_order = contacts
    nc = istate[S_NCONTACTS]
    if iparams[I_THREADS] > 1:  # the parallel twins: the same numbers
        free_velocity_parallel(vel, invm, fext, fcoh, fparams[P_DT])
        delassus_parallel(cf, cb, nc, invm)
    else:
        free_velocity(vel, invm, fext, fcoh, fparams[P_DT])
        delassus(cf, cb, nc, invm)
    warm_start(cf, cb, nc, vel, invm)
    iters, change = _gauss_seidel(cf, cb, nc, c_order, vel, invm, fparams, iparams, istate)
    stats_row[0] = iters
    stats_row[1] = change
    stats_row[2] = _residual(cf, cb, nc, vel, iparams)


@njit(cache=True)
def update(bodies, pairs_state, contacts, bonds, fparams, istate, pos_m, ang_m):
    """New configuration, per-pair impulse memory and reactions (contacts + bonds)."""
    (pos, ang, vel, invm, fext, radius, kind, vstart, vcount, material, is_large, is_fixed,
     reaction) = bodies
    pair_npts, pair_feat, pair_r = pairs_state[2], pairs_state[3], pairs_state[4]
    cf, cb, c_pair, c_slot, c_feat, c_order = contacts
    h = fparams[P_DT]
    c = fparams[P_THETA] * h
    for b in range(pos.shape[0]):
        pos[b, 0] = pos_m[b, 0] + c * vel[b, 0]
        pos[b, 1] = pos_m[b, 1] + c * vel[b, 1]
        ang[b] = ang_m[b] + c * vel[b, 2]
    reaction[:, :] = bonds[6]
    active = 0
    nc = istate[S_NCONTACTS]
    for k in range(nc):
        p = c_pair[k]
        s = c_slot[k]
        rn = cf[k, RN]
        rt = cf[k, RT]
        pair_feat[p, s] = c_feat[k]
        pair_r[p, s, 0] = rn
        pair_r[p, s, 1] = rt
        if s + 1 > pair_npts[p]:
            pair_npts[p] = s + 1
        if rn > 0.0:
            active += 1
            nx = cf[k, NX]
            ny = cf[k, NY]
            fx = (rn * nx - rt * ny) / h
            fy = (rn * ny + rt * nx) / h
            i = cb[k, 0]
            j = cb[k, 1]
            reaction[j, 0] += fx
            reaction[j, 1] += fy
            reaction[j, 2] += (rn * cf[k, RJN] + rt * cf[k, RJT]) / h
            reaction[i, 0] -= fx
            reaction[i, 1] -= fy
            reaction[i, 2] -= (rn * cf[k, RIN] + rt * cf[k, RIT]) / h
    return active


@njit(cache=True)
def _finite(pos, ang, vel):
    """False once any state value is non-finite or beyond ``RUNAWAY`` (a blow-up)."""
    for b in range(pos.shape[0]):
        for x in (pos[b, 0], pos[b, 1], ang[b], vel[b, 0], vel[b, 1], vel[b, 2]):
            if not abs(x) < RUNAWAY:
                return False
    return True


@njit(cache=True)
def run_chunk(n_steps, bodies, shapes, pairs_state, contacts, bonds, mu_table, e_table,
              fparams, iparams, istate, pos_m, ang_m, stats, tracked, rsum):
    """Run up to ``n_steps`` steps; returns (steps done, status).

    ``rsum[k]`` adds the reaction of body ``tracked[k]`` at every step done (for the
    mean force on a platen over a recording interval; empty arrays track nothing).

    Stops early with STATUS_PAIR_OVERFLOW (the step is not done; grow the pair
    arrays and call again) or STATUS_NONFINITE (after the step whose state
    became non-finite).

    ``stats[s]`` receives the step's iterations, relative impulse change,
    Coulomb residual, contact rows, active contacts, candidate pairs, whether
    the pair list was rebuilt and the interactions broken.
    """
    pos = bodies[0]
    ang = bodies[1]
    vel = bodies[2]
    invm = bodies[3]
    h = fparams[P_DT]
    theta = fparams[P_THETA]
    row = np.empty(3)
    for s in range(n_steps):
        predict(pos, ang, vel, h, theta, pos_m, ang_m)
        rebuilds = istate[S_REBUILDS]
        broke = cohesion(bonds, invm, fparams, iparams, istate, pos_m, ang_m, vel)
        status = detect(bodies, shapes, pairs_state, contacts, mu_table, e_table, fparams,
                        istate, pos_m, ang_m, iparams[I_NARROW_SKIP], iparams[I_THREADS])
        if status != STATUS_OK:
            return s, status
        solve(bodies, contacts, bonds, fparams, iparams, istate, row)
        istate[S_WATCH_ROWS] += settle_watch(bodies, shapes, pairs_state, contacts, bonds,
                                             mu_table, e_table, fparams, iparams, istate,
                                             pos_m, row)
        active = update(bodies, pairs_state, contacts, bonds, fparams, istate, pos_m, ang_m)
        istate[S_STEP] += 1
        reaction = bodies[12]
        for k in range(tracked.shape[0]):
            for d in range(3):
                rsum[k, d] += reaction[tracked[k], d]
        stats[s, ST_ITER] = row[0]
        stats[s, ST_CHANGE] = row[1]
        stats[s, ST_RESIDUAL] = row[2]
        stats[s, ST_ROWS] = istate[S_NCONTACTS]
        stats[s, ST_ACTIVE] = active
        stats[s, ST_PAIRS] = istate[S_NPAIRS]
        stats[s, ST_REBUILT] = istate[S_REBUILDS] - rebuilds
        stats[s, ST_BROKEN] = broke
        if not _finite(pos, ang, vel):
            return s + 1, STATUS_NONFINITE
    return n_steps, STATUS_OK
