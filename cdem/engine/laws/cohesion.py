"""Cohesive interactions: breakable spring-dashpots between cohesion points (2D).

Interaction ``k`` joins a point fixed on body ``i`` (body-frame offset ``a_i``)
to a point fixed on body ``j`` (offset ``a_j``). At the predicted configuration
(docs/model.md section 3) ``p = x_i + R(theta_i) a_i``, ``q = x_j + R(theta_j) a_j``
and ``d = q - p``. The relative displacement (docs/model.md section 5.4):

- objective (co-rotational, default): with the pair's mean rotation since
  bonding ``phi = ((theta_i - theta_i0) + (theta_j - theta_j0)) / 2``,
  ``Delta = R(-phi) d - l0 n0``, normal and tangent ``n = R(phi) n0``,
  ``t = R(phi) t0``; the relative velocity is taken against the pair's mean
  spin ``w = (w_i + w_j) / 2``: ``U = (v_q - v_p) - w x d``;
- paper (LMGC90's): ``Delta = d - l0 n0``, ``n = d / |d|``, ``U = v_q - v_p``;
  since ``n`` turns with ``d``, the force that derives from the energy
  ``(kn Delta_n^2 + kt Delta_t^2) / 2`` has the extra tangential term
  ``-(kn - kt) Delta_n Delta_t / |d|`` (the form is consistent, its forces an energy's
  gradient, with that term only: docs/model.md section 5.5; validation's energy test
  checks it).

Force on ``j`` at ``q`` (the opposite on ``i`` at ``p``)::

    F = -(kn Delta_n + cn U_n) n - (kt Delta_t + ct U_t) t

Torques: the lever arms ``R a_i``, ``R a_j``, and for the objective form the
extra ``-(1/2) d x F`` on each body, which makes the force the gradient of an
energy invariant under rigid rotation of the pair (derivation in the docstring
of :func:`cohesive_forces`). Breakage (irreversible, per interaction): tension
when ``Delta_n > dn_max``, shear when ``|Delta_t| > dt_max``; a broken
interaction exerts no force from that step on.

Arrays: ``bb[nb, 2]`` body indices; ``bf[nb, N_BOND_FIELDS]`` the constant
rows (columns below, read-only during a run); ``b_state[nb]`` 0 alive, 1 broken
in tension, 2 broken in shear; ``b_event[nb, 0:3]`` breakage step and position;
``bout[nb, N_BOND_OUT]`` the state of the last step (Delta_n, Delta_t, F_n, F_t,
current normal), filled on demand (:func:`interaction_state`) and at breakage;
``acc[COHESION_PARTS, n, 3]`` per-part body force accumulators. Bodies are read
from ``bpk[n, 8]`` (x, y, cos and sin of half the angle, vx, vy, w), one cache
line per body, packed once per step.
"""
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from cdem.args import Bound, check_fields, finite_scalar
from cdem.engine.layout import (
    A3I,
    A3J,
    AIX,
    AIY,
    AJX,
    AJY,
    ALIVE,
    BROKEN_SHEAR,
    BROKEN_TENSION,
    CB0,
    CN,
    CT,
    DELTA_N,
    DELTA_T,
    DN_MAX,
    DT_MAX,
    EV_STEP,
    EV_X,
    EV_Y,
    EV_Z,
    FN,
    FT,
    FX3,
    I_BOND_MODE,
    I_IMPLICIT_DAMPING,
    I_THREADS,
    KN,
    KT,
    L0,
    MODE_OBJECTIVE,
    N0X,
    N0Y,
    N03,
    N_BOND3_FIELDS,
    N_BOND_FIELDS,
    N_PTS3,
    NXC,
    NXC3,
    NYC,
    P_DT,
    QI0,
    QJ0,
    S_BROKEN,
    S_DAMP_DIRTY,
    S_STEP,
    SB0,
)
from cdem.engine.rigid3d import quat_matrix
from cdem.engine.twins import njit_twin


@njit(cache=True, inline="always")
def _rot(c, s, x, y):
    return c * x - s * y, s * x + c * y


@njit(cache=True, inline="always", fastmath={"contract"})
def _rotated_offsets(bpk, rows, k, i, j):
    """The half-angle cosines and sines of bodies ``i`` and ``j`` and the offsets of row
    ``k`` rotated into the world frame: (chi, shi, chj, shj, aix, aiy, ajx, ajy)."""
    chi = bpk[i, 2]
    shi = bpk[i, 3]
    chj = bpk[j, 2]
    shj = bpk[j, 3]
    ci = chi * chi - shi * shi
    si = 2.0 * shi * chi
    cj = chj * chj - shj * shj
    sj = 2.0 * shj * chj
    aix, aiy = _rot(ci, si, rows[k, AIX], rows[k, AIY])
    ajx, ajy = _rot(cj, sj, rows[k, AJX], rows[k, AJY])
    return chi, shi, chj, shj, aix, aiy, ajx, ajy


@njit(cache=True, inline="always", fastmath={"contract"})
def _objective_normal(chi, shi, chj, shj, rows, k):
    """The objective form's normal ``R(phi) n0``, ``phi = theta_i / 2 + theta_j / 2 -
    beta`` (beta the mean bonding angle, row ``k``)."""
    cs = chi * chj - shi * shj
    ss = shi * chj + chi * shj
    cb0 = rows[k, CB0]
    sb0 = rows[k, SB0]
    cp = cs * cb0 + ss * sb0
    sp = ss * cb0 - cs * sb0
    return _rot(cp, sp, rows[k, N0X], rows[k, N0Y])


def _make_pack_bodies(parallel):
    """The bodies' packing over the bodies, in parallel or not (the same numbers)."""

    @njit_twin(parallel)
    def pack_bodies(pos, ang, vel, bpk):
        """``bpk[b] = (x, y, cos(theta / 2), sin(theta / 2), vx, vy, w)``: one sincos a body."""
        for b in prange(pos.shape[0]):
            bpk[b, 0] = pos[b, 0]
            bpk[b, 1] = pos[b, 1]
            bpk[b, 2] = np.cos(0.5 * ang[b])
            bpk[b, 3] = np.sin(0.5 * ang[b])
            bpk[b, 4] = vel[b, 0]
            bpk[b, 5] = vel[b, 1]
            bpk[b, 6] = vel[b, 2]
    return pack_bodies


pack_bodies = _make_pack_bodies(False)
pack_bodies_parallel = _make_pack_bodies(True)


