"""The contact law (2D, Moreau-Jean): a contact row's target, its lever arms, and the
exact local solve of one row.

A contact point joins body ``i`` and body ``j`` with unit normal ``n`` (from ``i`` to
``j``) and tangent ``t = (-n_y, n_x)``. Its local relative velocity is ``u = H^T v``
with

    u_n = n . (v_j - v_i) + w_j (r_j x n) - w_i (r_i x n)
    u_t = t . (v_j - v_i) + w_j (r_j x t) - w_i (r_i x t)

(``r`` the lever arms from the centres to the point, ``a x b = a_x b_y - a_y b_x``).
The impulse ``r_n n + r_t t`` acts on ``j`` and its opposite on ``i``.

The law, at velocity level (docs/model.md section 4): ``u_n >= target`` with ``r_n >= 0`` and
complementarity, and Coulomb's law ``|r_t| <= mu r_n``, sliding opposite to ``u_t``.
``target`` (:func:`row_target`) carries the anticipated gap, the restitution and the
overlap recovery. The row's Delassus block and the inverses its local solve reads
(:func:`delassus_block`, :func:`delassus_inverse`); the local 2x2 problem is solved
exactly by enumerating its cases (separation, sticking, sliding either way), as in Jean
(1999); the solver-independent residual (:func:`coulomb_residual_row`, the projection
:func:`project_cone`). Every helper the solver's loops inline takes scalars, or one
array read at fixed rows (docs/architecture.md, *What inlining costs*). The rows are laid
out as :mod:`cdem.engine.layout` says (``CONTACT_COLUMNS``). The law's parameters are
declared at the end (:class:`ContactParams`).
"""

from dataclasses import dataclass

from numba import njit

from cdem.args import Bound, check_fields
from cdem.engine.layout import (
    GAP,
    I11,
    I12,
    I22,
    ISM,
    ISP,
    IWNN,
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
    WNN,
    WNT,
    WTT,
)

# W is treated as singular below this relative determinant (e.g. a body free to
# rotate only, touched through its centre).
SINGULAR_DET = 1e-12


@njit(cache=True, inline="always")
def row_target(g, e, lasting, un_minus, theta, h, rec_rate, rec_speed):
    """The velocity ``u_n`` a row of gap ``g`` must reach.

    Apart (``g > 0``): ``-g / (theta h)``, so the row acts only if the point would
    close within the step. Touching or overlapping: Newton's law ``u_n+ >= -e u_n-``
    with ``u_n-`` the row's normal velocity before the step (:func:`local_velocity`);
    a ``lasting`` contact (one that carried an impulse in the previous step) rebounds
    only from an approach (else a body at rest on an overlap chatters), a newly active
    one takes ``u_n-`` whatever its sign (so that a separating contact closed by a
    neighbour's impact gains no energy); then raised to the overlap recovery
    ``min(rec_rate (-g) / (theta h), rec_speed)``. Scalars only: the narrow-phase loop
    inlines it (``detect.detect_range``).
    """
    if g > 0.0:
        return -g / (theta * h)
    target = 0.0
    if e > 0.0:
        if lasting:
            target = -e * min(un_minus, 0.0)
        else:
            target = -e * un_minus
    if rec_speed > 0.0:
        rec = min(rec_rate * (-g) / (theta * h), rec_speed)
        target = max(target, rec)
    return target


@njit(cache=True, inline="always")
def local_velocity(vel, i, j, nx, ny, rin, rit, rjn, rjt):
    """``(u_n, u_t)`` of a row (normal ``(nx, ny)``, lever-arm moments ``rin`` .. ``rjt``)
    between bodies ``i`` and ``j`` at the velocities ``vel`` (the module docstring)."""
    dvx = vel[j, 0] - vel[i, 0]
    dvy = vel[j, 1] - vel[i, 1]
    un = nx * dvx + ny * dvy + vel[j, 2] * rjn - vel[i, 2] * rin
    ut = -ny * dvx + nx * dvy + vel[j, 2] * rjt - vel[i, 2] * rit
    return un, ut


