"""The contact law in 3D (Moreau-Jean): a row's frame and lever arms, its local velocity,
and the local solve of one row on its 3x3 Delassus block with the Coulomb cone.

A contact point joins body ``i`` and body ``j`` with unit normal ``n`` (from ``i`` to
``j``) and tangents ``t1, t2`` (:func:`tangents`). With lever arms ``r_i, r_j`` from the
centroids to the point, the local velocity along each axis ``e`` of the frame is

    u_e = e . (v_j - v_i) + (r_j x e) . w_j - (r_i x e) . w_i

(``w`` the world angular velocities), and the impulse ``r_n n + r_1 t1 + r_2 t2`` acts on
``j``, its opposite on ``i``. The rows store ``r x e`` (``CI3``, ``CJ3``) and the
angular velocity a unit impulse along ``e`` gives, ``I^-1 (r x e)`` (``KI3``, ``KJ3``),
so that a sweep never multiplies by an inertia tensor.

The law (docs/model.md sections 4 and 11, the tangential law in the contact plane):
``u_n >= target`` with ``r_n >= 0`` and complementarity, ``|r_t| <= mu r_n``, and when
sliding, ``r_t = -mu r_n u_t / |u_t|``. :func:`local_cone_solve` solves one row exactly up
to its sliding direction: separation, sticking (``W^-1``), or sliding, where the friction
direction ``d`` solves a fixed point (:func:`slide_direction`) with a scan of the angle as
fallback. The target is ``laws.contact.row_target``, the same as in 2D.
"""

import numpy as np
from numba import njit

from cdem.engine.layout import (
    CI3,
    CJ3,
    GAP3,
    IWNN3,
    MU3,
    N3,
    PX3,
    PY3,
    PZ3,
    R13,
    R23,
    RN3,
    T13,
    T23,
    W3,
    WI3,
)

# The sliding direction: Newton on the direction's angle (at most SLIDE_NEWTON_ITER
# steps); if it fails, a fixed point that stops when the direction moves less than
# SLIDE_TOL, or after SLIDE_ITER iterations (then the angle is scanned in SLIDE_SCAN steps
# and the root refined by SLIDE_BISECT bisections). Newton stops at a step below
# SLIDE_TOL too.
SLIDE_TOL = 1e-14
SLIDE_NEWTON_ITER = 12
SLIDE_ITER = 50
SLIDE_SCAN = 64
SLIDE_BISECT = 60
# The secular equation of the tangential step: Newton iterations and tolerance.
SECULAR_ITER = 50
SECULAR_TOL = 1e-15


@njit(cache=True, inline="always")
def tangents(nx, ny, nz):
    """Two unit tangents of normal ``n``: ``t1 = n x e / |n x e|`` with ``e`` the world axis
    least aligned with ``n`` (the first of equals), ``t2 = n x t1``. A function of ``n``
    only, so the frame of a contact whose normal does not change does not change."""
    ax = abs(nx)
    ay = abs(ny)
    az = abs(nz)
    if ax <= ay and ax <= az:  # e = x: n x e = (0, nz, -ny)
        t1x, t1y, t1z = 0.0, nz, -ny
    elif ay <= az:  # e = y: n x e = (-nz, 0, nx)
        t1x, t1y, t1z = -nz, 0.0, nx
    else:  # e = z: n x e = (ny, -nx, 0)
        t1x, t1y, t1z = ny, -nx, 0.0
    s = 1.0 / np.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
    t1x *= s
    t1y *= s
    t1z *= s
    return (t1x, t1y, t1z, ny * t1z - nz * t1y, nz * t1x - nx * t1z, nx * t1y - ny * t1x)


@njit(cache=True, inline="always")
def fill_row3(cf, row, px, py, pz, g, nx, ny, nz, pos_m, bi, bj, mu):
    """Row ``row``'s geometry: the frame, ``r x e`` for both bodies, friction, gap, point."""
    t1x, t1y, t1z, t2x, t2y, t2z = tangents(nx, ny, nz)
    cf[row, N3] = nx
    cf[row, N3 + 1] = ny
    cf[row, N3 + 2] = nz
    cf[row, T13] = t1x
    cf[row, T13 + 1] = t1y
    cf[row, T13 + 2] = t1z
    cf[row, T23] = t2x
    cf[row, T23 + 1] = t2y
    cf[row, T23 + 2] = t2z
    for side in range(2):
        b = bi if side == 0 else bj
        col = CI3 if side == 0 else CJ3
        rx = px - pos_m[b, 0]
        ry = py - pos_m[b, 1]
        rz = pz - pos_m[b, 2]
        for a in range(3):
            ex = cf[row, 3 * a]
            ey = cf[row, 3 * a + 1]
            ez = cf[row, 3 * a + 2]
            cf[row, col + 3 * a] = ry * ez - rz * ey
            cf[row, col + 3 * a + 1] = rz * ex - rx * ez
            cf[row, col + 3 * a + 2] = rx * ey - ry * ex
    cf[row, MU3] = mu
    cf[row, GAP3] = g
    cf[row, PX3] = px
    cf[row, PY3] = py
    cf[row, PZ3] = pz