def _make_cohesive_forces(parallel):
    """The per-interaction pass, its fixed parts run in parallel or one after the other
    (the same numbers: each part sums into its own accumulator)."""

    @njit_twin(parallel, fastmath={"contract"})
    def cohesive_forces(bpk, bb, bf, b_state, bout, acc, mode, damping_scale, step, b_event):
        """Forces and torques of every alive interaction at the packed configuration
        ``bpk``, added straight into per-part body accumulators ``acc[part, body, 3]``.

        The interactions are split into ``acc.shape[0]`` fixed parts (consecutive
        ranges), run in parallel, each summing into its own accumulator; :func:`sum_parts`
        then adds the parts in a fixed order, so the result does not depend on the
        number of threads. The rotations ``R(theta)`` and ``R(phi)`` follow from the
        half-angle cosines and sines by products (no trigonometry per interaction).
        Interactions past a threshold break (``b_state``; ``b_event[k] = (step, x, y)``
        at the midpoint; ``bout[k]`` keeps their state at breakage, with zero force) and
        exert no force from this step on. The state of the alive ones is not stored
        each step: :func:`interaction_state` recomputes it from ``bpk`` on demand.
        ``damping_scale`` (0 or 1) switches the dashpots off or on. Returns the number
        broken in this call.

        Objective torques: the energy ``E = (1/2) Delta . K Delta`` with
        ``Delta = R(-phi) d - l0 n0`` depends on ``theta_j`` through ``d`` (lever
        ``R a_j``) and through ``phi`` (weight 1/2); ``dE/dphi = d x F_j``, so body
        ``j`` gets ``(R a_j) x F_j - (1/2) d x F_j`` and body ``i`` gets
        ``-(R a_i) x F_j - (1/2) d x F_j``. Forces and torques then sum to zero
        about any point: momentum and angular momentum are conserved.
        """
        nb = bb.shape[0]
        n_parts = acc.shape[0]
        broke = 0
        for part in prange(n_parts):
            a = acc[part]
            a[:, :] = 0.0
            for k in range(part * nb // n_parts, (part + 1) * nb // n_parts):
                if b_state[k] != ALIVE:
                    continue
                i = bb[k, 0]
                j = bb[k, 1]
                dn, dt, nx, ny, fn, ft, fx, fy, tqi, tqj, mx, my = _interaction(
                    bpk, bf, k, i, j, mode, damping_scale)
                if breaks(dn, dt, bf[k, DN_MAX], bf[k, DT_MAX]):
                    _record_breakage(k, dn, dt, bf[k, DN_MAX], nx, ny, bpk[i, 0] + mx,
                                     bpk[i, 1] + my, step, b_state, b_event, bout)
                    broke += 1
                    continue
                a[i, 0] -= fx
                a[i, 1] -= fy
                a[i, 2] += tqi
                a[j, 0] += fx
                a[j, 1] += fy
                a[j, 2] += tqj
        return broke
    return cohesive_forces


cohesive_forces = _make_cohesive_forces(False)
cohesive_forces_parallel = _make_cohesive_forces(True)


@njit(cache=True, inline="always", fastmath={"contract"})
def _unit_common(bpk, bp, q, i, j, damping_scale):
    """What the two interactions of unit ``q`` (objective form) share, from the unit's
    row ``bp[q]`` (the first interaction's offsets; the mirror's are their negatives,
    as ``bond_rows`` builds them): the normal, the rotated offsets of the first, and
    the stretch and rate split into a common part and the part that changes sign.

    The centre separation ``D = x_j - x_i`` and the rotated offsets ``E = R a_j - R
    a_i`` give ``d = D + sign E``, ``Delta = (D - l0 n) + sign E``: rounding of the
    order of the pair's size, not of the coordinates (``_interaction`` forms ``x_j + R
    a_j - x_i - R a_i``, whose rounding is 1e-10 of ``Delta`` at coordinates of 100).
    """
    chi, shi, chj, shj, aix, aiy, ajx, ajy = _rotated_offsets(bpk, bp, q, i, j)
    nx, ny = _objective_normal(chi, shi, chj, shj, bp, q)
    tx = -ny
    ty = nx
    ddx = bpk[j, 0] - bpk[i, 0]
    ddy = bpk[j, 1] - bpk[i, 1]
    ex = ajx - aix
    ey = ajy - aiy
    wi = bpk[i, 6]
    wj = bpk[j, 6]
    spin = 0.5 * (wi + wj)
    # Relative velocity of the points less the pair's mean spin: (v_j - v_i) + (w_j x
    # R a_j - w_i x R a_i) - spin x d, split as for d.
    vx = (bpk[j, 4] - bpk[i, 4]) + spin * ddy
    vy = (bpk[j, 5] - bpk[i, 5]) - spin * ddx
    wx = (wi * aiy - wj * ajy) + spin * ey
    wy = (wj * ajx - wi * aix) - spin * ex
    l0 = bp[q, L0]
    bx = ddx - l0 * nx
    by = ddy - l0 * ny
    return (nx, ny, aix, aiy, ajx, ajy, ddx, ddy, ex, ey,
            bx * nx + by * ny, ex * nx + ey * ny, bx * tx + by * ty, ex * tx + ey * ty,
            vx * nx + vy * ny, wx * nx + wy * ny, vx * tx + vy * ty, wx * tx + wy * ty)


@njit(cache=True, inline="always", fastmath={"contract"})
def _unit_sign(common, sign, kn, kt, cn, ct):
    """The interaction of sign ``sign`` (+1: the unit's first, -1: its mirror) from
    :func:`_unit_common`. Returns ``(Delta_n, Delta_t, F_n, F_t, F_x, F_y, torque_i,
    torque_j, m_x, m_y)`` as :func:`_interaction` (force on ``j``, midpoint ``m``
    relative to the centre of ``i``)."""
    (nx, ny, aix, aiy, ajx, ajy, ddx, ddy, ex, ey, dn0, dn1, dt0, dt1, un0, un1, ut0,
     ut1) = common
    delta_n = dn0 + sign * dn1
    delta_t = dt0 + sign * dt1
    fn = -(kn * delta_n + cn * (un0 + sign * un1))
    ft = -(kt * delta_t + ct * (ut0 + sign * ut1))
    fx = fn * nx - ft * ny
    fy = fn * ny + ft * nx
    dx = ddx + sign * ex
    dy = ddy + sign * ey
    extra = -0.5 * (dx * fy - dy * fx)
    tqj = sign * (ajx * fy - ajy * fx) + extra
    tqi = -sign * (aix * fy - aiy * fx) + extra
    return (delta_n, delta_t, fn, ft, fx, fy, tqi, tqj, sign * aix + 0.5 * dx,
            sign * aiy + 0.5 * dy)


@njit(cache=True, inline="always", fastmath={"contract"})
def _interaction(bpk, bf, k, i, j, mode, damping_scale):
    """Interaction ``k`` between bodies ``i`` and ``j`` at the packed configuration.

    Returns ``(Delta_n, Delta_t, n_x, n_y, F_n, F_t, F_x, F_y, torque_i, torque_j,
    m_x, m_y)``: the force ``F`` is on ``j`` (its opposite on ``i``), ``m`` the
    midpoint of the two cohesion points relative to the centre of ``i``. The
    objective form is the unit law (:func:`_unit_common`, :func:`_unit_sign`) of an
    interaction on its own; the paper's is written here.
    """
    if mode == MODE_OBJECTIVE:
        common = _unit_common(bpk, bf, k, i, j, damping_scale)
        dn, dt, fn, ft, fx, fy, tqi, tqj, mx, my = _unit_sign(
            common, 1.0, bf[k, KN], bf[k, KT], damping_scale * bf[k, CN],
            damping_scale * bf[k, CT])
        return dn, dt, common[0], common[1], fn, ft, fx, fy, tqi, tqj, mx, my
    _, _, _, _, aix, aiy, ajx, ajy = _rotated_offsets(bpk, bf, k, i, j)
    dx = bpk[j, 0] + ajx - bpk[i, 0] - aix
    dy = bpk[j, 1] + ajy - bpk[i, 1] - aiy
    # Relative velocity of the points: v + w x a, with w x a = w (-a_y, a_x).
    wi = bpk[i, 6]
    wj = bpk[j, 6]
    ux = bpk[j, 4] - wj * ajy - bpk[i, 4] + wi * aiy
    uy = bpk[j, 5] + wj * ajx - bpk[i, 5] - wi * aix
    dist = np.sqrt(dx * dx + dy * dy)
    nx = dx / dist
    ny = dy / dist
    ex = dx - bf[k, L0] * bf[k, N0X]
    ey = dy - bf[k, L0] * bf[k, N0Y]
    inv_dist = 1.0 / dist
    tx = -ny
    ty = nx
    delta_n = ex * nx + ey * ny
    delta_t = ex * tx + ey * ty
    un = ux * nx + uy * ny
    ut = ux * tx + uy * ty
    fn = -(bf[k, KN] * delta_n + damping_scale * bf[k, CN] * un)
    ft = -(bf[k, KT] * delta_t + damping_scale * bf[k, CT] * ut)
    # n turns with d: the gradient of (kn Dn^2 + kt Dt^2) / 2 has this extra
    # tangential term, without which the form is not conservative for kn != kt.
    ft -= (bf[k, KN] - bf[k, KT]) * delta_n * delta_t * inv_dist
    fx = fn * nx + ft * tx
    fy = fn * ny + ft * ty
    tqj = ajx * fy - ajy * fx
    tqi = -(aix * fy - aiy * fx)
    return (delta_n, delta_t, nx, ny, fn, ft, fx, fy, tqi, tqj, aix + 0.5 * dx,
            aiy + 0.5 * dy)


@njit(cache=True, inline="always")
def breaks(dn, dt, dn_max, dt_max):
    """The breakage criterion (docs/model.md section 5.6): tension beyond ``dn_max`` (never in
    compression) or shear beyond ``dt_max`` either way."""
    return dn > dn_max or abs(dt) > dt_max


@njit(cache=True)
def _record_breakage(k, dn, dt, dn_max, nx, ny, x, y, step, b_state, b_event, bout):
    """Interaction ``k`` breaks now: its mode, event (step, midpoint) and state at
    breakage, with no force."""
    b_state[k] = BROKEN_TENSION if dn > dn_max else BROKEN_SHEAR
    b_event[k, EV_STEP] = step
    b_event[k, EV_X] = x
    b_event[k, EV_Y] = y
    bout[k, DELTA_N] = dn
    bout[k, DELTA_T] = dt
    bout[k, FN] = 0.0
    bout[k, FT] = 0.0
    bout[k, NXC] = nx
    bout[k, NYC] = ny


def _make_cohesive_forces_units(parallel):
    """The pass by units, its fixed parts run in parallel or one after the other (the
    same numbers)."""

    @njit_twin(parallel, fastmath={"contract"})
    def cohesive_forces_units(bpk, bb, bp, units, b_state, bout, acc, damping_scale, step, b_event):
        """:func:`cohesive_forces` for the objective form, by units: ``units[q]`` = (first
        interaction ``k``, count 1 or 2); a unit of 2 is an interaction and its mirror
        (``k + 1``, the same bodies and constants, negated offsets), whose forces are summed
        before they go to the bodies (one scatter per pair, not per interaction). Fixed
        parts of units, summed in order by :func:`sum_parts`, as there."""
        nu = units.shape[0]
        n_parts = acc.shape[0]
        broke = 0
        for part in prange(n_parts):
            a = acc[part]
            a[:, :] = 0.0
            for q in range(part * nu // n_parts, (part + 1) * nu // n_parts):
                k = units[q, 0]
                i = bb[k, 0]
                j = bb[k, 1]
                common = _unit_common(bpk, bp, q, i, j, damping_scale)
                kn = bp[q, KN]
                kt = bp[q, KT]
                cn = damping_scale * bp[q, CN]
                ct = damping_scale * bp[q, CT]
                dn_max = bp[q, DN_MAX]
                dt_max = bp[q, DT_MAX]
                # Both signs computed and weighted (0: broken, breaking, or no mirror):
                # branch-free, 1.3x faster than a loop over the unit's interactions.
                dn1, dt1, _, _, fx1, fy1, tqi1, tqj1, mx1, my1 = _unit_sign(common, 1.0, kn, kt,
                                                                            cn, ct)
                dn2, dt2, _, _, fx2, fy2, tqi2, tqj2, mx2, my2 = _unit_sign(common, -1.0, kn, kt,
                                                                            cn, ct)
                on1 = b_state[k] == ALIVE
                on2 = units[q, 1] == 2 and b_state[k + 1] == ALIVE
                break1 = on1 and breaks(dn1, dt1, dn_max, dt_max)
                break2 = on2 and breaks(dn2, dt2, dn_max, dt_max)
                w1 = 1.0 if on1 and not break1 else 0.0
                w2 = 1.0 if on2 and not break2 else 0.0
                fx = w1 * fx1 + w2 * fx2
                fy = w1 * fy1 + w2 * fy2
                a[i, 0] -= fx
                a[i, 1] -= fy
                a[i, 2] += w1 * tqi1 + w2 * tqi2
                a[j, 0] += fx
                a[j, 1] += fy
                a[j, 2] += w1 * tqj1 + w2 * tqj2
                if break1 or break2:
                    x = bpk[i, 0]
                    y = bpk[i, 1]
                    if break1:
                        _record_breakage(k, dn1, dt1, dn_max, common[0], common[1], x + mx1,
                                         y + my1, step, b_state, b_event, bout)
                        broke += 1
                    if break2:
                        _record_breakage(k + 1, dn2, dt2, dn_max, common[0], common[1], x + mx2,
                                         y + my2, step, b_state, b_event, bout)
                        broke += 1
        return broke
    return cohesive_forces_units


cohesive_forces_units = _make_cohesive_forces_units(False)
cohesive_forces_units_parallel = _make_cohesive_forces_units(True)


def _make_interaction_state_units(parallel):
    """The units' state, over the units in parallel or not (the same numbers)."""

    @njit_twin(parallel, fastmath={"contract"})
    def interaction_state_units(bpk, bb, bp, units, b_state, bout, damping_scale):
        """:func:`interaction_state` for :func:`cohesive_forces_units` (the same
        arithmetic)."""
        for q in prange(units.shape[0]):
            k = units[q, 0]
            common = _unit_common(bpk, bp, q, bb[k, 0], bb[k, 1], damping_scale)
            for m in range(units[q, 1]):
                km = k + m
                if b_state[km] != ALIVE:
                    continue
                dn, dt, fn, ft, _, _, _, _, _, _ = _unit_sign(
                    common, 1.0 - 2.0 * m, bp[q, KN], bp[q, KT], damping_scale * bp[q, CN],
                    damping_scale * bp[q, CT])
                bout[km, DELTA_N] = dn
                bout[km, DELTA_T] = dt
                bout[km, FN] = fn
                bout[km, FT] = ft
                bout[km, NXC] = common[0]
                bout[km, NYC] = common[1]
    return interaction_state_units


interaction_state_units = _make_interaction_state_units(False)
interaction_state_units_parallel = _make_interaction_state_units(True)


@njit(cache=True)
def sum_parts(acc, force):
    """``force[b] = sum over parts of acc[part, b]``, parts in order (2D: 3 columns a
    body, 3D: 6)."""
    for b in range(force.shape[0]):
        for d in range(force.shape[1]):
            s = 0.0
            for part in range(acc.shape[0]):
                s += acc[part, b, d]
            force[b, d] = s


def _make_interaction_state(parallel):
    """The interactions' state, over the interactions in parallel or not (the same numbers)."""

    @njit_twin(parallel, fastmath={"contract"})
    def interaction_state(bpk, bb, bf, b_state, bout, mode, damping_scale):
        """``bout`` of every alive interaction at ``bpk`` (the last evaluation's input):
        the same numbers :func:`cohesive_forces` computed there (the same inlined
        arithmetic under the same fastmath flags, which inlining takes from the caller)."""
        for k in prange(bb.shape[0]):
            if b_state[k] != ALIVE:
                continue
            dn, dt, nx, ny, fn, ft, _, _, _, _, _, _ = _interaction(
                bpk, bf, k, bb[k, 0], bb[k, 1], mode, damping_scale)
            bout[k, DELTA_N] = dn
            bout[k, DELTA_T] = dt
            bout[k, FN] = fn
            bout[k, FT] = ft
            bout[k, NXC] = nx
            bout[k, NYC] = ny
    return interaction_state


interaction_state = _make_interaction_state(False)
interaction_state_parallel = _make_interaction_state(True)


@njit(cache=True, inline="always")
def _own_terms(bf, k, side):
    c = max(bf[k, CN], bf[k, CT])
    if side:
        arm2 = bf[k, AJX] ** 2 + bf[k, AJY] ** 2
    else:
        arm2 = bf[k, AIX] ** 2 + bf[k, AIY] ** 2
    return c, c * (arm2 + 0.25 * bf[k, L0] ** 2)


@njit(cache=True, inline="always")
def effective_inverse_mass(invm, damp, h):
    """A degree of freedom's inverse mass with its own dashpot ``damp`` implicit over a
    step ``h``: ``1 / (m + h c)`` (docs/model.md section 5.7)."""
    return invm / (1.0 + h * damp * invm)


@njit(cache=True)
def own_damping(adj_start, adj, bf, b_state, damp):
    """Each body's own damping coefficient per degree of freedom (docs/model.md section 5.7).

    Translation: ``max(cn, ct)`` per alive interaction (an isotropic bound of
    ``cn n n^T + ct t t^T``); rotation: ``max(cn, ct) (|a|^2 + (l0 / 2)^2)``,
    the lever arm of the point plus the co-rotational term.
    """
    for b in range(damp.shape[0]):
        ctr = 0.0
        crot = 0.0
        for m in range(adj_start[b], adj_start[b + 1]):
            code = adj[m]
            k = code >> 1
            if b_state[k] != ALIVE:
                continue
            c, cr = _own_terms(bf, k, code & 1)
            ctr += c
            crot += cr
        damp[b, 0] = ctr
        damp[b, 1] = ctr
        damp[b, 2] = crot


@njit(cache=True)
def drop_broken_damping(bb, bf, b_state, b_event, step, damp, invm, invm_eff, h):
    """Remove the interactions broken at ``step`` from their bodies' own damping."""
    for k in range(bb.shape[0]):
        if b_state[k] == ALIVE or b_event[k, EV_STEP] != step:
            continue
        for side in range(2):
            b = bb[k, side]
            c, cr = _own_terms(bf, k, side)
            damp[b, 0] = max(damp[b, 0] - c, 0.0)
            damp[b, 1] = max(damp[b, 1] - c, 0.0)
            damp[b, 2] = max(damp[b, 2] - cr, 0.0)
            for d in range(3):
                invm_eff[b, d] = effective_inverse_mass(invm[b, d], damp[b, d], h)


def _make_cohesion_step(threaded, objective, inline=False):
    """:func:`cohesion_step` for one thread or more (``threaded``) and one relative
    displacement (``objective``), each a constant (only the kernels it names compile),
    or None: chosen at each call from ``iparams`` (``I_THREADS``, ``I_BOND_MODE``).
    ``inline``: for ``step.run_chunk``, which inlines it (no library of its own to
    optimise and link again, docs/architecture.md, *Compile time*)."""

    @njit(cache=True, inline="always" if inline else "never")
    def cohesion_step(bonds, invm, fparams, iparams, istate, pos_m, ang_m, vel):
        """The cohesive forces of one step at q_m with the velocities v_n, gathered per body
        in ``bonds.fcoh``; breakage; the effective masses of implicit damping.

        With implicit damping each body's own dashpot coefficient ``c`` enters the step's
        effective mass ``m + h c`` (``bonds.invm_eff``), recomputed when an interaction
        breaks (only its two bodies are updated). A scene without bonds returns at once.
        Returns the number of interactions broken in this step.
        """
        bb = bonds.bb
        bf = bonds.bf
        b_state = bonds.b_state
        b_event = bonds.b_event
        damp = bonds.damp
        invm_eff = bonds.invm_eff
        if bb.shape[0] == 0:
            return 0
        par = iparams[I_THREADS] > 1 if threaded is None else threaded
        units = iparams[I_BOND_MODE] == MODE_OBJECTIVE if objective is None else objective
        if par:
            pack_bodies_parallel(pos_m, ang_m, vel, bonds.bpk)
        else:
            pack_bodies(pos_m, ang_m, vel, bonds.bpk)
        if units:  # by pairs of mirror interactions
            if par:
                broke = cohesive_forces_units_parallel(
                    bonds.bpk, bb, bonds.unit_rows, bonds.units, b_state, bonds.bout,
                    bonds.acc, 1.0, istate[S_STEP], b_event)
            else:
                broke = cohesive_forces_units(bonds.bpk, bb, bonds.unit_rows, bonds.units,
                                              b_state, bonds.bout, bonds.acc, 1.0,
                                              istate[S_STEP], b_event)
        else:
            # The paper's form: the parallel twin on one thread as well. On the
            # benchmark's state the serial twin's code takes 2.2 times as long (1.10
            # against 0.48 ms, scripts/bench_paper_pass.py) for the same numbers bit for
            # bit (the parts are fixed), and the parallel one costs about 1.4 us more to
            # start on a two-interaction scene.
            broke = cohesive_forces_parallel(bonds.bpk, bb, bf, b_state, bonds.bout,
                                             bonds.acc, iparams[I_BOND_MODE], 1.0,
                                             istate[S_STEP], b_event)
        sum_parts(bonds.acc, bonds.fcoh)
        if iparams[I_IMPLICIT_DAMPING] == 1:
            h = fparams[P_DT]
            if istate[S_DAMP_DIRTY] == 1:
                own_damping(bonds.adj_start, bonds.adj, bf, b_state, damp)
                for b in range(invm.shape[0]):
                    for d in range(3):
                        invm_eff[b, d] = effective_inverse_mass(invm[b, d], damp[b, d], h)
                istate[S_DAMP_DIRTY] = 0
            elif broke > 0:
                drop_broken_damping(bb, bf, b_state, b_event, istate[S_STEP], damp, invm,
                                    invm_eff, h)
        istate[S_BROKEN] += broke
        return broke
    return cohesion_step


# Every kernel compiles on first use: a scene compiles the variant it steps with
# (step.run_chunk_for), a script calling cohesion_step itself the general one.
cohesion_step = _make_cohesion_step(None, None)
COHESION_STEPS = {(threaded, objective): _make_cohesion_step(threaded, objective, True)
                  for threaded in (False, True) for objective in (False, True)}


def interaction_state_of(bonds, mode, threaded):
    """``bonds.bout`` of every alive interaction from the last evaluation's input
    (``bonds.bpk``), as the pass of the relative displacement ``mode`` computed it, on
    one thread or more."""
    if mode == MODE_OBJECTIVE:
        kernel = interaction_state_units_parallel if threaded else interaction_state_units
        kernel(bonds.bpk, bonds.bb, bonds.unit_rows, bonds.units, bonds.b_state, bonds.bout,
               1.0)
    else:
        kernel = interaction_state_parallel if threaded else interaction_state
        kernel(bonds.bpk, bonds.bb, bonds.bf, bonds.b_state, bonds.bout, mode, 1.0)


# --- the parameters and constants of an interaction (Python) -------------------------------

# The seven parameters of a bond, each declared once (issue 25): CohesionParams checks them,
# and the YAML's cohesion section (cdem.spec.CohesionSpec) takes its fields from here.
COHESION_PARAMETERS = {
    "E": Bound(1.0, "paste Young's modulus [E_mu]", gt=0),
    "nu": Bound(0.25, "paste Poisson ratio [-]", gt=-1, lt=0.5),
    "sigma_r": Bound(5e-3, "tensile strength sigma_r_n of the paste [E_mu]", gt=0),
    "sigma_r_t": Bound(None, "shear strength of the paste [E_mu]; null: sigma_r / (2 (1 + nu))",
                       gt=0, optional=True),
    "R_over_r": Bound(1.0, "cohesion-point radius R over the smaller particle radius [-]",
                      ge=0),
    "damping_ratio": Bound(1.0, "fraction of critical damping [-]", ge=0),
    "n_pts": Bound(2, "cohesive interactions per pair", ge=1, le=2, integer=True,
                   rule="1 or 2 in 2D"),
}


def cohesion_of(cohesion, constants, method):
    """The :class:`CohesionParams` of a bond call: ``cohesion`` (None: the defaults), or
    made from the constants given one by one (``E=..., nu=...``: the keywords of
    ``Scene.bond`` before issue 25), not both."""
    unknown = sorted(set(constants) - set(COHESION_PARAMETERS))
    if unknown:
        raise TypeError(f"{method}() got an unexpected keyword argument {unknown[0]!r}")
    if constants:
        if cohesion is not None:
            raise ValueError(f"cohesion: give a CohesionParams or its constants one by one "
                             f"(got both: {sorted(constants)})")
        return CohesionParams(**constants)
    cohesion = CohesionParams() if cohesion is None else cohesion
    if not isinstance(cohesion, CohesionParams):
        raise ValueError(f"cohesion: expected a CohesionParams (got {cohesion!r})")
    return cohesion


def one_bond(i: int, j: int, cohesion, constants: dict, section):
    """The checked arguments of a ``bond(i, j, ...)`` call (2D's ``Scene.bond`` and
    ``Scene3D.bond``; ``i``, ``j`` already checked as bodies): ``(cohesion, sections)``,
    the :class:`CohesionParams` (:func:`cohesion_of`) and ``None`` or ``[section]``."""
    if i == j:
        raise ValueError(f"body_j: a body cannot be bonded to itself (got {i} and {j})")
    if section is not None:
        section = finite_scalar("section", section)
        if section <= 0.0:
            raise ValueError(f"section: must be > 0 (got {section!r})")
    return cohesion_of(cohesion, constants, "bond"), None if section is None else [section]


def pair_bond_args(pairs, n_bodies: int, section):
    """The checked arguments of a ``bond_pairs(pairs, ...)`` call (2D and 3D): the pairs
    as ``(p, 2)`` int64 (indices in range, no body bonded to itself) and ``section``
    (None, or ``(p,)`` values > 0)."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= n_bodies):
        raise ValueError(f"pairs: body indices must be in [0, {n_bodies}) "
                         f"(got {pairs.min()} to {pairs.max()})")
    if np.any(pairs[:, 0] == pairs[:, 1]):
        raise ValueError("pairs: a body cannot be bonded to itself")
    if section is not None:
        section = np.asarray(section, dtype=float).reshape(-1)
        if section.shape != (len(pairs),) or not np.all(section > 0):
            raise ValueError(f"section: expected {len(pairs)} values > 0 "
                             f"(got shape {section.shape})")
    return pairs, section


def paper_shear_strength(sigma_r: float, nu: float) -> float:
    """The paper's shear strength ``sigma_r / (2 (1 + nu))`` [E_mu]: the tension and
    shear thresholds are then both ``l0 sigma_r / E`` (docs/model.md section 5.6)."""
    return sigma_r / (2.0 * (1.0 + nu))


@dataclass(frozen=True)
class CohesionParams:
    """The paste's constants of a bond (docs/model.md section 5), checked when made
    (``ValueError`` naming the first bad one, :data:`COHESION_PARAMETERS`).

    ``E`` Young's modulus, ``nu`` Poisson's ratio, ``sigma_r`` and ``sigma_r_t`` the
    strengths in tension and in shear (None: :func:`paper_shear_strength`),
    ``R_over_r`` the cohesion radius over the smaller equivalent radius,
    ``damping_ratio`` the dashpots' share of critical damping, ``n_pts``
    interactions per pair.
    """

    E: float = COHESION_PARAMETERS["E"].default
    nu: float = COHESION_PARAMETERS["nu"].default
    sigma_r: float = COHESION_PARAMETERS["sigma_r"].default
    sigma_r_t: float | None = COHESION_PARAMETERS["sigma_r_t"].default
    R_over_r: float = COHESION_PARAMETERS["R_over_r"].default
    damping_ratio: float = COHESION_PARAMETERS["damping_ratio"].default
    n_pts: int = COHESION_PARAMETERS["n_pts"].default

    def __post_init__(self):
        check_fields(self, COHESION_PARAMETERS)

    @property
    def shear_strength(self) -> float:
        """``sigma_r_t``, or the paper's ``sigma_r / (2 (1 + nu))`` when not given."""
        if self.sigma_r_t is not None:
            return self.sigma_r_t
        return paper_shear_strength(self.sigma_r, self.nu)


def break_displacements(params: CohesionParams, l0):
    """The breakage thresholds of interactions of rest length ``l0`` (docs/model.md
    section 5.6): ``(Delta_n_max, Delta_t_max) = (l0 sigma_r / E, 2 (1 + nu) l0 sigma_r_t
    / E)``, the displacements at which the springs' forces reach the strengths times
    the section."""
    dn_max = l0 * params.sigma_r / params.E
    dt_max = 2.0 * (1.0 + params.nu) * l0 * params.shear_strength / params.E
    return dn_max, dt_max


def interaction_constants(params: CohesionParams, l0, section, m_eff):
    """The constants of interactions of rest length ``l0``, paste section ``section`` and
    pair reduced mass ``m_eff`` (infinite: both bodies prescribed): ``(kn, kt, cn, ct,
    Delta_n_max, Delta_t_max)`` (docs/model.md sections 5.3 and 5.6): ``kn = E S / l0``,
    ``kt = kn / (2 (1 + nu))``, the dashpots ``damping_ratio 2 sqrt(k m_eff)`` (none on
    two prescribed bodies: nothing can move), :func:`break_displacements`."""
    kn = params.E * section / l0
    kt = kn / (2.0 * (1.0 + params.nu))
    finite = np.isfinite(m_eff)
    m_fin = np.where(finite, m_eff, 0.0)
    cn = np.where(finite, params.damping_ratio * 2.0 * np.sqrt(kn * m_fin), 0.0)
    ct = np.where(finite, params.damping_ratio * 2.0 * np.sqrt(kt * m_fin), 0.0)
    return (kn, kt, cn, ct, *break_displacements(params, l0))


def bond_rows(xi, xj, thi, thj, ri, rj, m_eff, section, params: CohesionParams):
    """Interaction rows (``n_pts`` per pair, pair-major; columns ``layout.BOND_COLUMNS``)
    for pairs at (xi, thi), (xj, thj) with the constants of ``params``.

    ``xi, xj (p, 2)`` centres, ``ri, rj (p,)`` equivalent radii, ``m_eff (p,)``
    the pairs' reduced masses, ``section (p,)`` per interaction or ``None`` for
    ``2 R / n_pts``. docs/model.md section 5 gives every formula used.
    """
    n_pts = params.n_pts
    d = xj - xi
    l0 = np.linalg.norm(d, axis=1)
    if np.any(l0 <= 0.0):
        raise ValueError("body_j: bonded bodies must have distinct centres")
    n0 = d / l0[:, None]
    t0 = np.column_stack((-n0[:, 1], n0[:, 0]))
    big_r = params.R_over_r * np.minimum(ri, rj)
    offsets = np.array([0.0]) if n_pts == 1 else np.array([1.0, -1.0])
    s_int = 2.0 * big_r / n_pts if section is None else section
    kn, kt, cn, ct, dn_max, dt_max = interaction_constants(params, l0, s_int, m_eff)
    p = len(l0)
    rows = np.zeros((p * n_pts, N_BOND_FIELDS))
    for m, s in enumerate(offsets):
        world = s * big_r[:, None] * t0  # the same offset on both bodies
        r = rows[m::n_pts]
        ci, si, cj, sj = np.cos(thi), np.sin(thi), np.cos(thj), np.sin(thj)
        r[:, AIX] = ci * world[:, 0] + si * world[:, 1]   # R(-theta_i) world
        r[:, AIY] = -si * world[:, 0] + ci * world[:, 1]
        r[:, AJX] = cj * world[:, 0] + sj * world[:, 1]
        r[:, AJY] = -sj * world[:, 0] + cj * world[:, 1]
        r[:, N0X], r[:, N0Y] = n0[:, 0], n0[:, 1]
        r[:, CB0] = np.cos(0.5 * (thi + thj))
        r[:, SB0] = np.sin(0.5 * (thi + thj))
        r[:, L0] = l0
        r[:, KN], r[:, KT] = kn, kt
        r[:, CN], r[:, CT] = cn, ct
        r[:, DN_MAX], r[:, DT_MAX] = dn_max, dt_max
    return rows


def _world_offsets(ang, bb, bf):
    """The offsets of every interaction's points rotated into the world frame."""
    ci, si = np.cos(ang[bb[:, 0]]), np.sin(ang[bb[:, 0]])
    cj, sj = np.cos(ang[bb[:, 1]]), np.sin(ang[bb[:, 1]])
    ai = np.column_stack((ci * bf[:, AIX] - si * bf[:, AIY], si * bf[:, AIX] + ci * bf[:, AIY]))
    aj = np.column_stack((cj * bf[:, AJX] - sj * bf[:, AJY], sj * bf[:, AJX] + cj * bf[:, AJY]))
    return ai, aj


def interaction_tangents(pos, ang, bb, bf, mode, columns=(KN, KT)):
    """Each interaction's law linearised about the configuration ``(pos, ang)``: the
    ``(nb, 6, 6)`` matrices ``J^T (a n n^T + b t t^T) J`` on its bodies' degrees of
    freedom ``(x_i, y_i, theta_i, x_j, y_j, theta_j)``, with ``(a, b)`` the row columns
    ``columns`` (``KN, KT``: the stiffness; ``CN, CT``: the dashpots); what
    :func:`cdem.stability.critical_dt` assembles.

    ``J`` maps small motions to the relative displacement of the two points,
    ``dDelta = dx_j - dx_i + dtheta_j z x e_j - dtheta_i z x e_i``, with the lever ``e``
    from each centre to its point in the paper's form, and to the midpoint of the two
    points in the objective form (the frame turns with the mean rotation, docs/model.md
    section 5.5). The frame is ``n = d / |d|`` (``n0`` where ``d = 0``) in both forms:
    the paper's own, and the objective form's ``R(phi) n0`` wherever the pair is unsheared
    (at bonding the two agree to rounding). Taking ``R(phi) n0`` in the objective form
    would move the benchmark sample's predicted step by one unit in the last digit
    (0.21978972256098747 -> ...742), and with it every ``solver.dt: auto`` step: left as
    it was (docs/architecture.md, *One source of truth*).
    """
    nb = len(bb)
    ai, aj = _world_offsets(ang, bb, bf)
    d = pos[bb[:, 1]] + aj - pos[bb[:, 0]] - ai
    ei, ej = (ai + 0.5 * d, aj - 0.5 * d) if mode == "objective" else (ai, aj)
    dist = np.linalg.norm(d, axis=1)
    nrm = np.where(dist[:, None] > 0, d / np.where(dist > 0, dist, 1.0)[:, None],
                   bf[:, [N0X, N0Y]])
    tan = np.column_stack((-nrm[:, 1], nrm[:, 0]))
    jac = np.zeros((nb, 2, 6))
    jac[:, :, 0:2] = -np.eye(2)
    jac[:, :, 3:5] = np.eye(2)
    jac[:, 0, 2], jac[:, 1, 2] = ei[:, 1], -ei[:, 0]      # -(z x e_i)
    jac[:, 0, 5], jac[:, 1, 5] = -ej[:, 1], ej[:, 0]      # +(z x e_j)
    loc = (bf[:, columns[0], None, None] * nrm[:, :, None] * nrm[:, None, :]
           + bf[:, columns[1], None, None] * tan[:, :, None] * tan[:, None, :])
    return np.einsum("kai,kab,kbj->kij", jac, loc, jac)


# --- three dimensions ----------------------------------------------------------------------
#
# The same law with three interactions a pair (docs/model.md section 11): the points'
# offsets are fixed in the principal frames (layout.BOND3_COLUMNS), the scalar constants
# are 2D's columns and formulas (interaction_constants, break_displacements, breaks), and
# the two relative displacements are 2D's with vectors:
#
# - objective: the pair's mean rotation since bonding ``Q``, the midpoint (normalised
#   sum, signs aligned) of the two bodies' rotations ``q q0^-1``; ``Delta = Q^T d - l0
#   n0``, split along ``n0`` into ``Delta_n`` and the vector ``Delta_t``; the rate
#   ``U = (v_q - v_p) - w x d`` with the mean spin ``w = (w_i + w_j) / 2``, in the same
#   frame; the force ``Q f`` with ``f = -(kn Delta_n + cn U_n) n0 - (kt Delta_t + ct
#   U_t)``; torques ``(R a_j) x F - (1/2) d x F`` on ``j`` and ``-(R a_i) x F - (1/2) d x
#   F`` on ``i`` (the 2D torques, which make forces and torques sum to zero about any
#   point: momentum and angular momentum are conserved);
# - paper: ``Delta = d - l0 n0``, ``n = d / |d|``, ``U = v_q - v_p``, and the term
#   ``-(kn - kt) Delta_n Delta_t / |d|`` that makes the force the energy's gradient (2D's,
#   derived in docs/model.md section 5.5 for a vector ``Delta_t``).


@njit(cache=True, inline="always")
def _qmul(aw, ax, ay, az, bw, bx, by, bz):
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


@njit(cache=True, inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, inline="always")
def _apply(m, x, y, z):
    """The 3x3 matrix ``m`` (9 scalars, row by row) times (x, y, z)."""
    return (m[0] * x + m[1] * y + m[2] * z, m[3] * x + m[4] * y + m[5] * z,
            m[6] * x + m[7] * y + m[8] * z)


@njit(cache=True, inline="always")
def _apply_t(m, x, y, z):
    """The transpose of ``m`` times (x, y, z)."""
    return (m[0] * x + m[3] * y + m[6] * z, m[1] * x + m[4] * y + m[7] * z,
            m[2] * x + m[5] * y + m[8] * z)


@njit(cache=True, inline="always")
def pair_mean_rotation(quat, bf, k, i, j):
    """The rotation matrix (9 scalars) of the mean rotation since bonding of interaction
    ``k``'s bodies: the normalised sum of ``q_i q_i0^-1`` and ``q_j q_j0^-1`` (the second
    negated when their dot product is negative: the same rotation, the shorter arc)."""
    aw, ax, ay, az = _qmul(quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3], bf[k, QI0],
                           bf[k, QI0 + 1], bf[k, QI0 + 2], bf[k, QI0 + 3])
    bw, bx, by, bz = _qmul(quat[j, 0], quat[j, 1], quat[j, 2], quat[j, 3], bf[k, QJ0],
                           bf[k, QJ0 + 1], bf[k, QJ0 + 2], bf[k, QJ0 + 3])
    if aw * bw + ax * bx + ay * by + az * bz < 0.0:
        bw, bx, by, bz = -bw, -bx, -by, -bz
    mw = aw + bw
    mx = ax + bx
    my = ay + by
    mz = az + bz
    norm = np.sqrt(mw * mw + mx * mx + my * my + mz * mz)
    return quat_matrix(mw / norm, mx / norm, my / norm, mz / norm)


@njit(cache=True, inline="always", fastmath={"contract"})
def interaction3(pos, quat, vel, bf, k, i, j, objective, damping_scale):
    """Interaction ``k`` between bodies ``i`` and ``j`` in 3D at ``(pos, quat)`` with the
    velocities ``vel`` (the law above). Returns ``(Delta_n, |Delta_t|, n (3), F_n, |F_t|,
    F (3), torque_i (3), torque_j (3), m (3))``: ``F`` on ``j`` (its opposite on ``i``),
    ``F_n`` negative in tension (2D's sign), ``n`` the current normal, ``m`` the midpoint
    of the two points relative to the centre of ``i``."""
    ri = quat_matrix(quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3])
    rj = quat_matrix(quat[j, 0], quat[j, 1], quat[j, 2], quat[j, 3])
    aix, aiy, aiz = _apply(ri, bf[k, A3I], bf[k, A3I + 1], bf[k, A3I + 2])
    ajx, ajy, ajz = _apply(rj, bf[k, A3J], bf[k, A3J + 1], bf[k, A3J + 2])
    dx = pos[j, 0] + ajx - pos[i, 0] - aix
    dy = pos[j, 1] + ajy - pos[i, 1] - aiy
    dz = pos[j, 2] + ajz - pos[i, 2] - aiz
    cix, ciy, ciz = _cross(vel[i, 3], vel[i, 4], vel[i, 5], aix, aiy, aiz)
    cjx, cjy, cjz = _cross(vel[j, 3], vel[j, 4], vel[j, 5], ajx, ajy, ajz)
    ux = vel[j, 0] + cjx - vel[i, 0] - cix
    uy = vel[j, 1] + cjy - vel[i, 1] - ciy
    uz = vel[j, 2] + cjz - vel[i, 2] - ciz
    n0x = bf[k, N03]
    n0y = bf[k, N03 + 1]
    n0z = bf[k, N03 + 2]
    l0 = bf[k, L0]
    kn = bf[k, KN]
    kt = bf[k, KT]
    cn = damping_scale * bf[k, CN]
    ct = damping_scale * bf[k, CT]
    if objective:
        rq = pair_mean_rotation(quat, bf, k, i, j)
        sx, sy, sz = _cross(0.5 * (vel[i, 3] + vel[j, 3]), 0.5 * (vel[i, 4] + vel[j, 4]),
                            0.5 * (vel[i, 5] + vel[j, 5]), dx, dy, dz)
        lx, ly, lz = _apply_t(rq, dx, dy, dz)
        vx, vy, vz = _apply_t(rq, ux - sx, uy - sy, uz - sz)
        ex = lx - l0 * n0x
        ey = ly - l0 * n0y
        ez = lz - l0 * n0z
        dn = ex * n0x + ey * n0y + ez * n0z
        etx = ex - dn * n0x
        ety = ey - dn * n0y
        etz = ez - dn * n0z
        un = vx * n0x + vy * n0y + vz * n0z
        fn = -(kn * dn + cn * un)
        ftx = -(kt * etx + ct * (vx - un * n0x))
        fty = -(kt * ety + ct * (vy - un * n0y))
        ftz = -(kt * etz + ct * (vz - un * n0z))
        fx, fy, fz = _apply(rq, fn * n0x + ftx, fn * n0y + fty, fn * n0z + ftz)
        nx, ny, nz = _apply(rq, n0x, n0y, n0z)
        hx, hy, hz = _cross(dx, dy, dz, fx, fy, fz)
        hx *= -0.5
        hy *= -0.5
        hz *= -0.5
    else:
        dist = np.sqrt(dx * dx + dy * dy + dz * dz)
        nx = dx / dist
        ny = dy / dist
        nz = dz / dist
        ex = dx - l0 * n0x
        ey = dy - l0 * n0y
        ez = dz - l0 * n0z
        dn = ex * nx + ey * ny + ez * nz
        etx = ex - dn * nx
        ety = ey - dn * ny
        etz = ez - dn * nz
        un = ux * nx + uy * ny + uz * nz
        fn = -(kn * dn + cn * un)
        # n turns with d: the energy's gradient has this extra tangential term (2D's).
        geo = (kn - kt) * dn / dist
        ftx = -(kt * etx + ct * (ux - un * nx)) - geo * etx
        fty = -(kt * ety + ct * (uy - un * ny)) - geo * ety
        ftz = -(kt * etz + ct * (uz - un * nz)) - geo * etz
        fx = fn * nx + ftx
        fy = fn * ny + fty
        fz = fn * nz + ftz
        hx = 0.0
        hy = 0.0
        hz = 0.0
    tjx, tjy, tjz = _cross(ajx, ajy, ajz, fx, fy, fz)
    tix, tiy, tiz = _cross(aix, aiy, aiz, fx, fy, fz)
    return (dn, np.sqrt(etx * etx + ety * ety + etz * etz), nx, ny, nz, fn,
            np.sqrt(ftx * ftx + fty * fty + ftz * ftz), fx, fy, fz,
            hx - tix, hy - tiy, hz - tiz, hx + tjx, hy + tjy, hz + tjz,
            aix + 0.5 * dx, aiy + 0.5 * dy, aiz + 0.5 * dz)