@njit(cache=True, inline="always")
def fill_row(cf, row, px, py, g, nx, ny, xi, yi, xj, yj, mu):
    """Row ``row``'s geometry: the normal, the lever-arm moments ``r x n`` and ``r x t``
    of both bodies (centres ``(xi, yi)``, ``(xj, yj)``), friction, gap and point."""
    rix = px - xi
    riy = py - yi
    rjx = px - xj
    rjy = py - yj
    cf[row, NX] = nx
    cf[row, NY] = ny
    cf[row, RIN] = rix * ny - riy * nx
    cf[row, RIT] = rix * nx + riy * ny  # r x t with t = (-n_y, n_x)
    cf[row, RJN] = rjx * ny - rjy * nx
    cf[row, RJT] = rjx * nx + rjy * ny
    cf[row, MU] = mu
    cf[row, GAP] = g
    cf[row, PX] = px
    cf[row, PY] = py


@njit(cache=True, inline="always")
def local_coulomb_solve(cf, k, an, at):
    """Exact local solve of row ``k``: ``u_n >= 0 _|_ r_n >= 0`` and Coulomb.

    ``an = u_n - target`` and ``at = u_t`` are the row's current local velocity
    (with its current impulse ``r0 = (cf[k, RN], cf[k, RT])`` included); the new
    impulse ``r`` makes ``u + W (r - r0)`` satisfy the law. With
    ``q = a - W r0`` the velocity without this row: separation if ``q_n >= 0``;
    sticking ``r = r0 - W^-1 a`` if inside the cone; else sliding
    ``r_t = s mu r_n``, ``r_n = -q_n / (W_nn + s mu W_nt)`` for the sign ``s``
    whose slip ``u_t`` does not have the sign of ``s``. Uses the precomputed
    ``IWNN = 1 / W_nn``, ``W^-1`` (``I11, I12, I22``) and ``ISP, ISM =
    1 / (W_nn +- mu W_nt)`` (0 where undefined). Returns ``(r_n, r_t)``.
    """
    rn0 = cf[k, RN]
    rt0 = cf[k, RT]
    wnt = cf[k, WNT]
    qn = an - cf[k, WNN] * rn0 - wnt * rt0
    if qn >= 0.0:
        return 0.0, 0.0
    mu = cf[k, MU]
    if mu == 0.0:
        return -qn * cf[k, IWNN], 0.0
    i12 = cf[k, I12]
    rn = rn0 - (cf[k, I11] * an + i12 * at)
    rt = rt0 - (i12 * an + cf[k, I22] * at)
    if rn > 0.0 and abs(rt) <= mu * rn:
        return rn, rt
    wtt = cf[k, WTT]
    qt = at - wnt * rn0 - wtt * rt0
    s = 1.0 if rt > 0.0 else -1.0
    for _ in range(2):
        rn = -qn * (cf[k, ISP] if s > 0.0 else cf[k, ISM])
        ut = (wnt + s * mu * wtt) * rn + qt
        if rn > 0.0 and s * ut <= 0.0:
            return rn, s * mu * rn
        s = -s
    # Only reached for a singular W: the frictionless impulse is feasible.
    return -qn * cf[k, IWNN], 0.0


@njit(cache=True, inline="always")
def relax(rn0, rt0, rn, rt, omega, mu):
    """``r0 + omega (r - r0)`` projected on the cone ``|r_t| <= mu r_n``, ``r_n >= 0``
    (the tangential part clipped at fixed ``r_n``: the local law's own sliding
    projection)."""
    rn = rn0 + omega * (rn - rn0)
    rt = rt0 + omega * (rt - rt0)
    if rn <= 0.0:
        return 0.0, 0.0
    lim = mu * rn
    if rt > lim:
        rt = lim
    elif rt < -lim:
        rt = -lim
    return rn, rt


