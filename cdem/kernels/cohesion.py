"""Cohesive interactions: breakable spring-dashpots between cohesion points (2D).

Interaction ``k`` joins a point fixed on body ``i`` (body-frame offset ``a_i``)
to a point fixed on body ``j`` (offset ``a_j``). At the predicted configuration
(SPEC section 3) ``p = x_i + R(theta_i) a_i``, ``q = x_j + R(theta_j) a_j`` and
``d = q - p``. The relative displacement (SPEC section 5):

- objective (co-rotational, default): with the pair's mean rotation since
  bonding ``phi = ((theta_i - theta_i0) + (theta_j - theta_j0)) / 2``,
  ``Delta = R(-phi) d - l0 n0``, normal and tangent ``n = R(phi) n0``,
  ``t = R(phi) t0``; the relative velocity is taken against the pair's mean
  spin ``w = (w_i + w_j) / 2``: ``U = (v_q - v_p) - w x d``;
- paper (LMGC90's): ``Delta = d - l0 n0``, ``n = d / |d|``, ``U = v_q - v_p``.

Force on ``j`` at ``q`` (the opposite on ``i`` at ``p``)::

    F = -(kn Delta_n + cn U_n) n - (kt Delta_t + ct U_t) t

Torques: the lever arms ``R a_i``, ``R a_j``, and for the objective form the
extra ``-(1/2) d x F`` on each body, which makes the force the gradient of an
energy invariant under rigid rotation of the pair (derivation in the docstring
of :func:`cohesive_forces`). Breakage (irreversible, per interaction): tension
when ``Delta_n > dn_max``, shear when ``|Delta_t| > dt_max``; a broken
interaction exerts no force from that step on.

Interaction data are rows of ``bf[nb, N_BOND_FIELDS]`` (columns below), the
body indices ``bb[nb, 2]``; ``b_state[nb]`` is 0 alive, 1 broken in tension,
2 broken in shear; ``b_event[nb, 0:3]`` holds the breakage step and position.
"""

import numpy as np
from numba import njit, prange

(AIX, AIY, AJX, AJY, N0X, N0Y, TH0I, TH0J, L0, KN, KT, CN, CT, DN_MAX, DT_MAX,
 DELTA_N, DELTA_T, FN, FT, FX, FY, TQI, TQJ, NXC, NYC) = range(25)
N_BOND_FIELDS = 25
ALIVE = 0
BROKEN_TENSION = 1
BROKEN_SHEAR = 2
MODE_OBJECTIVE = 0
MODE_PAPER = 1


@njit(cache=True, inline="always")
def _rot(c, s, x, y):
    return c * x - s * y, s * x + c * y