@njit(cache=True, inline="always")
def local_velocity3(cf, k, vel, i, j):
    """``(u_n, u_1, u_2)`` of row ``k`` at the velocities ``vel[n, 6]``."""
    dvx = vel[j, 0] - vel[i, 0]
    dvy = vel[j, 1] - vel[i, 1]
    dvz = vel[j, 2] - vel[i, 2]
    wix = vel[i, 3]
    wiy = vel[i, 4]
    wiz = vel[i, 5]
    wjx = vel[j, 3]
    wjy = vel[j, 4]
    wjz = vel[j, 5]
    u0 = (cf[k, 0] * dvx + cf[k, 1] * dvy + cf[k, 2] * dvz
          + cf[k, CJ3] * wjx + cf[k, CJ3 + 1] * wjy + cf[k, CJ3 + 2] * wjz
          - cf[k, CI3] * wix - cf[k, CI3 + 1] * wiy - cf[k, CI3 + 2] * wiz)
    u1 = (cf[k, 3] * dvx + cf[k, 4] * dvy + cf[k, 5] * dvz
          + cf[k, CJ3 + 3] * wjx + cf[k, CJ3 + 4] * wjy + cf[k, CJ3 + 5] * wjz
          - cf[k, CI3 + 3] * wix - cf[k, CI3 + 4] * wiy - cf[k, CI3 + 5] * wiz)
    u2 = (cf[k, 6] * dvx + cf[k, 7] * dvy + cf[k, 8] * dvz
          + cf[k, CJ3 + 6] * wjx + cf[k, CJ3 + 7] * wjy + cf[k, CJ3 + 8] * wjz
          - cf[k, CI3 + 6] * wix - cf[k, CI3 + 7] * wiy - cf[k, CI3 + 8] * wiz)
    return u0, u1, u2


@njit(cache=True, inline="always")
def _tangential_step(g1, g2, a11, a12, a22):
    """The unit ``d`` and ``lambda >= 0`` with ``(A + lambda I) d = -g`` (``A`` SPD 2x2),
    or ``lambda = 0`` and ``d = -A^-1 g`` when that is not longer than 1: Newton on the
    secular equation ``1 / |x(lambda)| = 1`` (concave and increasing: monotone from 0)."""
    lam = 0.0
    x1 = 0.0
    x2 = 0.0
    for _ in range(SECULAR_ITER):
        b11 = a11 + lam
        b22 = a22 + lam
        det = b11 * b22 - a12 * a12
        if det <= 0.0:
            break
        x1 = -(b22 * g1 - a12 * g2) / det
        x2 = -(-a12 * g1 + b11 * g2) / det
        nx2 = x1 * x1 + x2 * x2
        if nx2 == 0.0:
            break
        norm = np.sqrt(nx2)
        if lam == 0.0 and norm <= 1.0:
            return x1, x2, 0.0  # inside the disc: sticking in the plane
        # y = (A + lam I)^-1 x; d|x|/dlam = -(x . y) / |x|
        y1 = (b22 * x1 - a12 * x2) / det
        y2 = (-a12 * x1 + b11 * x2) / det
        phi = 1.0 / norm - 1.0
        dphi = (x1 * y1 + x2 * y2) / (nx2 * norm)
        step = phi / dphi
        lam_new = lam - step
        if lam_new < 0.0:
            lam_new = 0.5 * lam
        if abs(lam_new - lam) <= SECULAR_TOL * max(lam_new, 1e-300) or abs(phi) <= SECULAR_TOL:
            lam = lam_new
            break
        lam = lam_new
    norm = np.sqrt(x1 * x1 + x2 * x2)
    if norm > 0.0:
        return x1 / norm, x2 / norm, lam
    return x1, x2, lam


@njit(cache=True, inline="always")
def _slide_residual(phi, qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu):
    """At friction direction angle ``phi``: ``(r_n, cross(u_t, d), u_t . d)``."""
    d1 = np.cos(phi)
    d2 = np.sin(phi)
    den = wnn + mu * (wn1 * d1 + wn2 * d2)
    if den <= 0.0:
        return -1.0, 0.0, 1.0
    rn = -qn / den
    u1 = q1 + rn * (wn1 + mu * (w11 * d1 + w12 * d2))
    u2 = q2 + rn * (wn2 + mu * (w12 * d1 + w22 * d2))
    return rn, u1 * d2 - u2 * d1, u1 * d1 + u2 * d2