@njit(cache=True, inline="always")
def delassus_block(nx, ny, rin, rit, rjn, rjt, mxi, myi, mri, mxj, myj, mrj):
    """A row's Delassus block ``W = H^T M^-1 H``: ``(W_nn, W_nt, W_tt)`` from its normal,
    its lever-arm moments and the two bodies' inverse masses per degree of freedom."""
    tx = -ny
    ty = nx
    mx = mxi + mxj
    my = myi + myj
    wnn = mx * nx * nx + my * ny * ny + mri * rin ** 2 + mrj * rjn ** 2
    wnt = mx * nx * tx + my * ny * ty + mri * rin * rit + mrj * rjn * rjt
    wtt = mx * tx * tx + my * ty * ty + mri * rit ** 2 + mrj * rjt ** 2
    return wnn, wnt, wtt


@njit(cache=True, inline="always")
def delassus_inverse(wnn, wnt, wtt, mu):
    """What :func:`local_coulomb_solve` reads of ``W``: ``(1 / W_nn, W^-1_11, W^-1_12,
    W^-1_22, 1 / (W_nn + mu W_nt), 1 / (W_nn - mu W_nt))``, 0 where undefined (``W``
    singular below :data:`SINGULAR_DET` relative)."""
    iwnn = 1.0 / wnn if wnn > 0.0 else 0.0
    det = wnn * wtt - wnt * wnt
    if det > SINGULAR_DET * wnn * wtt:
        i11 = wtt / det
        i12 = -wnt / det
        i22 = wnn / det
    else:
        i11 = 0.0
        i12 = 0.0
        i22 = 0.0
    sp = wnn + mu * wnt
    sm = wnn - mu * wnt
    isp = 1.0 / sp if sp > 0.0 else 0.0
    ism = 1.0 / sm if sm > 0.0 else 0.0
    return iwnn, i11, i12, i22, isp, ism


@njit(cache=True, inline="always")
def project_cone(zn, zt, mu):
    """The projection of ``(z_n, z_t)`` on the friction cone ``|z_t| <= mu z_n``."""
    if abs(zt) <= mu * zn:
        return zn, zt
    if mu * abs(zt) <= -zn or (mu == 0.0 and zn <= 0.0):
        return 0.0, 0.0
    s = 1.0 if zt > 0.0 else -1.0
    proj = (zn + mu * s * zt) / (1.0 + mu * mu)
    return proj, mu * s * proj


@njit(cache=True, inline="always")
def coulomb_residual_row(rn, rt, an, ut, mu, rho):
    """A row's squared residual of the Coulomb law, solver-independent: the natural map
    with De Saxce's modified velocity ``u~ = (u_n - target + mu |u_t|, u_t)`` (``an = u_n
    - target``), ``|r - P_K(r - rho u~)|^2`` with ``rho = 1 / W_nn``."""
    pn, pt = project_cone(rn - rho * (an + mu * abs(ut)), rt - rho * ut, mu)
    return (rn - pn) ** 2 + (rt - pt) ** 2


# --- the parameters of the law (Python) ----------------------------------------------------

# Declared once (issue 25): ContactParams and the Scene check them, and the YAML's contact
# and solver sections (cdem.spec) take their fields from here.
CONTACT_PARAMETERS = {
    "mu": Bound(0.0, "Coulomb friction coefficient [-]", ge=0, what="friction"),
    "e": Bound(0.0, "normal restitution (Newton) [-]", ge=0, le=1, what="restitution"),
}
# The overlap recovery of row_target (one setting for the whole scene).
RECOVERY_PARAMETERS = {
    "recovery_speed": Bound(
        0.0, "cap on the speed at which overlaps are pushed apart [d/t0]; 0 = pure "
        "Moreau-Jean: overlaps never grow but are not corrected", ge=0),
    "recovery_rate": Bound(
        0.2, "fraction of an overlap removed per step, bounded by recovery_speed [-]",
        ge=0, le=1),
}


@dataclass(frozen=True)
class ContactParams:
    """The contact law's constants between two materials (docs/model.md section 4),
    checked when made (:data:`CONTACT_PARAMETERS`): ``mu`` Coulomb's coefficient,
    ``e`` Newton's normal restitution."""

    mu: float = CONTACT_PARAMETERS["mu"].default
    e: float = CONTACT_PARAMETERS["e"].default

    def __post_init__(self):
        check_fields(self, CONTACT_PARAMETERS)