@njit(cache=True, inline="always")
def _store_state3(bout, k, r):
    bout[k, DELTA_N] = r[0]
    bout[k, DELTA_T] = r[1]
    bout[k, FN] = r[5]
    bout[k, FT] = r[6]
    for c in range(3):
        bout[k, NXC3 + c] = r[2 + c]
        bout[k, FX3 + c] = r[7 + c]


def _make_cohesive_forces3(parallel):
    """The 3D pass, its fixed parts run in parallel or one after the other (the same
    numbers, as 2D's :func:`cohesive_forces`)."""

    @njit_twin(parallel, fastmath={"contract"})
    def cohesive_forces3(pos, quat, vel, bb, bf, b_state, bout, acc, objective, step, b_event):
        """Forces and torques of every alive 3D interaction into the per-part accumulators
        ``acc[part, body, 6]``; the ones past a threshold break (``b_state``, ``b_event[k]
        = (step, x, y, z)`` at the midpoint, ``bout[k]`` their state then with no force)
        and exert nothing. Returns the number broken."""
        nb = bb.shape[0]
        n_parts = acc.shape[0]
        broke = 0
        for part in prange(n_parts):
            a = acc[part]
            a[:, :] = 0.0
            for k in range(part * nb // n_parts, (part + 1) * nb // n_parts):
                if b_state[k] != ALIVE:
                    continue
                i = bb[k, 0]
                j = bb[k, 1]
                r = interaction3(pos, quat, vel, bf, k, i, j, objective, 1.0)
                if breaks(r[0], r[1], bf[k, DN_MAX], bf[k, DT_MAX]):
                    b_state[k] = BROKEN_TENSION if r[0] > bf[k, DN_MAX] else BROKEN_SHEAR
                    b_event[k, EV_STEP] = step
                    b_event[k, EV_X] = pos[i, 0] + r[16]
                    b_event[k, EV_Y] = pos[i, 1] + r[17]
                    b_event[k, EV_Z] = pos[i, 2] + r[18]
                    _store_state3(bout, k, r)
                    bout[k, FN] = 0.0
                    bout[k, FT] = 0.0
                    for c in range(3):
                        bout[k, FX3 + c] = 0.0
                    broke += 1
                    continue
                for c in range(3):
                    a[i, c] -= r[7 + c]
                    a[j, c] += r[7 + c]
                    a[i, 3 + c] += r[10 + c]
                    a[j, 3 + c] += r[13 + c]
        return broke
    return cohesive_forces3


cohesive_forces3 = _make_cohesive_forces3(False)
cohesive_forces3_parallel = _make_cohesive_forces3(True)


@njit(cache=True, fastmath={"contract"})
def interaction_state3(pos, quat, vel, bb, bf, b_state, bout, objective):
    """``bout`` of every alive 3D interaction at the pass's input (the same inlined
    arithmetic under the same flags: the numbers the pass computed)."""
    for k in range(bb.shape[0]):
        if b_state[k] == ALIVE:
            _store_state3(bout, k, interaction3(pos, quat, vel, bf, k, bb[k, 0], bb[k, 1],
                                                objective, 1.0))


@njit(cache=True)
def own_damping3(bb, bf, b_state, damp):
    """Each body's own dashpot coefficients in 3D (docs/model.md sections 5.7 and 11.1):
    translation ``sum max(cn, ct)``, rotation ``sum max(cn, ct) (|a|^2 + (l0 / 2)^2)`` over
    its alive interactions (2D's bounds; isotropic, so the same about every axis)."""
    damp[:, :] = 0.0
    for k in range(bb.shape[0]):
        if b_state[k] != ALIVE:
            continue
        c = max(bf[k, CN], bf[k, CT])
        half = 0.25 * bf[k, L0] ** 2
        for side in range(2):
            col = A3I if side == 0 else A3J
            arm2 = bf[k, col] ** 2 + bf[k, col + 1] ** 2 + bf[k, col + 2] ** 2
            b = bb[k, side]
            damp[b, 0] += c
            damp[b, 1] += c * (arm2 + half)


@njit(cache=True)
def effective_inverses3(invm, iinv, damp, h, invm_eff, iinv_eff):
    """``1 / (m + h D)`` and ``1 / (I_k + h D_rot)`` of every body (0 where prescribed)."""
    for b in range(invm.shape[0]):
        invm_eff[b] = effective_inverse_mass(invm[b], damp[b, 0], h)
        for d in range(3):
            iinv_eff[b, d] = effective_inverse_mass(iinv[b, d], damp[b, 1], h)


def _make_cohesion_step3(threaded):
    @njit(cache=True, inline="always")
    def cohesion_step3(bonds, invm, iinv, fparams, iparams, istate, pos_m, quat_m, vel):
        """The cohesive forces and torques of one 3D step at q_m with the velocities v_n,
        gathered per body in ``bonds.fcoh``; breakage; with implicit damping the step's
        effective inverse masses and inertias (recomputed when the bonds change or one
        breaks). A scene without bonds returns at once. Returns the number broken in this
        step."""
        bb = bonds.bb
        if bb.shape[0] == 0:
            return 0
        bvel = bonds.bvel
        bvel[:, :] = vel
        objective = iparams[I_BOND_MODE] == MODE_OBJECTIVE
        if threaded:
            broke = cohesive_forces3_parallel(pos_m, quat_m, bvel, bb, bonds.bf, bonds.b_state,
                                              bonds.bout, bonds.acc, objective, istate[S_STEP],
                                              bonds.b_event)
        else:
            broke = cohesive_forces3(pos_m, quat_m, bvel, bb, bonds.bf, bonds.b_state,
                                     bonds.bout, bonds.acc, objective, istate[S_STEP],
                                     bonds.b_event)
        sum_parts(bonds.acc, bonds.fcoh)
        if iparams[I_IMPLICIT_DAMPING] == 1 and (istate[S_DAMP_DIRTY] == 1 or broke > 0):
            own_damping3(bb, bonds.bf, bonds.b_state, bonds.damp)
            effective_inverses3(invm, iinv, bonds.damp, fparams[P_DT], bonds.invm_eff,
                                bonds.iinv_eff)
            istate[S_DAMP_DIRTY] = 0
        istate[S_BROKEN] += broke
        return broke
    return cohesion_step3


COHESION_STEPS3 = {threaded: _make_cohesion_step3(threaded) for threaded in (False, True)}


def pair_frame3(n0):
    """The unit vectors ``(t1, t2)`` orthogonal to the unit normals ``n0 (p, 3)``: ``t1``
    along ``n0 x e``, ``e`` the world axis least aligned with ``n0`` (the lowest index on a
    tie), ``t2 = n0 x t1`` (docs/model.md section 11)."""
    n0 = np.asarray(n0, float).reshape(-1, 3)
    axis = np.zeros_like(n0)
    axis[np.arange(len(n0)), np.argmin(np.abs(n0), axis=1)] = 1.0
    t1 = np.cross(n0, axis)
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n0, t1)


