"""The contact problem of one 3D step: Delassus blocks, warm start, the non-linear
Gauss-Seidel sweeps (the driver of :mod:`.solve`, shared with 2D, over the 3D sweep
below) and the solver-independent Coulomb residual.

Each row's Delassus block is ``W = H^T M^-1 H`` (3x3, symmetric), with
``W_ab = (1/m_i + 1/m_j) e_a . e_b + (r_i x e_a) . I_i^-1 (r_i x e_b) + (same for j)``
for the frame axes ``e_a`` (``laws.contact3d``); the inverse inertias are the world
ones at q_m (``Bodies3D.iw``). Velocities ``vel[n, 6] = (v, w)``.
"""

import numpy as np
from numba import njit, prange

from cdem.engine.laws.contact import SINGULAR_DET
from cdem.engine.laws.contact3d import cone_projection, local_cone_solve, local_velocity3
from cdem.engine.layout import (
    CI3,
    CJ3,
    I_MAX_ITER,
    I_THREADS,
    IWNN3,
    KI3,
    KJ3,
    MU3,
    P_DT,
    P_TOL,
    R13,
    R23,
    RN3,
    S_GROUPS,
    S_NCONTACTS,
    TARGET3,
    W3,
    WI3,
)
from cdem.engine.order import GS_BLOCK
from cdem.engine.rigid3d import free_velocity3, free_velocity3_parallel, sym_apply
from cdem.engine.solve import make_coulomb_residual, make_gauss_seidel
from cdem.engine.twins import njit_twin


@njit(cache=True, inline="always")
def _delassus_row3(cf, cb, k, invm, iw):
    """Row ``k``'s ``I^-1 (r x e)`` columns, ``W``, ``W^-1`` and ``1 / W_nn``."""
    i = cb[k, 0]
    j = cb[k, 1]
    for a in range(3):
        (cf[k, KI3 + 3 * a], cf[k, KI3 + 3 * a + 1],
         cf[k, KI3 + 3 * a + 2]) = sym_apply(iw, i, cf[k, CI3 + 3 * a], cf[k, CI3 + 3 * a + 1],
                                             cf[k, CI3 + 3 * a + 2])
        (cf[k, KJ3 + 3 * a], cf[k, KJ3 + 3 * a + 1],
         cf[k, KJ3 + 3 * a + 2]) = sym_apply(iw, j, cf[k, CJ3 + 3 * a], cf[k, CJ3 + 3 * a + 1],
                                             cf[k, CJ3 + 3 * a + 2])
    m = invm[i] + invm[j]
    # W entries in the order nn, 11, 22, n1, n2, 12 (layout.W3).
    for w, a, b in ((0, 0, 0), (1, 1, 1), (2, 2, 2), (3, 0, 1), (4, 0, 2), (5, 1, 2)):
        v = m if a == b else 0.0
        for c in range(3):
            v += (cf[k, CI3 + 3 * a + c] * cf[k, KI3 + 3 * b + c]
                  + cf[k, CJ3 + 3 * a + c] * cf[k, KJ3 + 3 * b + c])
        cf[k, W3 + w] = v
    wnn = cf[k, W3]
    w11 = cf[k, W3 + 1]
    w22 = cf[k, W3 + 2]
    wn1 = cf[k, W3 + 3]
    wn2 = cf[k, W3 + 4]
    w12 = cf[k, W3 + 5]
    cf[k, IWNN3] = 1.0 / wnn if wnn > 0.0 else 0.0
    c_nn = w11 * w22 - w12 * w12
    c_n1 = wn2 * w12 - wn1 * w22
    c_n2 = wn1 * w12 - wn2 * w11
    det = wnn * c_nn + wn1 * c_n1 + wn2 * c_n2
    if det > SINGULAR_DET * wnn * w11 * w22:
        inv = 1.0 / det
        cf[k, WI3] = c_nn * inv
        cf[k, WI3 + 1] = (wnn * w22 - wn2 * wn2) * inv
        cf[k, WI3 + 2] = (wnn * w11 - wn1 * wn1) * inv
        cf[k, WI3 + 3] = c_n1 * inv
        cf[k, WI3 + 4] = c_n2 * inv
        cf[k, WI3 + 5] = (wn1 * wn2 - wnn * w12) * inv
    else:  # singular: no sticking solve (the sliding and frictionless ones remain)
        for w in range(6):
            cf[k, WI3 + w] = 0.0