@njit(cache=True, parallel=True)
def cohesive_forces(pos, ang, vel, bb, bf, b_state, mode, damping_scale, step, b_event):
    """Per-interaction forces and torques at configuration (pos, ang), velocity vel.

    Writes ``bf[k, DELTA_N..TQJ]`` and the current normal (``NXC, NYC``) for
    every alive interaction, breaks those past a threshold (``b_state``,
    ``b_event[k] = (step, x, y)`` at the midpoint). ``damping_scale`` (0 or 1)
    switches the dashpots off or on. Returns the number broken this call.

    Objective torques: the energy ``E = (1/2) Delta . K Delta`` with
    ``Delta = R(-phi) d - l0 n0`` depends on ``theta_j`` through ``d`` (lever
    ``R a_j``) and through ``phi`` (weight 1/2); ``dE/dphi = d x F_j``, so body
    ``j`` gets ``(R a_j) x F_j - (1/2) d x F_j`` and body ``i`` gets
    ``-(R a_i) x F_j - (1/2) d x F_j``. Forces and torques then sum to zero
    about any point: momentum and angular momentum are conserved.
    """
    nb = bb.shape[0]
    broke = 0
    for k in prange(nb):
        if b_state[k] != ALIVE:
            continue
        i = bb[k, 0]
        j = bb[k, 1]
        ci = np.cos(ang[i])
        si = np.sin(ang[i])
        cj = np.cos(ang[j])
        sj = np.sin(ang[j])
        aix, aiy = _rot(ci, si, bf[k, AIX], bf[k, AIY])
        ajx, ajy = _rot(cj, sj, bf[k, AJX], bf[k, AJY])
        dx = pos[j, 0] + ajx - pos[i, 0] - aix
        dy = pos[j, 1] + ajy - pos[i, 1] - aiy
        # Relative velocity of the points: v + w x a, with w x a = w (-a_y, a_x).
        ux = vel[j, 0] - vel[j, 2] * ajy - vel[i, 0] + vel[i, 2] * aiy
        uy = vel[j, 1] + vel[j, 2] * ajx - vel[i, 1] - vel[i, 2] * aix
        n0x = bf[k, N0X]
        n0y = bf[k, N0Y]
        l0 = bf[k, L0]
        if mode == MODE_OBJECTIVE:
            phi = 0.5 * ((ang[i] - bf[k, TH0I]) + (ang[j] - bf[k, TH0J]))
            cp = np.cos(phi)
            sp = np.sin(phi)
            nx, ny = _rot(cp, sp, n0x, n0y)
            spin = 0.5 * (vel[i, 2] + vel[j, 2])
            ux += spin * dy  # minus the pair's mean spin: w x d = w (-d_y, d_x)
            uy -= spin * dx
        else:
            dist = np.sqrt(dx * dx + dy * dy)
            nx = dx / dist
            ny = dy / dist
        tx = -ny
        ty = nx
        # Delta in the current frame (n, t): rotating R(-phi) d - l0 n0 by phi gives
        # d - l0 n for the objective form; the paper's form is d - l0 n0.
        if mode == MODE_OBJECTIVE:
            ex = dx - l0 * nx
            ey = dy - l0 * ny
        else:
            ex = dx - l0 * n0x
            ey = dy - l0 * n0y
        delta_n = ex * nx + ey * ny
        delta_t = ex * tx + ey * ty
        if delta_n > bf[k, DN_MAX] or abs(delta_t) > bf[k, DT_MAX]:
            b_state[k] = BROKEN_TENSION if delta_n > bf[k, DN_MAX] else BROKEN_SHEAR
            b_event[k, 0] = step
            b_event[k, 1] = pos[i, 0] + aix + 0.5 * dx
            b_event[k, 2] = pos[i, 1] + aiy + 0.5 * dy
            bf[k, DELTA_N] = delta_n
            bf[k, DELTA_T] = delta_t
            bf[k, FN] = 0.0
            bf[k, FT] = 0.0
            bf[k, FX] = 0.0
            bf[k, FY] = 0.0
            bf[k, TQI] = 0.0
            bf[k, TQJ] = 0.0
            broke += 1
            continue
        un = ux * nx + uy * ny
        ut = ux * tx + uy * ty
        fn = -(bf[k, KN] * delta_n + damping_scale * bf[k, CN] * un)
        ft = -(bf[k, KT] * delta_t + damping_scale * bf[k, CT] * ut)
        fx = fn * nx + ft * tx
        fy = fn * ny + ft * ty
        tqj = ajx * fy - ajy * fx
        tqi = -(aix * fy - aiy * fx)
        if mode == MODE_OBJECTIVE:
            extra = -0.5 * (dx * fy - dy * fx)
            tqj += extra
            tqi += extra
        bf[k, DELTA_N] = delta_n
        bf[k, DELTA_T] = delta_t
        bf[k, FN] = fn
        bf[k, FT] = ft
        bf[k, FX] = fx
        bf[k, FY] = fy
        bf[k, TQI] = tqi
        bf[k, TQJ] = tqj
        bf[k, NXC] = nx
        bf[k, NYC] = ny
    return broke


@njit(cache=True, parallel=True)
def gather_body_forces(adj_start, adj, bf, b_state, force):
    """``force[b] = sum`` of the forces and torques of body b's alive interactions.

    ``adj[adj_start[b]:adj_start[b + 1]]`` lists ``2 k + side`` for each
    interaction ``k`` of body ``b`` (side 0: b is ``i``, 1: b is ``j``).
    """
    for b in prange(force.shape[0]):
        fx = 0.0
        fy = 0.0
        tq = 0.0
        for m in range(adj_start[b], adj_start[b + 1]):
            code = adj[m]
            k = code >> 1
            if b_state[k] != ALIVE:
                continue
            if code & 1:
                fx += bf[k, FX]
                fy += bf[k, FY]
                tq += bf[k, TQJ]
            else:
                fx -= bf[k, FX]
                fy -= bf[k, FY]
                tq += bf[k, TQI]
        force[b, 0] = fx
        force[b, 1] = fy
        force[b, 2] = tq


@njit(cache=True)
def own_damping(adj_start, adj, bf, b_state, damp):
    """Each body's own damping coefficient per degree of freedom (SPEC section 5).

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
            c = max(bf[k, CN], bf[k, CT])
            if code & 1:
                arm2 = bf[k, AJX] ** 2 + bf[k, AJY] ** 2
            else:
                arm2 = bf[k, AIX] ** 2 + bf[k, AIY] ** 2
            ctr += c
            crot += c * (arm2 + 0.25 * bf[k, L0] ** 2)
        damp[b, 0] = ctr
        damp[b, 1] = ctr
        damp[b, 2] = crot
