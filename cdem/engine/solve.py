"""The contact problem of one step: Delassus blocks, warm start, the non-linear
Gauss-Seidel sweeps and the solver-independent Coulomb residual (docs/model.md section 4).

Each row's Delassus block ``W = H^T M^-1 H`` couples its normal and tangential
impulses; the sweeps visit the rows in the seeded block order of :mod:`.order`, each
row solved exactly by :func:`cdem.engine.laws.contact.local_coulomb_solve` with the
velocities left by the previous one. Bodies' velocities are ``vel[n, 3] = (vx, vy,
w)`` and per-degree-of-freedom inverse masses ``invm[n, 3]`` (0 for prescribed ones:
the step's effective ones, ``Bonds.invm_eff``, with implicit damping).
"""

import functools

import numpy as np
from numba import njit, prange

from cdem.engine.detect import detect_range, row_limit
from cdem.engine.detect.pairs import (
    rotation_lever,
    skip_bound,
    wake_up,
)
from cdem.engine.laws.contact import (
    coulomb_residual_row,
    delassus_block,
    delassus_inverse,
    local_coulomb_solve,
    local_velocity,
    relax,
)
from cdem.engine.layout import (
    CLOCK,
    CLOCK_FLOOR,
    I11,
    I12,
    I22,
    I_MAX_ITER,
    I_THREADS,
    ISM,
    ISP,
    IWNN,
    MU,
    NX,
    NY,
    P_ALERT,
    P_DT,
    P_RELAX,
    P_SKIN,
    P_THETA,
    P_TOL,
    RIN,
    RIT,
    RJN,
    RJT,
    RN,
    RT,
    S_GROUPS,
    S_NCONTACTS,
    S_NPAIRS,
    S_NWATCH,
    S_STEP,
    TARGET,
    WNN,
    WNT,
    WTT,
)
from cdem.engine.order import GS_BLOCK, group_block_order
from cdem.engine.twins import njit_twin

# The Coulomb residual sums its rows in this many fixed ranges (threads share them).
RESIDUAL_PARTS = 2


@njit(cache=True, inline="always")
def _delassus_row(cf, cb, k, invm):
    """The ``W`` columns of row ``k``, and their inverses (0 where undefined)."""
    i = cb[k, 0]
    j = cb[k, 1]
    wnn, wnt, wtt = delassus_block(cf[k, NX], cf[k, NY], cf[k, RIN], cf[k, RIT], cf[k, RJN],
                                   cf[k, RJT], invm[i, 0], invm[i, 1], invm[i, 2],
                                   invm[j, 0], invm[j, 1], invm[j, 2])
    cf[k, WNN] = wnn
    cf[k, WNT] = wnt
    cf[k, WTT] = wtt
    _store_inverses(cf, k, wnn, wnt, wtt)


@njit(cache=True, inline="always")
def _store_inverses(cf, k, wnn, wnt, wtt):
    iwnn, i11, i12, i22, isp, ism = delassus_inverse(wnn, wnt, wtt, cf[k, MU])
    cf[k, IWNN] = iwnn
    cf[k, I11] = i11
    cf[k, I12] = i12
    cf[k, I22] = i22
    cf[k, ISP] = isp
    cf[k, ISM] = ism


def _make_delassus(parallel):
    """The Delassus fill over the rows, in parallel or not (rows are independent)."""

    @njit_twin(parallel)
    def delassus(cf, cb, nc, invm, first=0):
        """Fill the ``W`` columns of rows ``first .. nc`` from the normals, lever arms
        and inverse masses, and ``1 / W_nn``, ``W^-1`` and ``1 / (W_nn +- mu W_nt)``
        (0 if undefined)."""
        for k in prange(first, nc):
            _delassus_row(cf, cb, k, invm)
    return delassus


delassus = _make_delassus(False)
delassus_parallel = _make_delassus(True)


@njit(cache=True)
def delassus_inverses(cf, nc, first=0):
    """``1 / W_nn``, ``W^-1`` and ``1 / (W_nn +- mu W_nt)`` of rows ``first .. nc`` (0 if
    undefined)."""
    for k in range(first, nc):
        _store_inverses(cf, k, cf[k, WNN], cf[k, WNT], cf[k, WTT])