def bond_rows3(xi, xj, qi, qj, ri, rj, m_eff, section, params: CohesionParams):
    """Interaction rows in 3D (three per pair, pair-major; columns ``layout.BOND3_COLUMNS``)
    for pairs at centres ``xi, xj (p, 3)`` and principal-frame quaternions ``qi, qj (p,
    4)``, equivalent radii ``ri, rj``, reduced masses ``m_eff``, sections ``section (p,)``
    per interaction (None: ``pi R^2 / 3``), with the constants of ``params``.

    The points: ``R = R_over_r min(r_i, r_j)`` from each centre at ``R (cos phi t1 + sin
    phi t2)``, ``phi = 0, 120, 240`` degrees (:func:`pair_frame3`), the same world offset
    on both bodies; ``l0`` the centre distance."""
    d = np.asarray(xj, float) - np.asarray(xi, float)
    l0 = np.linalg.norm(d, axis=1)
    if np.any(l0 <= 0.0):
        raise ValueError("body_j: bonded bodies must have distinct centres")
    n0 = d / l0[:, None]
    t1, t2 = pair_frame3(n0)
    big_r = params.R_over_r * np.minimum(ri, rj)
    s_int = np.pi * big_r ** 2 / N_PTS3 if section is None else np.asarray(section, float)
    kn, kt, cn, ct, dn_max, dt_max = interaction_constants(params, l0, s_int, m_eff)
    p = len(l0)
    rot_i = np.array([np.array(quat_matrix(*q)).reshape(3, 3) for q in np.asarray(qi, float)])
    rot_j = np.array([np.array(quat_matrix(*q)).reshape(3, 3) for q in np.asarray(qj, float)])
    conj = np.array([1.0, -1.0, -1.0, -1.0])
    rows = np.zeros((p * N_PTS3, N_BOND3_FIELDS))
    for m in range(N_PTS3):
        phi = 2.0 * np.pi * m / N_PTS3
        world = big_r[:, None] * (np.cos(phi) * t1 + np.sin(phi) * t2)
        r = rows[m::N_PTS3]
        r[:, A3I:A3I + 3] = np.einsum("pba,pb->pa", rot_i, world)   # R_i^T world
        r[:, A3J:A3J + 3] = np.einsum("pba,pb->pa", rot_j, world)
        r[:, N03:N03 + 3] = n0
        r[:, QI0:QI0 + 4] = np.asarray(qi, float) * conj
        r[:, QJ0:QJ0 + 4] = np.asarray(qj, float) * conj
        r[:, L0] = l0
        r[:, KN], r[:, KT] = kn, kt
        r[:, CN], r[:, CT] = cn, ct
        r[:, DN_MAX], r[:, DT_MAX] = dn_max, dt_max
    return rows