@njit(cache=True, inline="always")
def _slide_newton(qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu, d1, d2):
    """Newton on the angle of the friction direction ``d`` for ``f = cross(u_t, d) = 0``
    (the slip parallel to ``d``), from ``(d1, d2)``: a step of angle ``t = -f / f'`` moves
    ``d`` to ``(d + t d_perp) / |d + t d_perp|`` (``d_perp = (-d2, d1)``, no trigonometry;
    the tangent of the angle step, quadratic near the root all the same). With ``r_n(d) =
    -q_n / den``, ``den = W_nn + mu W_nt . d``, ``g = W_tn + mu W_tt d``, ``u_t = q_t + r_n
    g``: ``f' = cross(r_n' g + r_n mu W_tt d_perp, d) + u_t . d`` and ``r_n' = -r_n mu
    W_nt . d_perp / den``. Returns ``(r_n, d1, d2, ok)``: ``ok`` when the step fell below
    ``SLIDE_TOL`` at a root with ``r_n > 0`` and the slip opposite to ``d``."""
    for _ in range(SLIDE_NEWTON_ITER):
        den = wnn + mu * (wn1 * d1 + wn2 * d2)
        if den <= 0.0:
            break
        rn = -qn / den
        g1 = wn1 + mu * (w11 * d1 + w12 * d2)
        g2 = wn2 + mu * (w12 * d1 + w22 * d2)
        u1 = q1 + rn * g1
        u2 = q2 + rn * g2
        rnp = -rn * mu * (wn2 * d1 - wn1 * d2) / den
        up1 = rnp * g1 + rn * mu * (w12 * d1 - w11 * d2)
        up2 = rnp * g2 + rn * mu * (w22 * d1 - w12 * d2)
        fp = up1 * d2 - up2 * d1 + u1 * d1 + u2 * d2
        if fp == 0.0:
            break
        t = -(u1 * d2 - u2 * d1) / fp
        e1 = d1 - t * d2
        e2 = d2 + t * d1
        s = 1.0 / np.sqrt(e1 * e1 + e2 * e2)
        d1 = e1 * s
        d2 = e2 * s
        if abs(t) <= SLIDE_TOL:
            den = wnn + mu * (wn1 * d1 + wn2 * d2)
            if den <= 0.0:
                break
            rn = -qn / den
            u1 = q1 + rn * (wn1 + mu * (w11 * d1 + w12 * d2))
            u2 = q2 + rn * (wn2 + mu * (w12 * d1 + w22 * d2))
            return rn, d1, d2, rn > 0.0 and u1 * d1 + u2 * d2 <= 0.0
    return 0.0, d1, d2, False


@njit(cache=True)
def slide_direction(qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu, d1, d2):
    """The sliding solution of one row from the velocity ``q`` without its impulse: the
    unit friction direction ``d`` (starting from ``(d1, d2)``) with ``r_n = -q_n / (W_nn +
    mu W_nt . d) > 0`` and the slip ``u_t = q_t + r_n (W_tn + mu W_tt d)`` opposite to
    ``d``. Newton on the angle (:func:`_slide_newton`: three to five steps from the
    sticking trial's direction, about a tenth of the fixed point's time on a settled pile);
    where it fails, a fixed point on ``d`` (each step solving the tangential equations
    exactly for the current ``r_n``), and a scan of the angle with bisection if it does
    not settle. Returns ``(r_n, d1, d2, ok)``."""
    rn, e1, e2, ok = _slide_newton(qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu, d1, d2)
    if ok:
        return rn, e1, e2, True
    return slide_fixed_point(qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu, d1, d2)


