"""Contact detection at the predicted configuration: the broad phase (a Verlet list
built with a cell list, :mod:`.broadphase`), the narrow phase (:mod:`.narrowphase`),
the pair bookkeeping (:mod:`.pairs`), and the step's contact rows.

Per candidate pair, :func:`detect_range` runs, in order: the skip test (a pair is not
tested while its skip bound, :func:`.pairs.skip_bound`, stays beyond the step's row
limit; with the limit at the alert distance a skipped test would have found no point,
so the rows are the same as without skipping, bit for bit), the narrow phase, the
watch test, and the rows, each point's with the contact law's lever arms and target
(:mod:`cdem.engine.laws.contact`: ``fill_row``, ``local_velocity``, ``row_target``).

Watch (``fparams[P_WATCH]`` below the alert distance, inelastic pairs): a pair whose
nearest point is farther than the watch distance gives no rows; it goes to the watch
list with its gap (or the bound, if skipped) and ``solve.settle_watch`` checks it
against the solved velocities.
"""

import numpy as np
from numba import njit, prange

from cdem.engine.detect.broadphase import max_displacement
from cdem.engine.detect.narrowphase import (
    NO_REFERENCE,
    REFERENCE_HYSTERESIS,
    disc_disc_point,
    polygon_disc_point,
    polygon_polygon_cached,
    polygon_polygon_full,
    separated_corners,
)
from cdem.engine.detect.pairs import (
    advance_odometers,
    fall_asleep,
    forget_separation,
    move_rows,
    rebuild_pairs,
    refresh_world,
    remember_full,
    remember_separation,
    rotation_lever,
    skip_bound,
    world_geometry,
    world_geometry_parallel,
)
from cdem.engine.laws.contact import fill_row, local_velocity, row_target
from cdem.engine.layout import (
    CLOCK,
    CLOCK_FLOOR,
    CLOCK_TESTS,
    FULL_INCIDENT,
    FULL_MARGIN,
    FULL_MAX_SEP,
    FULL_TRAVEL,
    FULL_TURN,
    KIND_POLYGON,
    P_ALERT,
    P_DT,
    P_REC_RATE,
    P_REC_SPEED,
    P_SKIN,
    P_THETA,
    P_WATCH,
    RIN,
    RIT,
    RJN,
    RJT,
    RN,
    RT,
    S_NARROW_TESTS,
    S_NCONTACTS,
    S_NPAIRS,
    S_NWATCH,
    S_PAIR1,
    S_PAIR2,
    S_STEP,
    STATUS_OK,
    TARGET,
)
from cdem.engine.order import group_block_order

# Narrow tests per body at or above which a step computes every polygon's world geometry
# at once instead of each tested body's (pairs.refresh_world). Measured on 2026-12-22,
# one thread, at 0d616fd: the 1000-grain contact scene (scripts/bench_contacts.py, 2.0
# tests per body, nearly every body tested) spends 0.33 ms a step on world geometry and
# pair loop with all at once (0.06 + 0.27) and 0.39 with each tested body's; before
# 0d616fd (counted references in the per-body path) the whole detection took 0.95
# against 1.45. On the quasi-static benchmark (0.16 tests per body) all at once made the
# step 1.12 times that of the per-body geometry (scripts/bench_alternate.py, c4c9891).
LAZY_WORLD_TESTS = 0.25


@njit(cache=True, inline="always")
def row_limit(e, alert, fparams):
    """The gap within which a pair's points get rows: the alert distance for an elastic
    pair, else the watch distance (when set below it)."""
    if e > 0.0 or fparams[P_WATCH] <= 0.0:
        return alert
    return min(fparams[P_WATCH], alert)