def _make_delassus3(parallel):
    @njit_twin(parallel)
    def delassus3(cf, cb, nc, invm, iw, first=0):
        """Fill the ``KI3, KJ3, W3, WI3, IWNN3`` columns of rows ``first .. nc``."""
        for k in prange(first, nc):
            _delassus_row3(cf, cb, k, invm, iw)
    return delassus3


delassus3 = _make_delassus3(False)
delassus3_parallel = _make_delassus3(True)


@njit(cache=True, inline="always")
def _apply_impulse3(cf, k, vel, invm, i, j, drn, dr1, dr2):
    for c in range(3):
        p = drn * cf[k, c] + dr1 * cf[k, 3 + c] + dr2 * cf[k, 6 + c]
        vel[j, c] += invm[j] * p
        vel[i, c] -= invm[i] * p
        vel[j, 3 + c] += drn * cf[k, KJ3 + c] + dr1 * cf[k, KJ3 + 3 + c] + dr2 * cf[k, KJ3 + 6 + c]
        vel[i, 3 + c] -= drn * cf[k, KI3 + c] + dr1 * cf[k, KI3 + 3 + c] + dr2 * cf[k, KI3 + 6 + c]


@njit(cache=True)
def warm_start3(cf, cb, nc, vel, invm):
    """Add the impulses already stored in the rows to the velocities."""
    for k in range(nc):
        if cf[k, RN3] != 0.0 or cf[k, R13] != 0.0 or cf[k, R23] != 0.0:
            _apply_impulse3(cf, k, vel, invm, cb[k, 0], cb[k, 1], cf[k, RN3], cf[k, R13],
                            cf[k, R23])


@njit(cache=True, fastmath={"contract"})
def sweep3(cf, cb, block_start, b_lo, b_hi, row_end, vel, invm, omega):
    """Local solves of the rows of blocks ``b_lo .. b_hi`` (as ``solve._make_sweep``; no
    relaxation in 3D, ``omega`` unused). Returns ``(sum |dr|^2, sum |r|^2)``."""
    sum_dr2 = 0.0
    sum_r2 = 0.0
    for b in range(b_lo, b_hi):
        first = block_start[b]
        for k in range(first, min(first + GS_BLOCK, row_end)):
            i = cb[k, 0]
            j = cb[k, 1]
            rn0 = cf[k, RN3]
            r10 = cf[k, R13]
            r20 = cf[k, R23]
            un, u1, u2 = local_velocity3(cf, k, vel, i, j)
            rn, r1, r2 = local_cone_solve(cf, k, un - cf[k, TARGET3], u1, u2)
            drn = rn - rn0
            dr1 = r1 - r10
            dr2 = r2 - r20
            _apply_impulse3(cf, k, vel, invm, i, j, drn, dr1, dr2)
            cf[k, RN3] = rn
            cf[k, R13] = r1
            cf[k, R23] = r2
            sum_dr2 += drn * drn + dr1 * dr1 + dr2 * dr2
            sum_r2 += rn * rn + r1 * r1 + r2 * r2
    return sum_dr2, sum_r2


gauss_seidel3 = make_gauss_seidel(False, False, sweep3)
gauss_seidel3_parallel = make_gauss_seidel(False, True, sweep3)