@njit(cache=True)
def slide_fixed_point(qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu, d1, d2):
    """:func:`slide_direction`'s fallback, the same answer: the fixed point on ``d`` from
    ``(d1, d2)`` and the scan of the angle. Returns ``(r_n, d1, d2, ok)``."""
    rn = 0.0
    for _ in range(SLIDE_ITER):
        den = wnn + mu * (wn1 * d1 + wn2 * d2)
        if den <= 0.0:
            break
        rn = -qn / den
        if rn <= 0.0:
            break
        e1, e2, lam = _tangential_step(q1 + rn * wn1, q2 + rn * wn2, rn * mu * w11,
                                       rn * mu * w12, rn * mu * w22)
        moved = abs(e1 - d1) + abs(e2 - d2)
        d1 = e1
        d2 = e2
        if moved <= SLIDE_TOL:
            den = wnn + mu * (wn1 * d1 + wn2 * d2)
            if den > 0.0 and lam > 0.0:
                return -qn / den, d1, d2, True
            break
    # Scan: the roots of cross(u_t, d) with r_n > 0 and u_t . d < 0; the first found.
    step = 2.0 * np.pi / SLIDE_SCAN
    a = 0.0
    rn_a, f_a, dot_a = _slide_residual(a, qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu)
    for s in range(1, SLIDE_SCAN + 1):
        b = s * step
        rn_b, f_b, dot_b = _slide_residual(b, qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu)
        if rn_a > 0.0 and rn_b > 0.0 and (f_a <= 0.0) != (f_b <= 0.0) and (dot_a < 0.0
                                                                          or dot_b < 0.0):
            lo = a
            hi = b
            f_lo = f_a
            for _ in range(SLIDE_BISECT):
                mid = 0.5 * (lo + hi)
                rn_m, f_m, dot_m = _slide_residual(mid, qn, q1, q2, wnn, wn1, wn2, w11, w12,
                                                   w22, mu)
                if (f_m <= 0.0) == (f_lo <= 0.0):
                    lo = mid
                    f_lo = f_m
                else:
                    hi = mid
            mid = 0.5 * (lo + hi)
            rn_m, f_m, dot_m = _slide_residual(mid, qn, q1, q2, wnn, wn1, wn2, w11, w12, w22,
                                               mu)
            if rn_m > 0.0 and dot_m <= 0.0:
                return rn_m, np.cos(mid), np.sin(mid), True
        a = b
        rn_a = rn_b
        f_a = f_b
        dot_a = dot_b
    return rn, d1, d2, False


@njit(cache=True, inline="always")
def local_cone_solve(cf, k, an, a1, a2):
    """The local solve of row ``k``: ``u_n >= 0 _|_ r_n >= 0`` and Coulomb's cone.

    ``(an, a1, a2)`` is the row's current local velocity with the target subtracted from
    the normal part (its current impulse ``r0`` included); with ``q = a - W r0`` the
    velocity without this row: separation if ``q_n >= 0``; frictionless ``r_n = -q_n /
    W_nn``; sticking ``r = r0 - W^-1 a`` if in the cone; else sliding
    (:func:`slide_direction`, started from the sticking impulse's direction). Returns
    ``(r_n, r_1, r_2)``."""
    rn0 = cf[k, RN3]
    r10 = cf[k, R13]
    r20 = cf[k, R23]
    wnn = cf[k, W3]
    w11 = cf[k, W3 + 1]
    w22 = cf[k, W3 + 2]
    wn1 = cf[k, W3 + 3]
    wn2 = cf[k, W3 + 4]
    w12 = cf[k, W3 + 5]
    qn = an - wnn * rn0 - wn1 * r10 - wn2 * r20
    if qn >= 0.0:
        return 0.0, 0.0, 0.0
    mu = cf[k, MU3]
    if mu == 0.0:
        return -qn * cf[k, IWNN3], 0.0, 0.0
    rn = rn0 - (cf[k, WI3] * an + cf[k, WI3 + 3] * a1 + cf[k, WI3 + 4] * a2)
    r1 = r10 - (cf[k, WI3 + 3] * an + cf[k, WI3 + 1] * a1 + cf[k, WI3 + 5] * a2)
    r2 = r20 - (cf[k, WI3 + 4] * an + cf[k, WI3 + 5] * a1 + cf[k, WI3 + 2] * a2)
    if rn > 0.0 and r1 * r1 + r2 * r2 <= (mu * rn) ** 2:
        return rn, r1, r2
    q1 = a1 - wn1 * rn0 - w11 * r10 - w12 * r20
    q2 = a2 - wn2 * rn0 - w12 * r10 - w22 * r20
    rt = np.sqrt(r1 * r1 + r2 * r2)
    if rt > 0.0:
        d1 = r1 / rt
        d2 = r2 / rt
    else:
        qt = np.sqrt(q1 * q1 + q2 * q2)
        d1 = -q1 / qt if qt > 0.0 else 1.0
        d2 = -q2 / qt if qt > 0.0 else 0.0
    rn, d1, d2, ok = slide_direction(qn, q1, q2, wnn, wn1, wn2, w11, w12, w22, mu, d1, d2)
    if not ok or rn <= 0.0:
        return -qn * cf[k, IWNN3], 0.0, 0.0  # no sliding solution found: frictionless
    return rn, mu * rn * d1, mu * rn * d2


@njit(cache=True, inline="always")
def cone_projection(zn, z1, z2, mu):
    """The projection of ``z`` on the cone ``|r_t| <= mu r_n``."""
    zt = np.sqrt(z1 * z1 + z2 * z2)
    if zt <= mu * zn:
        return zn, z1, z2
    if mu * zt <= -zn or (mu == 0.0 and zn <= 0.0):
        return 0.0, 0.0, 0.0
    proj = (zn + mu * zt) / (1.0 + mu * mu)
    if zt == 0.0:
        return proj, 0.0, 0.0
    return proj, mu * proj * z1 / zt, mu * proj * z2 / zt