@njit(cache=True)
def detect_range(p0, p1, nc, nw, bodies, shapes, pairs_state, contacts, mu_table, e_table,
                 fparams, pos_m, ang_m, step, narrow_skip, sleep, lazy, chosen):
    """The narrow phase of pairs ``p0 .. p1`` (see the module docstring): their rows from
    row ``nc`` and their watched pairs from slot ``nw``; with ``lazy``, the world
    geometry of the bodies it tests (else :func:`detect` computed all). Returns (row end,
    watch end, narrow tests, the least floor of the sleeping pairs).

    With a non-empty ``chosen`` (``solve.settle_watch``), the pairs ``chosen[p0:p1]``
    instead (every caller passes the same argument types, an empty ``chosen`` for none:
    the function compiles once), each
    tested by a full call and given its rows, with no sleep, skip or watch test
    (``narrow_skip`` and ``sleep`` then play no part), its skip data cleared
    (``pairs.forget_separation``: tested in full at the next step).

    Per pair, the narrow phase gives up to two points within the alert distance (point,
    gap, feature id) with the pair's normal, and a lower bound ``low`` on the gap of any
    point the pair can give, now or after the bodies move, less that motion (a
    separating-axis distance less the reference face's hysteresis, or a signed
    distance); a polygon pair reuses what its last full call left while the bodies'
    motion allows (``narrowphase.polygon_polygon_cached``), every full call leaves it.
    Then each point's row (an elastic pair's only once they touch), warm-started from the
    same feature's impulse of the previous step, with the contact law's lever arms and
    target (:mod:`cdem.engine.laws.contact`).

    The narrow phase and the rows are written in this loop, not in functions it calls:
    an inlined function's array arguments are new variables, and each costs an atomic
    reference count increment and decrement at each call that Numba does not prune
    (``docs/architecture.md``); on the contact scene that made detection 2.6 times as
    dear (2026-12-22).
    """
    pairs = pairs_state.pairs
    pair_ref = pairs_state.pair_ref
    pair_npts = pairs_state.pair_npts
    pair_feat = pairs_state.pair_feat
    pair_r = pairs_state.pair_r
    pair_skip = pairs_state.pair_skip
    odometer = pairs_state.odometer
    watch = pairs_state.watch
    watch_gap = pairs_state.watch_gap
    wake = pairs_state.wake
    floor = pairs_state.floor
    clock = pairs_state.clock[CLOCK]
    material = bodies.material
    radius = bodies.radius
    is_large = bodies.is_large
    kind = bodies.kind
    vstart = bodies.vstart
    vcount = bodies.vcount
    vel = bodies.vel
    verts = shapes.verts
    normals = shapes.normals
    wverts = shapes.wverts
    wnormals = shapes.wnormals
    wstamp = shapes.wstamp
    cf = contacts.cf
    cb = contacts.cb
    c_pair = contacts.c_pair
    c_slot = contacts.c_slot
    c_feat = contacts.c_feat
    h = fparams[P_DT]
    theta = fparams[P_THETA]
    alert = fparams[P_ALERT]
    skin = fparams[P_SKIN]
    rec_rate = fparams[P_REC_RATE]
    rec_speed = fparams[P_REC_SPEED]
    tests = 0
    least_floor = np.inf
    by_choice = chosen.shape[0] > 0
    for k in range(p0, p1):
        if not by_choice:
            p = k
            if wake[p] > clock:  # asleep: its bound is beyond its limit (pairs.fall_asleep)
                if floor[p] < least_floor:
                    least_floor = floor[p]
                continue
        else:
            p = chosen[k]
        bi = pairs[p, 0]
        bj = pairs[p, 1]
        e = e_table[material[bi], material[bj]]
        limit = row_limit(e, alert, fparams)  # rows only for points within it
        if not by_choice and narrow_skip:
            bound = skip_bound(pair_skip, p, odometer, bi, bj,
                               rotation_lever(radius, bi, bj, alert, skin))
            if bound > limit:
                if bound <= alert:  # could have rows within the alert distance: watched
                    watch[nw] = p
                    watch_gap[nw] = bound
                    nw += 1
                    pair_npts[p] = 0
                if sleep and not (is_large[bi] or is_large[bj]):
                    fall_asleep(pairs_state, p, bound, limit, limit < alert)
                continue  # apart: no point within the limit, pair_npts 0 from its test
        tests += 1
        if lazy:  # the bodies' world geometry of this step (pairs.refresh_world)
            if wstamp[bi] != step and kind[bi] == KIND_POLYGON:
                refresh_world(bi, step, wstamp, vstart, vcount, verts, normals, wverts,
                              wnormals, pos_m, ang_m)
            if wstamp[bj] != step and kind[bj] == KIND_POLYGON:
                refresh_world(bj, step, wstamp, vstart, vcount, verts, normals, wverts,
                              wnormals, pos_m, ang_m)
        # The narrow phase at q_m.
        nx = ny = x0 = y0 = g0 = x1 = y1 = g1 = 0.0
        f0 = f1 = 0
        count = 0
        dx = pos_m[bj, 0] - pos_m[bi, 0]
        dy = pos_m[bj, 1] - pos_m[bi, 1]
        reach = radius[bi] + radius[bj] + alert
        if dx * dx + dy * dy > reach * reach:
            pair_ref[p] = NO_REFERENCE
            low = np.sqrt(dx * dx + dy * dy) - radius[bi] - radius[bj]
        elif kind[bi] == KIND_POLYGON and kind[bj] == KIND_POLYGON:
            scale = min(radius[bi], radius[bj])
            count = -1
            ref = pair_ref[p]
            if not by_choice and narrow_skip and pair_skip[p, FULL_INCIDENT] >= 0.0:
                turned = odometer[bi, 1] + odometer[bj, 1] - pair_skip[p, FULL_TURN]
                moved = (odometer[bi, 0] + odometer[bj, 0] - pair_skip[p, FULL_TRAVEL]
                         + rotation_lever(radius, bi, bj, alert, skin) * turned)
                (count, low, nx, ny, x0, y0, g0, f0, x1, y1, g1,
                 f1) = polygon_polygon_cached(
                    wverts, wnormals, vstart[bi], vcount[bi], vstart[bj], vcount[bj],
                    scale, alert, pair_ref[p], int(pair_skip[p, FULL_INCIDENT]),
                    pair_skip[p, FULL_MAX_SEP], pair_skip[p, FULL_MARGIN], moved, turned)
            if count < 0:
                (count, ref, low, max_sep, inc, margin, corner, nx, ny, x0, y0, g0, f0, x1,
                 y1, g1, f1) = polygon_polygon_full(wverts, wnormals, vstart[bi],
                                                    vcount[bi], vstart[bj], vcount[bj],
                                                    scale, alert, pair_ref[p])
                if corner:
                    g0, g1 = separated_corners(wverts, vstart[bi], vcount[bi], vstart[bj],
                                               vcount[bj], count, g0, g1)
                remember_full(pair_skip, p, odometer, bi, bj, max_sep, margin, inc)
            pair_ref[p] = ref
            if count == 0:  # a call with no reference face may lose the hysteresis
                low -= REFERENCE_HYSTERESIS * scale
        else:  # the disc kernels return their point as scalars (see narrowphase)
            if kind[bi] == KIND_POLYGON:
                count, low, nx, ny, x0, y0 = polygon_disc_point(
                    wverts, wnormals, vstart[bi], vcount[bi], pos_m[bj, 0], pos_m[bj, 1],
                    radius[bj], alert)
            elif kind[bj] == KIND_POLYGON:
                count, low, nx, ny, x0, y0 = polygon_disc_point(
                    wverts, wnormals, vstart[bj], vcount[bj], pos_m[bi, 0], pos_m[bi, 1],
                    radius[bi], alert)
                nx = -nx
                ny = -ny
            else:
                count, low, nx, ny, x0, y0 = disc_disc_point(
                    pos_m[bi, 0], pos_m[bi, 1], radius[bi], pos_m[bj, 0], pos_m[bj, 1],
                    radius[bj], alert)
            g0 = low
        if by_choice:
            forget_separation(pair_skip, p)  # tested in the next step, in full
        elif narrow_skip:
            remember_separation(pair_skip, p, odometer, bi, bj, low)
        if not by_choice and count > 0 and limit < alert:
            nearest = g0 if count == 1 else min(g0, g1)
            if nearest > limit:
                watch[nw] = p
                watch_gap[nw] = nearest
                nw += 1
                pair_npts[p] = 0
                continue
        # The rows.
        mu = mu_table[material[bi], material[bj]]
        kept = 0
        for s in range(count):
            g = g0 if s == 0 else g1
            if g > 0.0 and e > 0.0:
                continue  # an elastic impact is resolved once the surfaces meet
            feat = f0 if s == 0 else f1
            row = nc
            fill_row(cf, row, x0 if s == 0 else x1, y0 if s == 0 else y1, g, nx, ny,
                     pos_m[bi, 0], pos_m[bi, 1], pos_m[bj, 0], pos_m[bj, 1], mu)
            rn0 = 0.0
            rt0 = 0.0
            for q in range(pair_npts[p]):
                if pair_feat[p, q] == feat:
                    rn0 = pair_r[p, q, 0]
                    rt0 = pair_r[p, q, 1]
            un_minus = local_velocity(vel, bi, bj, nx, ny, cf[row, RIN], cf[row, RIT],
                                      cf[row, RJN], cf[row, RJT])[0]
            cf[row, TARGET] = row_target(g, e, rn0 > 0.0, un_minus, theta, h, rec_rate,
                                         rec_speed)
            cf[row, RN] = rn0
            cf[row, RT] = rt0 if mu > 0.0 else 0.0
            cb[row, 0] = bi
            cb[row, 1] = bj
            c_pair[row] = p
            c_slot[row] = kept
            c_feat[row] = feat
            kept += 1
            nc += 1
        pair_npts[p] = 0  # refilled with this step's impulses after the solve
    return nc, nw, tests, least_floor