@njit(cache=True, inline="always")
def _apply_impulse(vel, invm, i, j, nx, ny, rin, rit, rjn, rjt, drn, drt):
    px = drn * nx - drt * ny
    py = drn * ny + drt * nx
    vel[j, 0] += invm[j, 0] * px
    vel[j, 1] += invm[j, 1] * py
    vel[j, 2] += invm[j, 2] * (drn * rjn + drt * rjt)
    vel[i, 0] -= invm[i, 0] * px
    vel[i, 1] -= invm[i, 1] * py
    vel[i, 2] -= invm[i, 2] * (drn * rin + drt * rit)


@njit(cache=True)
def warm_start(cf, cb, nc, vel, invm):
    """Add the impulses already stored in the contact rows to the velocities."""
    for k in range(nc):
        if cf[k, RN] != 0.0 or cf[k, RT] != 0.0:
            _apply_impulse(vel, invm, cb[k, 0], cb[k, 1], cf[k, NX], cf[k, NY], cf[k, RIN],
                           cf[k, RIT], cf[k, RJN], cf[k, RJT], cf[k, RN], cf[k, RT])


def _make_sweep(relaxed):
    """One Gauss-Seidel pass over a range of row blocks, with (``relaxed``) or without
    the relaxation step."""

    @njit(cache=True, fastmath={"contract"})
    def sweep(cf, cb, block_start, b_lo, b_hi, row_end, vel, invm, omega):
        """Local solves of the rows of blocks ``b_lo .. b_hi`` (block ``b``: rows
        ``block_start[b] ..`` up to ``GS_BLOCK`` of them, before ``row_end``), each
        with the velocities left by the previous one. Returns ``(sum |dr|^2,
        sum |r|^2)``."""
        sum_dr2 = 0.0
        sum_r2 = 0.0
        for b in range(b_lo, b_hi):
            first = block_start[b]
            for k in range(first, min(first + GS_BLOCK, row_end)):
                i = cb[k, 0]
                j = cb[k, 1]
                nx = cf[k, NX]
                ny = cf[k, NY]
                rin = cf[k, RIN]
                rit = cf[k, RIT]
                rjn = cf[k, RJN]
                rjt = cf[k, RJT]
                rn0 = cf[k, RN]
                rt0 = cf[k, RT]
                un, ut = local_velocity(vel, i, j, nx, ny, rin, rit, rjn, rjt)
                rn, rt = local_coulomb_solve(cf, k, un - cf[k, TARGET], ut)
                if relaxed:  # a compile-time constant: plain sweeps carry no branch
                    rn, rt = relax(rn0, rt0, rn, rt, omega, cf[k, MU])
                drn = rn - rn0
                drt = rt - rt0
                _apply_impulse(vel, invm, i, j, nx, ny, rin, rit, rjn, rjt, drn, drt)
                cf[k, RN] = rn
                cf[k, RT] = rt
                sum_dr2 += drn * drn + drt * drt
                sum_r2 += rn * rn + rt * rt
        return sum_dr2, sum_r2
    return sweep


_sweep = _make_sweep(False)
_sweep_relaxed = _make_sweep(True)