@njit(cache=True)
def _generalised3(pos2, quat2, vel2, bf, k, objective, damping_scale, out):
    """``out[12]`` = the forces and torques of interaction ``k`` on its two bodies (rows 0
    and 1 of the local copies): ``(-F, torque_i, F, torque_j)``."""
    r = interaction3(pos2, quat2, vel2, bf, k, 0, 1, objective, damping_scale)
    for c in range(3):
        out[c] = -r[7 + c]
        out[3 + c] = r[10 + c]
        out[6 + c] = r[7 + c]
        out[9 + c] = r[13 + c]


@njit(cache=True)
def interaction_tangents3(pos, quat, bb, bf, objective, damping):
    """Each 3D interaction's law linearised by itself about ``(pos, quat)`` at rest: the
    ``(nb, 12, 12)`` matrices ``-dG/dq`` (``damping`` False: the stiffness, central
    differences of the law's forces and torques ``G`` over small translations and world
    rotations of the two bodies, 1e-6 of ``l0`` and 1e-6 rad) or ``-dG/dv`` (``damping``
    True: the dashpots, exact since ``G`` is linear in the velocities). Degrees of freedom
    ``(x_i, rotation_i, x_j, rotation_j)``, rotations about world axes. What
    :func:`cdem.stability.critical_dt3` assembles."""
    nb = bb.shape[0]
    out = np.zeros((nb, 12, 12))
    gp = np.zeros(12)
    gm = np.zeros(12)
    for k in range(nb):
        i = bb[k, 0]
        j = bb[k, 1]
        pos2 = np.zeros((2, 3))
        quat2 = np.zeros((2, 4))
        vel2 = np.zeros((2, 6))
        for c in range(3):
            pos2[1, c] = pos[j, c] - pos[i, c]   # the law reads differences only
        for c in range(4):
            quat2[0, c] = quat[i, c]
            quat2[1, c] = quat[j, c]
        h_len = 1e-6 * bf[k, L0]
        h_ang = 1e-6
        for dof in range(12):
            body = dof // 6
            d = dof % 6
            if damping:
                vel2[body, d] = 1.0
                _generalised3(pos2, quat2, vel2, bf, k, objective, 1.0, gp)
                vel2[body, d] = -1.0
                _generalised3(pos2, quat2, vel2, bf, k, objective, 1.0, gm)
                vel2[body, d] = 0.0
                step = 1.0
            elif d < 3:
                x0 = pos2[body, d]
                pos2[body, d] = x0 + h_len
                _generalised3(pos2, quat2, vel2, bf, k, objective, 0.0, gp)
                pos2[body, d] = x0 - h_len
                _generalised3(pos2, quat2, vel2, bf, k, objective, 0.0, gm)
                pos2[body, d] = x0
                step = h_len
            else:
                q = quat2[body].copy()
                for sign in (1.0, -1.0):
                    w = np.zeros(3)
                    w[d - 3] = sign
                    (quat2[body, 0], quat2[body, 1], quat2[body, 2],
                     quat2[body, 3]) = _turn(q, w, h_ang)
                    _generalised3(pos2, quat2, vel2, bf, k, objective, 0.0,
                                  gp if sign > 0 else gm)
                quat2[body] = q
                step = h_ang
            for row in range(12):
                out[k, row, dof] = -(gp[row] - gm[row]) / (2.0 * step)
    return out


@njit(cache=True)
def _turn(q, w, angle):
    """``q`` turned by ``angle`` about the world axis ``w`` (unit)."""
    c = np.cos(0.5 * angle)
    s = np.sin(0.5 * angle)
    return _qmul(c, s * w[0], s * w[1], s * w[2], q[0], q[1], q[2], q[3])