@njit(cache=True, parallel=True)
def _narrow_parts(p1, p2, bodies, shapes, pairs_state, contacts, mu_table, e_table,
                  fparams, pos_m, ang_m, step, narrow_skip, sleep, lazy, ends, floors):
    """:func:`detect_range` on the pairs ``0 .. p1`` and ``p1 .. p2`` in parallel, the
    second writing its rows from ``2 p1`` and its watched pairs from ``p1`` (a pair
    gives at most two rows), into ``ends[0]``, ``ends[1]`` and ``floors``. (The state is
    passed on to a call: a prange body must not write through a named tuple's field,
    which Numba 0.68 loses; ``layout``.)"""
    for q in prange(2):
        p0 = 0 if q == 0 else p1
        nc, nw, tests, least = detect_range(p0, p1 if q == 0 else p2, 2 * p0, p0, bodies,
                                            shapes, pairs_state, contacts, mu_table, e_table,
                                            fparams, pos_m, ang_m, step, narrow_skip, sleep,
                                            lazy, np.empty(0, np.int64))
        ends[q, 0] = nc
        ends[q, 1] = nw
        ends[q, 2] = tests
        floors[q] = least


def _make_detect(threaded, inline=False):
    """:func:`detect` for one thread or more (``threaded``, a constant: only the kernels
    it names compile), or None: as its ``threads`` argument says. ``inline``: for
    ``step.run_chunk``, which inlines it."""

    @njit(cache=True, inline="always" if inline else "never")
    def detect(bodies, shapes, pairs_state, contacts, mu_table, e_table, fparams, istate,
               pos_m, ang_m, narrow_skip=1, threads=1, sleep=1, lazy_world=1):
        """Broad and narrow phase at the predicted configuration; fills the contact rows
        (``istate[S_NCONTACTS]``) in the Gauss-Seidel groups and block order.

        The Verlet list is rebuilt when a body has moved more than half the skin since the
        last build. The world geometry of every polygon is computed at a rebuild, and at a
        step whose previous step made at least ``LAZY_WORLD_TESTS`` narrow tests per body;
        otherwise the narrow phase computes that of the bodies it tests
        (:func:`.pairs.refresh_world`). ``lazy_world`` 0 and 2 force either way (the same
        numbers; only to check that). Returns STATUS_OK, or STATUS_PAIR_OVERFLOW
        (with ``istate[S_NEEDED]``) before anything is changed when the pair arrays are too
        small.
        """
        alert = fparams[P_ALERT]
        skin = fparams[P_SKIN]
        watch = pairs_state.watch
        watch_gap = pairs_state.watch_gap
        # One thread runs the serial twins: a parallel region costs its scheduling even then.
        par = threads > 1 if threaded is None else threaded
        step = istate[S_STEP]
        n_pairs = istate[S_NPAIRS]
        rebuild = n_pairs < 0 or 2.0 * max_displacement(pos_m, ang_m, pairs_state.ref_pos,
                                                        pairs_state.ref_ang, bodies.radius) > skin
        lazy = lazy_world == 2 or (lazy_world == 1 and pairs_state.clock[CLOCK_TESTS]
                                   < LAZY_WORLD_TESTS * pos_m.shape[0])
        if rebuild or not lazy:
            # A rebuild needs every polygon's world geometry; so does a step that tests
            # many pairs, where asking per pair costs more than computing all.
            if par:
                world_geometry_parallel(pos_m, ang_m, bodies.kind, bodies.vstart, bodies.vcount,
                                        shapes.verts, shapes.normals, shapes.wverts,
                                        shapes.wnormals, shapes.wstamp, step)
            else:
                world_geometry(pos_m, ang_m, bodies.kind, bodies.vstart, bodies.vcount,
                               shapes.verts, shapes.normals, shapes.wverts, shapes.wnormals,
                               shapes.wstamp, step)
        if rebuild:
            status = rebuild_pairs(bodies, shapes, pairs_state, alert + skin, istate, pos_m,
                                   ang_m)
            if status != STATUS_OK:
                return status
            n_pairs = istate[S_NPAIRS]
        advance_odometers(pos_m, ang_m, pairs_state.odometer, pairs_state.prev_m,
                          bodies.is_large, pairs_state.clock)
        # The pair groups of group_pairs, their rows in the same groups (the Gauss-Seidel
        # groups): the first two groups at once with more than one thread (the second's
        # rows and watched pairs then moved down after the first's, so the rows are those
        # of one serial loop, in the same order), then the third.
        p1 = istate[S_PAIR1]
        p2 = istate[S_PAIR2]
        none = np.empty(0, np.int64)  # no chosen pairs (detect_range)
        if par:
            ends = np.empty((2, 3), np.int64)
            floors = np.empty(2)
            _narrow_parts(p1, p2, bodies, shapes, pairs_state, contacts, mu_table, e_table,
                          fparams, pos_m, ang_m, step, narrow_skip, sleep, lazy, ends, floors)
            least = min(floors[0], floors[1])
            r1 = ends[0, 0]
            nw = ends[0, 1]
            count = ends[1, 0] - 2 * p1
            if count > 0 and r1 != 2 * p1:
                move_rows(contacts, 2 * p1, r1, count)
            r2 = r1 + count
            for w in range(ends[1, 1] - p1):
                watch[nw + w] = watch[p1 + w]
                watch_gap[nw + w] = watch_gap[p1 + w]
            nw += ends[1, 1] - p1
            tests = ends[0, 2] + ends[1, 2]
        else:
            zero = np.int64(0)  # not a literal: detect_range compiles once for every call
            r1, nw, tests, least = detect_range(zero, p1, zero, zero, bodies, shapes, pairs_state,
                                                contacts, mu_table, e_table, fparams, pos_m,
                                                ang_m, step, narrow_skip, sleep, lazy, none)
            r2, nw, t2, f2 = detect_range(p1, p2, r1, nw, bodies, shapes, pairs_state, contacts,
                                          mu_table, e_table, fparams, pos_m, ang_m, step,
                                          narrow_skip, sleep, lazy, none)
            tests += t2
            least = min(least, f2)
        nc, nw, t3, f3 = detect_range(p2, n_pairs, r2, nw, bodies, shapes, pairs_state, contacts,
                                      mu_table, e_table, fparams, pos_m, ang_m, step, narrow_skip,
                                      sleep, lazy, none)
        tests += t3
        pairs_state.clock[CLOCK_FLOOR] = min(least, f3)
        pairs_state.clock[CLOCK_TESTS] = tests
        group_block_order(contacts.c_order, r1, r2, nc, istate)
        istate[S_NCONTACTS] = nc
        istate[S_NWATCH] = nw
        istate[S_NARROW_TESTS] += tests
        return STATUS_OK
    return detect


detect = _make_detect(None)
DETECTS = {threaded: _make_detect(threaded, True) for threaded in (False, True)}