def make_gauss_seidel(relaxed, parallel, sweep=None):
    """The Gauss-Seidel kernel: relaxed or not, its two independent row groups in
    parallel or one after the other (the same numbers either way). ``sweep``: the pass
    over a range of row blocks (default the 2D one; ``solve3d`` passes its own, so both
    dimensions share this driver)."""
    if sweep is None:
        sweep = _sweep_relaxed if relaxed else _sweep

    @njit_twin(parallel)
    def gauss_seidel(cf, cb, nc, block_start, groups, vel, invm, tol, max_iter, omega):
        """Non-linear Gauss-Seidel sweeps until the relative impulse change < tol.

        ``omega`` relaxes each local solve (1: plain Gauss-Seidel): the new impulse
        is ``r0 + omega (r_local - r0)`` projected back on the friction cone (a
        convex combination of two admissible impulses needs no projection when
        ``omega <= 1``; over-relaxation can leave the cone). The converged point is
        the same: at a fixed point ``r_local = r0`` whatever ``omega``.

        Row groups (``groups = (r1, r2, nb1, nb2, nb3)``): rows ``0 .. r1`` and
        ``r1 .. r2`` touch disjoint sets of moving bodies, so a sweep visits the two
        at once (with ``parallel``) and then the rows ``r2 .. nc``; the result is that
        of visiting them one group after the other. Each group is visited in blocks
        of ``GS_BLOCK`` rows, in the order of ``block_start`` (``nb1``, ``nb2``,
        ``nb3`` blocks per group, see ``order.group_block_order``). One group
        holding every row: ``groups = (nc, nc, n_blocks, 0, 0)``.

        Convergence (LMGC90's quadratic norm): ``sqrt(sum |dr|^2 / sum |r|^2)``
        over one sweep, the groups' sums added in order. ``vel`` must hold the free
        velocity plus the effect of the impulses in ``cf``; it is updated in place.
        Returns (sweeps, change).
        """
        r1 = groups[0]
        r2 = groups[1]
        nb1 = groups[2]
        nb12 = nb1 + groups[3]
        nb123 = nb12 + groups[4]
        sums = np.zeros((3, 2))
        zero = np.int64(0)  # not a literal: each sweep compiles once
        change = 0.0
        it = 0
        while it < max_iter:
            it += 1
            for q in prange(2):
                if q == 0:
                    d, r = sweep(cf, cb, block_start, zero, nb1, r1, vel, invm, omega)
                else:
                    d, r = sweep(cf, cb, block_start, nb1, nb12, r2, vel, invm, omega)
                sums[q, 0] = d
                sums[q, 1] = r
            sums[2, 0], sums[2, 1] = sweep(cf, cb, block_start, nb12, nb123, nc, vel, invm,
                                           omega)
            sum_dr2 = sums[0, 0] + sums[1, 0] + sums[2, 0]
            sum_r2 = sums[0, 1] + sums[1, 1] + sums[2, 1]
            if sum_r2 > 0.0:
                change = np.sqrt(sum_dr2 / sum_r2)
            else:
                change = 0.0
            if change < tol:
                break
        return it, change
    return gauss_seidel


# Plain Gauss-Seidel (``omega`` ignored) and its relaxed variant, compiled apart so that
# a plain solve carries no cost, nor any change of its arithmetic, for the option; each
# with a parallel twin for CDEM_THREADS > 1.
gauss_seidel = make_gauss_seidel(False, False)
gauss_seidel_relaxed = make_gauss_seidel(True, False)
gauss_seidel_parallel = make_gauss_seidel(False, True)
gauss_seidel_relaxed_parallel = make_gauss_seidel(True, True)


@njit(cache=True)
def _residual_sums(cf, cb, k0, k1, vel):
    """``(sum res^2, sum |r|^2)`` of :func:`coulomb_residual` over rows ``k0 .. k1``."""
    sum_res2 = 0.0
    sum_r2 = 0.0
    for k in range(k0, k1):
        i = cb[k, 0]
        j = cb[k, 1]
        un, ut = local_velocity(vel, i, j, cf[k, NX], cf[k, NY], cf[k, RIN], cf[k, RIT],
                                 cf[k, RJN], cf[k, RJT])
        rn = cf[k, RN]
        rt = cf[k, RT]
        sum_res2 += coulomb_residual_row(rn, rt, un - cf[k, TARGET], ut, cf[k, MU], cf[k, IWNN])
        sum_r2 += rn * rn + rt * rt
    return sum_res2, sum_r2