@njit(cache=True)
def _residual_sums3(cf, cb, k0, k1, vel):
    """``(sum res^2, sum |r|^2)`` of the Coulomb residual over rows ``k0 .. k1``: the
    natural map with De Saxce's modified velocity, ``|r - P_K(r - rho u~)|``, ``u~ = (u_n -
    target + mu |u_t|, u_t)``, ``rho = 1 / W_nn`` (as ``solve.coulomb_residual``)."""
    sum_res2 = 0.0
    sum_r2 = 0.0
    for k in range(k0, k1):
        un, u1, u2 = local_velocity3(cf, k, vel, cb[k, 0], cb[k, 1])
        mu = cf[k, MU3]
        rn = cf[k, RN3]
        r1 = cf[k, R13]
        r2 = cf[k, R23]
        rho = cf[k, IWNN3]
        ut = np.sqrt(u1 * u1 + u2 * u2)
        pn, p1, p2 = cone_projection(rn - rho * (un - cf[k, TARGET3] + mu * ut),
                                     r1 - rho * u1, r2 - rho * u2, mu)
        sum_res2 += (rn - pn) ** 2 + (r1 - p1) ** 2 + (r2 - p2) ** 2
        sum_r2 += rn * rn + r1 * r1 + r2 * r2
    return sum_res2, sum_r2


coulomb_residual3 = make_coulomb_residual(False, _residual_sums3)
coulomb_residual3_parallel = make_coulomb_residual(True, _residual_sums3)


def _make_solve3(threaded):
    """:func:`solve3` for one thread or more (``threaded``, a constant: only the twins it
    names compile), or None: as ``iparams[I_THREADS]`` says."""
    kt = 0 if threaded is None else 1 + int(threaded)

    @njit(cache=True)
    def solve3(bodies, contacts, bonds, fparams, iparams, istate, stats_row):
        """Free velocity (external forces and the cohesive ones ``bonds.fcoh``), Delassus
        blocks, warm start, Gauss-Seidel and the residual of one 3D step (``bodies.iw``
        holding the world inverse inertia at q_m, the effective one with implicit damping;
        the inverse masses are ``bonds.invm_eff``: the bodies' own without it)."""
        vel = bodies.vel
        invm = bonds.invm_eff
        fcoh = bonds.fcoh
        cf = contacts.cf
        cb = contacts.cb
        nc = istate[S_NCONTACTS]
        groups = istate[S_GROUPS:S_GROUPS + 5]
        tol = fparams[P_TOL]
        max_iter = iparams[I_MAX_ITER]
        if kt == 2 or (kt == 0 and iparams[I_THREADS] > 1):  # the parallel twins: same numbers
            free_velocity3_parallel(vel, bodies.quat, invm, bodies.inertia, bodies.iw,
                                    bodies.fext, fcoh, bonds.damp, fparams[P_DT])
            delassus3_parallel(cf, cb, nc, invm, bodies.iw)
            warm_start3(cf, cb, nc, vel, invm)
            iters, change = gauss_seidel3_parallel(cf, cb, nc, contacts.c_order, groups, vel,
                                                   invm, tol, max_iter, 1.0)
            res = coulomb_residual3_parallel(cf, cb, nc, vel)
        else:
            free_velocity3(vel, bodies.quat, invm, bodies.inertia, bodies.iw, bodies.fext,
                           fcoh, bonds.damp, fparams[P_DT])
            delassus3(cf, cb, nc, invm, bodies.iw)
            warm_start3(cf, cb, nc, vel, invm)
            iters, change = gauss_seidel3(cf, cb, nc, contacts.c_order, groups, vel, invm, tol,
                                          max_iter, 1.0)
            res = coulomb_residual3(cf, cb, nc, vel)
        stats_row[0] = iters
        stats_row[1] = change
        stats_row[2] = res
    return solve3


solve3 = _make_solve3(None)
SOLVES3 = {threaded: _make_solve3(threaded) for threaded in (False, True)}
