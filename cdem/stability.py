"""Critical time step of the explicit cohesive forces (docs/model.md section 5.7).

The springs and dashpots are linearised about the current configuration by the law
itself (:func:`cdem.engine.laws.cohesion.interaction_tangents`): interaction ``k``
contributes ``J^T (kn n n^T + kt t t^T) J`` to the stiffness ``K`` (the same with ``cn,
ct`` to the damping ``C``), in the law's own frame. On the free degrees of freedom, the
largest eigenvalue of ``M^-1/2 K M^-1/2`` is ``w_max^2`` (Lanczos,
``scipy.sparse.linalg.eigsh``).

The step of docs/model.md section 3 at ``theta = 0.5`` is Stoermer-Verlet for the springs:
stable for ``h w < 2``. An explicit dashpot (velocity ``v_n``) lowers the limit:
for one mode ``x_m = x + h v / 2``, ``v' = v - h (w^2 x_m + c v)``,
``x' = x_m + h v' / 2`` is stable while the spectral radius of its 2x2
amplification matrix is <= 1, which is solved for ``h`` by bisection with the
top stiffness mode's ``w`` and its modal damping ``c = u^T C~ u``, and capped by
``2 / lambda_max(M^-1 C)`` (the dashpots alone). With implicit own-body
damping the step's mass is ``M + h D`` (``D`` each body's own dashpot): the
same one-mode test with ``K`` and ``C`` scaled by ``(M + h D)^-1/2``, solved
for ``h`` by bisection.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh

from cdem.engine import layout as lay
from cdem.engine.arrays import bond_arrays
from cdem.engine.laws.cohesion import interaction_tangents, own_damping

# Bisection resolution on the critical step, relative.
BISECTION_RTOL = 1e-6


def assemble(pos, ang, bb, bf, mode, stiff=(lay.KN, lay.KT)):
    """Sparse ``3n x 3n`` matrix ``sum J^T (a n n^T + b t t^T) J`` of the interactions,
    each linearised by the law's own :func:`cdem.engine.laws.cohesion.interaction_tangents`
    (``stiff``: the row columns ``a, b``)."""
    n = len(pos)
    if len(bb) == 0:
        return sp.csr_matrix((3 * n, 3 * n))
    elem = interaction_tangents(pos, ang, bb, bf, mode, stiff)
    dofs = np.column_stack((3 * bb[:, 0], 3 * bb[:, 0] + 1, 3 * bb[:, 0] + 2,
                            3 * bb[:, 1], 3 * bb[:, 1] + 1, 3 * bb[:, 1] + 2))
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    return sp.coo_matrix((elem.ravel(), (rows, cols)), shape=(3 * n, 3 * n)).tocsr()


def _largest(mat):
    if mat.shape[0] == 0 or mat.nnz == 0:
        return 0.0, None
    if mat.shape[0] <= 3:
        w, v = np.linalg.eigh(mat.toarray())
        return float(w[-1]), v[:, -1]
    # A fixed start vector: ARPACK's default is random, which made the critical step
    # (and a damping choice made near it) differ in its last digits between processes.
    start = np.random.default_rng(0).uniform(0.5, 1.5, mat.shape[0])
    w, v = eigsh(mat, k=1, which="LA", tol=1e-8, v0=start)
    return float(w[0]), v[:, 0]


def _damped_limit(omega, c):
    """Largest h with a stable explicit damped Stoermer-Verlet step for one mode."""
    def radius(h):
        # x_m = x + h v / 2; v' = v - h (w^2 x_m + c v); x' = x_m + h v' / 2
        a = np.array([[1.0, 0.5 * h], [0.0, 1.0]])
        kick = np.array([[1.0, 0.0], [-h * omega**2, 1.0 - h * c]])
        amp = a @ kick @ a
        return max(abs(np.linalg.eigvals(amp)))
    lo, hi = 0.0, 2.0 / omega
    if radius(hi * (1 - 1e-12)) <= 1.0 + 1e-12:
        return hi
    while hi - lo > BISECTION_RTOL * hi:
        mid = 0.5 * (lo + hi)
        if radius(mid) <= 1.0 + 1e-12:
            lo = mid
        else:
            hi = mid
    return lo


def own_damping_diagonal(bb, bf, n_bodies):
    """Each body's own dashpot coefficient per degree of freedom, (n, 3), as the
    kernel puts it in the effective mass (:func:`cdem.engine.laws.cohesion.own_damping`)."""
    bonds = bond_arrays(bb, bf, n_bodies, np.zeros((n_bodies, 3)), False)
    damp = np.zeros((n_bodies, 3))
    own_damping(bonds.adj_start, bonds.adj, bonds.bf, bonds.b_state, damp)
    return damp


def _implicit_limit(k, c, m_free, d, omega):
    """Largest stable ``h`` with each body's own dashpot in the mass ``A = M + h D``.

    The step is then ``v' = v + h A^-1 (-K x_m - C v)``: per mode the explicit
    damped scheme with ``w(h)^2 = lambda_max(A^-1/2 K A^-1/2)`` and the modal
    damping ``c(h)`` of ``A^-1/2 C A^-1/2`` on that mode, and
    ``h lambda_max(A^-1 C) <= 2``. Both are checked at each ``h`` of a
    bisection in ``log h`` from the undamped limit ``2 / w``. ``d``: each free degree of
    freedom's own dashpot (the diagonal of ``D``), ``m_free`` its mass.
    """

    def stable(h):
        scale = sp.diags(1.0 / np.sqrt(m_free + h * d))
        lam, mode = _largest((scale @ k @ scale).tocsr())
        c_tilde = (scale @ c @ scale).tocsr()
        lam_c, _ = _largest(c_tilde)
        if h * lam_c > 2.0:
            return False
        if lam <= 0.0:
            return True
        return h <= _damped_limit(math.sqrt(lam), float(mode @ (c_tilde @ mode)))

    lo = 0.0
    hi = 2.0 / omega
    while stable(hi):
        lo = hi
        hi *= 2.0
        if hi > 1e6 / omega:
            return math.inf
    if lo == 0.0:
        lo = hi / 2.0
        while not stable(lo):
            hi = lo
            lo /= 2.0
    while hi / lo > 1.0 + 1e-3:
        mid = math.sqrt(lo * hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return lo


def choose_damping(requested: str, dt: float, limit_of, stacklevel: int = 4) -> str:
    """The dashpots' treatment for ``requested`` (``auto``, ``explicit``, ``implicit``) at
    step ``dt``: ``auto`` takes explicit dashpots when ``dt`` is within their predicted
    limit (``limit_of("explicit")``) and implicit ones otherwise; a ``RuntimeWarning``
    when ``dt`` exceeds the predicted limit of the treatment used (2D's ``Scene`` and
    ``Scene3D`` alike)."""
    import warnings

    limit = None
    if requested == "auto":
        limit = limit_of("explicit")
        used = "implicit" if dt > limit else "explicit"
    else:
        used = requested
    if used == "implicit" or limit is None:
        limit = limit_of(used)
    if dt > limit:
        warnings.warn(f"dt = {dt:g} exceeds the predicted critical step {limit:.3g} of the "
                      f"cohesive forces with {used} damping: the run is expected to blow up",
                      RuntimeWarning, stacklevel=stacklevel)
    return used


def _explicit_limit(c_tilde, lam_k, mode_k):
    """The explicit dashpots' limit: the damped one-mode limit of the top stiffness mode
    (eigenvalue ``lam_k``, vector ``mode_k``) with its modal damping, capped by ``2 /
    lambda_max(c_tilde)`` (``M^-1/2``-scaled matrices)."""
    omega = math.sqrt(lam_k)
    modal_c = float(mode_k @ (c_tilde @ mode_k))
    lam_c, _ = _largest(c_tilde)
    limit = _damped_limit(omega, modal_c)
    if lam_c > 0.0:
        limit = min(limit, 2.0 / lam_c)
    return limit


def critical_dt(pos, ang, mass, inertia, free, bb, bf, alive, mode="objective",
                damping="explicit"):
    """Predicted largest stable step; ``math.inf`` without alive interactions.

    ``free[n, 3]`` marks the free degrees of freedom; ``damping`` is
    ``"explicit"``, ``"implicit"`` (own-body dashpots in the effective mass) or
    ``"none"``.
    """
    keep = np.asarray(alive, bool)
    bb, bf = bb[keep], bf[keep]
    if len(bb) == 0:
        return math.inf
    m = np.column_stack((mass, mass, inertia)).ravel()
    idx = np.flatnonzero(np.asarray(free, bool).ravel())
    if idx.size == 0:
        return math.inf
    scale = sp.diags(1.0 / np.sqrt(m[idx]))
    k = assemble(pos, ang, bb, bf, mode)[idx][:, idx]
    k_tilde = (scale @ k @ scale).tocsr()
    lam_k, mode_k = _largest(k_tilde)
    if lam_k <= 0.0:
        return math.inf
    omega = math.sqrt(lam_k)
    if damping == "none":
        return 2.0 / omega
    c = assemble(pos, ang, bb, bf, mode, stiff=(lay.CN, lay.CT))[idx][:, idx]
    if damping == "implicit":
        d = own_damping_diagonal(bb, bf, len(pos)).ravel()[idx]
        return _implicit_limit(k, c, m[idx], d, omega)
    return _explicit_limit((scale @ c @ scale).tocsr(), lam_k, mode_k)


# -- solver.dt: auto ------------------------------------------------------------------------

# The step's relative error on E_M and on the peak stress (the larger of the two) against
# the step over the springs' own limit 2 / w_max (critical_dt(..., damping="none")),
# measured against a dt = 0.0125 reference: (ratio, error) rows, ratio increasing.
# From docs/auto-calibration.md (scripts/auto_calibration.py, 2026-12-22): the benchmark's
# material at 1000 grains, one sample, dt 0.025 to 0.8. The benchmark's own (5000 grains)
# against its dt = 0.0125 reference is not measured yet.
AUTO_CALIBRATION: tuple[tuple[float, float], ...] = (
    (0.115, 0.00108), (0.23, 0.01359), (0.46, 0.01498), (0.9201, 0.01839),
    (1.8401, 0.01244), (3.6803, 0.0136))
# The calibration's errors are one sample's: a step is taken only if every calibrated
# step up to it erred by at most this share of the budget.
AUTO_MARGIN = 0.75
# Never more than this share of the predicted stable step of the damping treatment used.
AUTO_STABILITY_SHARE = 0.5
# The platen travels at most budget x the median tension break displacement in a step
# (a break is then resolved to within the budget of its threshold, whatever the rate).
AUTO_RATE_SHARE = 1.0
# Gauss-Seidel tolerance: the default within a budget of 1 % (docs/accuracy.md: E_M
# and the peak stress move by < 0.3 % from tol 1e-4 to 1e-7), tighter in proportion below.
AUTO_TOL = 1.666e-4
AUTO_TOL_BUDGET = 0.01


def auto_step(budget: float, springs_dt: float, damped_dt: float, platen_speed: float,
              break_displacement: float, calibration=None) -> dict:
    """The step and tolerance of ``solver.dt: auto`` for an error budget on E_M and the
    peak stress, and why: the smallest of

    - ``accuracy``: the largest calibrated ``dt / springs_dt`` whose error, and that of
      every smaller calibrated step, is at most ``AUTO_MARGIN x budget``, times
      ``springs_dt`` (the undamped springs' predicted limit, :func:`critical_dt` with
      ``damping="none"``);
    - ``stability``: ``AUTO_STABILITY_SHARE`` of ``damped_dt``, the predicted limit of
      the damping treatment the run uses;
    - ``loading``: ``AUTO_RATE_SHARE x budget x break_displacement / platen_speed``.

    Returns ``{"dt", "tol", "limit", "error_budget", "springs_dt", "damped_dt",
    "rate_dt", "accuracy_ratio"}``. Raises ``ValueError`` when no calibrated step
    meets the budget (the budget is below the calibration's noise)."""
    rows = AUTO_CALIBRATION if calibration is None else calibration
    if not rows:
        raise ValueError("solver.dt: auto has no calibration in this cdem (AUTO_CALIBRATION "
                         "in cdem/stability.py is empty); give solver.dt")
    ratio, worst = None, 0.0
    for r, err in sorted(rows):
        worst = max(worst, err)
        if worst > AUTO_MARGIN * budget:
            break
        ratio = r
    if ratio is None:
        smallest = min((err for _, err in rows), default=math.nan)
        raise ValueError(f"solver.error_budget: {budget:g} is below what the step's "
                         f"calibration resolves (its smallest error {smallest:.2g}, "
                         f"{AUTO_MARGIN:g} of the budget allowed); give solver.dt")
    rate_dt = (AUTO_RATE_SHARE * budget * break_displacement / platen_speed
               if platen_speed > 0 else math.inf)
    limits = {"accuracy": ratio * springs_dt, "stability": AUTO_STABILITY_SHARE * damped_dt,
              "loading": rate_dt}
    limit = min(limits, key=limits.get)
    tol = AUTO_TOL * min(1.0, budget / AUTO_TOL_BUDGET)
    return {"dt": float(limits[limit]), "tol": float(tol), "limit": limit,
            "error_budget": float(budget), "springs_dt": float(springs_dt),
            "damped_dt": float(damped_dt), "rate_dt": float(rate_dt),
            "accuracy_ratio": float(ratio)}


# -- three dimensions --------------------------------------------------------------------------


def _assemble3(elem, bb, n):
    dofs = np.column_stack([6 * bb[:, 0] + c for c in range(6)]
                           + [6 * bb[:, 1] + c for c in range(6)])
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()
    return sp.coo_matrix((elem.ravel(), (rows, cols)), shape=(6 * n, 6 * n)).tocsr()


def critical_dt3(pos, quat, invm, iinv, bb, bf, alive, mode="objective", damping="explicit"):
    """Predicted largest stable step of the explicit 3D cohesive forces; ``math.inf``
    without alive interactions or free degrees of freedom.

    As :func:`critical_dt` (the top mode of ``M^-1/2 K M^-1/2``, the explicit damped
    one-mode limit and ``2 / lambda_max(M^-1 C)``), with ``K`` and ``C`` the law's own
    linearisation (:func:`cdem.engine.laws.cohesion.interaction_tangents3`), its world
    rotations turned into each body's principal axes, where the inertia is diagonal
    (``iinv``, the principal inverse inertia; ``invm`` the inverse mass; 0 where
    prescribed). ``damping``: ``"explicit"``, ``"implicit"`` (each body's own dashpots
    in its mass, :func:`cdem.engine.laws.cohesion.own_damping3`, as :func:`critical_dt`)
    or ``"none"``."""
    from cdem.engine.laws.cohesion import interaction_tangents3, own_damping3
    from cdem.geometry3d import quat_to_matrix

    keep = np.asarray(alive, bool)
    bb, bf = bb[keep], bf[keep]
    n = len(pos)
    if len(bb) == 0:
        return math.inf
    inv_mass = np.column_stack((invm, invm, invm, iinv)).ravel()
    idx = np.flatnonzero(inv_mass > 0.0)
    if idx.size == 0:
        return math.inf
    objective = mode == "objective"
    blocks = []
    for b in range(n):
        blocks.append(sp.identity(3))
        blocks.append(sp.csr_matrix(quat_to_matrix(quat[b])))
    t = sp.block_diag(blocks).tocsr()   # principal-frame rotations -> world ones
    scale = sp.diags(np.sqrt(inv_mass[idx]))

    def assembled(damp):
        elem = interaction_tangents3(pos, quat, bb, bf, objective, damp)
        mat = (t.T @ _assemble3(elem, bb, n) @ t).tocsr()[idx][:, idx]
        return (0.5 * (mat + mat.T)).tocsr()     # central differences: symmetric to rounding

    def reduced(damp):
        return (scale @ assembled(damp) @ scale).tocsr()

    if damping == "implicit":
        own = np.zeros((n, 2))
        own_damping3(bb, bf, np.zeros(len(bb), np.int64), own)
        d = np.column_stack([own[:, 0]] * 3 + [own[:, 1]] * 3).ravel()[idx]
        k = assembled(False)
        lam, _ = _largest((scale @ k @ scale).tocsr())
        if lam <= 0.0:
            return math.inf
        return _implicit_limit(k, assembled(True), 1.0 / inv_mass[idx], d, math.sqrt(lam))
    k_tilde = reduced(False)
    lam_k, mode_k = _largest(k_tilde)
    if lam_k <= 0.0:
        return math.inf
    if damping == "none":
        return 2.0 / math.sqrt(lam_k)
    return _explicit_limit(reduced(True), lam_k, mode_k)