def make_coulomb_residual(parallel, residual_sums=None):
    """The residual over ``RESIDUAL_PARTS`` fixed row ranges, summed in order: the same
    number on one thread or several. ``residual_sums``: the rows' sums (default the 2D
    :func:`_residual_sums`; ``solve3d`` passes its own)."""
    if residual_sums is None:
        residual_sums = _residual_sums

    @njit_twin(parallel)
    def coulomb_residual(cf, cb, nc, vel):
        """Solver-independent residual of the contact law at the final velocities.

        Per contact, the natural map of the Coulomb complementarity with De
        Saxce's modified velocity ``u~ = (u_n - target + mu |u_t|, u_t)``:
        ``res = |r - P_K(r - rho u~)|`` with ``rho = 1 / W_nn`` and ``K`` the
        friction cone (``rho = 0`` for a contact no body can move along).
        Returns ``sqrt(sum res^2) / sqrt(sum |r|^2)`` (0 when no impulse), so
        solvers compare on the same footing.
        """
        sums = np.empty((RESIDUAL_PARTS, 2))
        for q in prange(RESIDUAL_PARTS):
            sums[q, 0], sums[q, 1] = residual_sums(cf, cb, q * nc // RESIDUAL_PARTS,
                                                   (q + 1) * nc // RESIDUAL_PARTS, vel)
        sum_res2 = 0.0
        sum_r2 = 0.0
        for q in range(RESIDUAL_PARTS):
            sum_res2 += sums[q, 0]
            sum_r2 += sums[q, 1]
        if sum_r2 == 0.0:
            return 0.0
        return np.sqrt(sum_res2 / sum_r2)
    return coulomb_residual


coulomb_residual = make_coulomb_residual(False)
coulomb_residual_parallel = make_coulomb_residual(True)


@functools.cache
def _make_residual(threaded):
    """:func:`residual` for one thread or more (``threaded``, a constant: only its kernel
    compiles), or None: as ``iparams[I_THREADS]`` says."""

    @njit(cache=True)
    def residual(cf, cb, nc, vel, iparams):
        """:func:`coulomb_residual`, on the threads ``iparams[I_THREADS]`` says."""
        par = iparams[I_THREADS] > 1 if threaded is None else threaded
        if par:
            return coulomb_residual_parallel(cf, cb, nc, vel)
        return coulomb_residual(cf, cb, nc, vel)
    return residual


@functools.cache
def _make_run_gauss_seidel(threaded, relaxed):
    """:func:`run_gauss_seidel` for one thread or more and plain or relaxed sweeps, each a
    constant (only the kernel they name compiles), or None: as ``iparams[I_THREADS]`` and
    ``fparams[P_RELAX]`` say."""
    plain_sweeps = None if relaxed is None else not relaxed  # a constant the branch reads

    @njit(cache=True)
    def run_gauss_seidel(cf, cb, nc, c_order, vel, invm, fparams, iparams, istate):
        """Plain Gauss-Seidel, or the relaxed kernel when ``solver.relaxation`` is not 1, on
        the row groups of ``istate`` (their first two at once with more than one thread)."""
        omega = fparams[P_RELAX]
        groups = istate[S_GROUPS:S_GROUPS + 5]
        tol = fparams[P_TOL]
        max_iter = iparams[I_MAX_ITER]
        par = iparams[I_THREADS] > 1 if threaded is None else threaded
        plain = omega == 1.0 if plain_sweeps is None else plain_sweeps
        if par:
            if plain:
                return gauss_seidel_parallel(cf, cb, nc, c_order, groups, vel, invm, tol,
                                             max_iter, 1.0)
            return gauss_seidel_relaxed_parallel(cf, cb, nc, c_order, groups, vel, invm, tol,
                                                 max_iter, omega)
        if plain:
            return gauss_seidel(cf, cb, nc, c_order, groups, vel, invm, tol, max_iter, 1.0)
        return gauss_seidel_relaxed(cf, cb, nc, c_order, groups, vel, invm, tol, max_iter,
                                    omega)
    return run_gauss_seidel


residual = _make_residual(None)
run_gauss_seidel = _make_run_gauss_seidel(None, None)


def _make_free_velocity(parallel):
    @njit_twin(parallel)
    def free_velocity(vel, invm, fext, fcoh, h):
        """v_free = v_n + h M^-1 (F_ext + F_coh) (``invm`` is 0 on prescribed motions)."""
        for b in prange(vel.shape[0]):
            for d in range(3):
                vel[b, d] += h * invm[b, d] * (fext[b, d] + fcoh[b, d])
    return free_velocity


free_velocity = _make_free_velocity(False)
free_velocity_parallel = _make_free_velocity(True)


def _make_solve(threaded, relaxed, inline=False):
    """:func:`solve` for one thread or more and plain or relaxed sweeps, each a constant
    (only the kernels they name compile), or None: as ``iparams`` and ``fparams`` say.
    ``inline``: for ``step.run_chunk``, which inlines it."""
    run_gs = _make_run_gauss_seidel(threaded, relaxed)
    res = _make_residual(threaded)

    @njit(cache=True, inline="always" if inline else "never")
    def solve(bodies, contacts, bonds, fparams, iparams, istate, stats_row):
        """Free velocity, warm start, Gauss-Seidel and the residual of one step.

        The mass matrix is the step's effective one (``bonds.invm_eff``: the body masses,
        plus each body's own dashpot under implicit damping).
        """
        vel = bodies.vel
        invm = bonds.invm_eff
        cf = contacts.cf
        cb = contacts.cb
        nc = istate[S_NCONTACTS]
        par = iparams[I_THREADS] > 1 if threaded is None else threaded
        if par:  # the parallel twins: the same numbers
            free_velocity_parallel(vel, invm, bodies.fext, bonds.fcoh, fparams[P_DT])
            delassus_parallel(cf, cb, nc, invm)
        else:
            free_velocity(vel, invm, bodies.fext, bonds.fcoh, fparams[P_DT])
            delassus(cf, cb, nc, invm, np.int64(0))
        warm_start(cf, cb, nc, vel, invm)
        iters, change = run_gs(cf, cb, nc, contacts.c_order, vel, invm, fparams, iparams,
                               istate)
        stats_row[0] = iters
        stats_row[1] = change
        stats_row[2] = res(cf, cb, nc, vel, iparams)
    return solve


solve = _make_solve(None, None)


@njit(cache=True, inline="always")
def _pair_speed(vel, radius, alert, bi, bj):
    """A bound on how fast a point of pair ``(bi, bj)`` can close its gap."""
    return (np.sqrt(vel[bi, 0] ** 2 + vel[bi, 1] ** 2)
            + np.sqrt(vel[bj, 0] ** 2 + vel[bj, 1] ** 2)
            + abs(vel[bi, 2]) * (radius[bi] + alert)
            + abs(vel[bj, 2]) * (radius[bj] + alert))


# The sleeping pairs' watch check is made with this relative margin on the speed bound
# (twice a grain's, against the sum of the pair's four terms: a few ulps).
SLEEP_SPEED_MARGIN = 1e-6


@njit(cache=True)
def _grain_speed(vel, radius, is_large, alert):
    """Twice the largest :func:`_pair_speed` term of a grain (no large body): a bound on
    any grain pair's speed."""
    top = 0.0
    for b in range(vel.shape[0]):
        if not is_large[b]:
            top = max(top, np.sqrt(vel[b, 0] ** 2 + vel[b, 1] ** 2)
                      + abs(vel[b, 2]) * (radius[b] + alert))
    return 2.0 * top


@njit(cache=True)
def _wake_watched(bodies, pairs_state, e_table, fparams, istate, n_pairs):
    """The watch list with the sleeping pairs in it: the list the loop without sleeping
    pairs would have made (pairs in list order, each sleeping pair that its skip bound
    puts in the watch band with that bound as its gap), so the check goes on as there.
    Returns the new length."""
    pairs = pairs_state.pairs
    watch = pairs_state.watch
    watch_gap = pairs_state.watch_gap
    clock = pairs_state.clock[CLOCK]
    alert = fparams[P_ALERT]
    skin = fparams[P_SKIN]
    nw = istate[S_NWATCH]
    merged = np.empty(nw + n_pairs, np.int64)
    gaps = np.empty(nw + n_pairs)
    k = 0
    out = 0
    for p in range(n_pairs):
        if k < nw and watch[k] == p:
            merged[out] = p
            gaps[out] = watch_gap[k]
            out += 1
            k += 1
        elif pairs_state.wake[p] > clock and pairs_state.floor[p] < np.inf:
            bi = pairs[p, 0]
            bj = pairs[p, 1]
            limit = row_limit(e_table[bodies.material[bi], bodies.material[bj]], alert,
                              fparams)
            bound = skip_bound(pairs_state.pair_skip, p, pairs_state.odometer, bi, bj,
                               rotation_lever(bodies.radius, bi, bj, alert, skin))
            if limit < bound <= alert:
                merged[out] = p
                gaps[out] = bound
                out += 1
    for k in range(out):  # a loop, not an array copy (no shape-error path to compile)
        watch[k] = merged[k]
        watch_gap[k] = gaps[k]
    istate[S_NWATCH] = out
    pairs_state.clock[CLOCK_FLOOR] = np.inf  # all in the list now
    return out


def _make_settle_watch(threaded, relaxed, inline=False):
    """:func:`settle_watch` for one thread or more and plain or relaxed sweeps, each a
    constant (only the kernels they name compile), or None: as ``iparams`` and
    ``fparams`` say. ``inline``: for ``step.run_chunk``, which inlines it."""
    run_gs = _make_run_gauss_seidel(threaded, relaxed)
    res = _make_residual(threaded)

    @njit(cache=True, inline="always" if inline else "never")
    def settle_watch(bodies, shapes, pairs_state, contacts, bonds, mu_table, e_table, fparams,
                     iparams, istate, pos_m, ang_m, stats_row):
        """Check the watched pairs against the solved velocities; give rows to any
        that could have closed in the step, and solve again until none can.

        A watched pair's rows would have a target ``-g / (theta h)`` with ``g`` at
        least its watch gap. Its normal velocity is at most ``|v_i| + |v_j| +
        |omega_i| (R_i + alert) + |omega_j| (R_j + alert)``; while ``theta h`` times
        that is below the gap, the rows would carry no impulse, and the solution
        without them solves the problem with them. The sleeping pairs (``detect.pairs``)
        are checked at once: their watch gaps are at least their least floor less twice
        the motion clock, and their speeds at most :func:`_grain_speed`; when that check
        fails, they join the list (:func:`_wake_watched`). Returns the rows added.
        """
        nw = istate[S_NWATCH]
        if nw == 0 and pairs_state.clock[CLOCK_FLOOR] == np.inf:
            return 0
        pairs = pairs_state.pairs
        watch = pairs_state.watch
        watch_gap = pairs_state.watch_gap
        vel = bodies.vel
        radius = bodies.radius
        cf = contacts.cf
        cb = contacts.cb
        h = fparams[P_DT]
        theta = fparams[P_THETA]
        alert = fparams[P_ALERT]
        invm_eff = bonds.invm_eff  # the step's effective inverse masses, as in solve
        added = 0
        while True:
            least = pairs_state.clock[CLOCK_FLOOR]
            if least < np.inf:
                lower = least - 2.0 * pairs_state.clock[CLOCK]  # the sleeping pairs' least gap
                speed = _grain_speed(vel, radius, bodies.is_large, alert)
                if theta * h * speed * (1.0 + SLEEP_SPEED_MARGIN) >= lower:
                    nw = _wake_watched(bodies, pairs_state, e_table, fparams, istate,
                                       istate[S_NPAIRS])
            nc0 = istate[S_NCONTACTS]
            nc = nc0
            chosen = np.empty(0, np.int64)
            zero = np.int64(0)  # not literals: detect_range compiles once for the watch
            n_chosen = zero
            for w in range(nw):
                if watch_gap[w] == np.inf:
                    continue  # already given its rows
                p = watch[w]
                speed = _pair_speed(vel, radius, alert, pairs[p, 0], pairs[p, 1])
                if theta * h * speed * (1.0 + 1e-9) < watch_gap[w]:
                    continue
                watch_gap[w] = np.inf
                wake_up(pairs_state, p)
                if n_chosen == 0:
                    chosen = np.empty(nw - w, np.int64)
                chosen[n_chosen] = p
                n_chosen += 1
            if n_chosen > 0:  # their rows, as detection gives them (each pair in full; lazy
                # world geometry on, as a runtime bool: detect_range's argument types are
                # detect's, so it compiles once)
                nc = detect_range(zero, n_chosen, nc0, zero, bodies, shapes, pairs_state,
                                  contacts, mu_table, e_table, fparams, pos_m, ang_m,
                                  istate[S_STEP], zero, zero, n_chosen > 0, chosen)[0]
            if nc == nc0:
                return added
            added += nc - nc0
            istate[S_NCONTACTS] = nc
            delassus(cf, cb, nc, invm_eff, nc0)  # the new rows start with no impulse
            # The new rows join the third group (they may touch bodies of both halves).
            group_block_order(contacts.c_order, istate[S_GROUPS], istate[S_GROUPS + 1], nc,
                              istate)
            iters, change = run_gs(cf, cb, nc, contacts.c_order, vel, invm_eff, fparams,
                                   iparams, istate)
            stats_row[0] += iters
            stats_row[1] = change
            stats_row[2] = res(cf, cb, nc, vel, iparams)
    return settle_watch


settle_watch = _make_settle_watch(None, None)
# The variants a scene steps with (step.run_chunk_for): (threaded, relaxed).
SOLVES = {(th, rel): _make_solve(th, rel, True) for th in (False, True)
          for rel in (False, True)}
SETTLE_WATCHES = {(th, rel): _make_settle_watch(th, rel, True) for th in (False, True)
                  for rel in (False, True)}
