"""Slow, obviously-correct solutions of one 3D contact's local problem.

``u = q + W r`` (``W`` 3x3 symmetric positive definite, the row's Delassus block; ``q``
the velocity without the row's impulse, target subtracted) and the law of docs/model.md
section 4 with the Coulomb cone: ``r = 0`` if ``q_n >= 0``; else sticking ``u = 0`` with ``r`` in
the cone ``|r_t| <= mu r_n``; else sliding, ``u_n = 0``, ``r_t = mu r_n d`` with ``d`` a
unit vector and ``u_t = -lambda d``, ``lambda > 0``. The sliding solutions are found by
sampling the angle of ``d`` (1440 steps, a quarter of a degree) and refining every sign
change of ``u_t x d`` with ``scipy.optimize.brentq``: every solution, not only the first,
so a test can check that the engine's is one of them.
"""

import numpy as np
from scipy.optimize import brentq


def _slide(phi, q, w, mu):
    d = np.array([np.cos(phi), np.sin(phi)])
    den = w[0, 0] + mu * w[0, 1:] @ d
    if den <= 0.0:
        return None
    rn = -q[0] / den
    r = np.concatenate(([rn], mu * rn * d))
    u = q + w @ r
    return rn, u[1] * d[1] - u[2] * d[0], u[1:] @ d, r


def solutions(q, w, mu, samples=1440):
    """Every solution ``r`` of the local problem (a list of 3-vectors)."""
    q = np.asarray(q, float)
    w = np.asarray(w, float)
    if q[0] >= 0.0:
        return [np.zeros(3)]
    if mu == 0.0:
        return [np.array([-q[0] / w[0, 0], 0.0, 0.0])]
    found = []
    stick = -np.linalg.solve(w, q)
    if stick[0] > 0.0 and np.hypot(stick[1], stick[2]) <= mu * stick[0]:
        found.append(stick)
    phis = np.linspace(0.0, 2.0 * np.pi, samples + 1)
    vals = [_slide(p, q, w, mu) for p in phis]
    for k in range(samples):
        a, b = vals[k], vals[k + 1]
        if a is None or b is None or a[0] <= 0.0 or b[0] <= 0.0:
            continue
        if (a[1] <= 0.0) == (b[1] <= 0.0):
            continue
        root = brentq(lambda p: _slide(p, q, w, mu)[1], phis[k], phis[k + 1], xtol=1e-15)
        rn, _, dot, r = _slide(root, q, w, mu)
        if rn > 0.0 and dot < 0.0:
            found.append(r)
    return found


def natural_map_residual(r, q, w, mu):
    """``|r - P_K(r - rho u~)|`` with De Saxce's ``u~ = (u_n + mu |u_t|, u_t)``, ``rho = 1 /
    W_nn``: zero exactly at a solution."""
    u = q + w @ r
    ut = np.hypot(u[1], u[2])
    z = r - (u + np.array([mu * ut, 0.0, 0.0])) / w[0, 0]
    zt = np.hypot(z[1], z[2])
    if zt <= mu * z[0]:
        p = z
    elif mu * zt <= -z[0]:
        p = np.zeros(3)
    else:
        pn = (z[0] + mu * zt) / (1.0 + mu * mu)
        p = np.array([pn, mu * pn * z[1] / zt, mu * pn * z[2] / zt])
    return float(np.linalg.norm(r - p))
