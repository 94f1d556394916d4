"""Validation cases 11 bonded pair axial to 16 stability (docs/validation.md) and the energy
test of docs/model.md section 5.4: cohesive interactions (explicit spring-dashpots at the
predicted configuration).

Units (docs/model.md section 1): the paste's Young's modulus ``E = 1``, lengths in disc
diameters (the pair discs have radius ``r = 1/2``), masses in disc masses (the
areal density of the pair discs makes ``m = 1``). The pair's centres are
``l0 = 2`` apart, so the discs (gap 1) never touch; ``nu = 0.25`` and every pair
has ``n_pts = 2`` interactions, so ``kn = E S / l0`` and ``kt = kn / 2.5`` per
interaction, and the pair sums are ``Kn = 2 kn``, ``Kt = 2 kt``.

The step (docs/model.md section 3, ``theta = 1/2``): ``q_m = q_n + h v_n / 2``, cohesion
at ``q_m`` with ``v_n``, ``v_{n+1} = v_n + h M^-1 F``, ``q_{n+1} = q_m + h
v_{n+1} / 2``: position Stoermer-Verlet (drift-kick-drift) for the springs.
Facts used throughout:

1. **Linear oscillator.** For ``x'' = -w^2 x`` the map has trace
   ``2 - (h w)^2`` and determinant 1, so ``x_n = A sin(n Omega h)`` exactly with
   ``cos(Omega h) = 1 - (h w)^2 / 2``, i.e. ``Omega = (2 / h) arcsin(h w / 2)``.
   Its exact invariant is ``H~ = (1 - beta) K + U`` with ``beta = (h w / 2)^2``
   (``K`` kinetic, ``U`` spring energy, both at the same step), so the energy
   ``E = K + U = H~ + beta K`` oscillates in ``[H~, H~ / (1 - beta)]``.
2. **Staggered energy.** The ``q_m`` of successive steps and the velocities are
   a leapfrog: ``E_s = (1/2) v_n . M v_{n+1} + U(q_m)`` is exactly invariant for
   a linear system; nonlinear (geometric) terms make it fluctuate without drift.
3. **Dashpots at ``v_n``.** An explicit dashpot uses ``v_n = v_{n+1/2} - (h / 2)
   a``: the modified equation is ``(m - c h / 2) x'' + c x' + k x = F`` (first
   order); the implicit own-body treatment (effective mass ``m + h c``) gives
   ``(m + c h / 2)``. With ``c / m = 2 zeta w``: ``m~ = m (1 -+ zeta h w)``,
   ``w~ = w (m / m~)^(1/2)``, ``zeta~ = zeta (m / m~)^(1/2)``.
4. **Round-off.** A step rounds a position in a few operations of relative
   size ``eps / 2``; a relative displacement of size ``A`` measured between
   centres ``l0`` apart carries ``ROUNDING_OPS eps l0`` per step, added up
   linearly over the run: relative error ``ROUNDING_OPS n eps l0 / A``.

Each ``case_*`` function returns :class:`~validation.CaseResult` rows; a
row with ``tolerance = inf`` documents a figure and asserts nothing. Small
scenes run with one Numba thread (:func:`single_thread`): the parallel
kernels' thread start-up costs more than two bodies' arithmetic.
"""

from __future__ import annotations

import contextlib
import math
import time
import warnings

import numba
import numpy as np

from cdem.engine.laws.cohesion import CohesionParams
from cdem.prep.network import bond_delaunay, build_network
from cdem.scene import Scene
from validation import CaseResult

EPS = float(np.finfo(float).eps)
# Roundings of a position or velocity per step (predict, kick, drift, gather).
ROUNDING_OPS = 16
RADIUS = 0.5                                # pair discs: diameter 1
MASS = 1.0
DENSITY = MASS / (math.pi * RADIUS ** 2)
L0 = 2.0                                    # centre distance of the pair (gap 1)
E_PASTE = 1.0
NU = 0.25
N_PTS = 2
# sigma_r making the breakage thresholds l0 sigma_r / E = 10 l0: never reached.
UNBREAKABLE = 10.0
# damping_ratio making the pair (n_pts interactions) critically damped in stretch.
CRITICAL_PAIR = 1.0 / math.sqrt(N_PTS)
MODES = ("objective", "paper")
# Mass of the bodies whose motion is prescribed by setting their velocities.
HEAVY_MASS = 1e12

CASE11 = "11 bonded pair axial"
CASE12 = "12 objectivity"
CASE13 = "13 bending"
CASE14 = "14 breakage"
CASE15 = "15 triangular lattice"
CASE16 = "16 stability"
CASE_ENERGY = "energy test (bonded cluster)"


# --------------------------------------------------------------------------- helpers


@contextlib.contextmanager
def single_thread():
    """Run the compiled kernels on one thread inside the block (restored after)."""
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(old)


def observed_orders(settings, errors) -> list[float]:
    """``p = log(e_i / e_(i+1)) / log(x_i / x_(i+1))`` between successive settings."""
    out = []
    for x0, x1, e0, e1 in zip(settings[:-1], settings[1:], errors[:-1], errors[1:], strict=True):
        out.append(math.log(e0 / e1) / math.log(x0 / x1) if e0 > 0 and e1 > 0
                   else float("nan"))
    return out


def interaction_stiffness(section, l0=L0, E=E_PASTE, nu=NU):
    """``(kn, kt)`` of one interaction of paste section ``S`` (docs/model.md section 5.3)."""
    kn = E * section / l0
    return kn, kn / (2.0 * (1.0 + nu))


def _rot(angle, v):
    c, s = math.cos(angle), math.sin(angle)
    v = np.asarray(v, float)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def pair_scene(h, mode="objective", damping="explicit", section=None, R_over_r=1.0,
               damping_ratio=0.0, sigma_r=UNBREAKABLE, driven_i=False, driven_j=False,
               vel_i=(0.0, 0.0), vel_j=(0.0, 0.0), l0=L0, nu=NU, mass=MASS):
    """Two discs of radius 1/2 and mass ``mass`` at (0, 0) and (l0, 0), bonded by two
    interactions; returns ``(scene, i, j)``."""
    scene = Scene(dt=h, bond_displacement=mode, bond_damping=damping)
    density = mass / (math.pi * RADIUS ** 2)
    i = scene.add_disc(RADIUS, (0.0, 0.0), velocity=vel_i, density=density, driven=driven_i)
    j = scene.add_disc(RADIUS, (l0, 0.0), velocity=vel_j, density=density, driven=driven_j)
    scene.bond(i, j, CohesionParams(R_over_r=R_over_r, E=E_PASTE, nu=nu, sigma_r=sigma_r,
                                    damping_ratio=damping_ratio, n_pts=N_PTS), section=section)
    return scene, i, j


def kinematic_pair(h, mode="objective", section=None, R_over_r=1.0, damping_ratio=0.0,
                   sigma_r=UNBREAKABLE):
    """A bonded pair whose motion the caller prescribes: two free discs of mass
    ``HEAVY_MASS``: the bond forces (at most of order 1) change their velocities by
    ``h F / m <= 1e-13`` and their positions by ``h^2 F / (2 m) <= 1e-15`` per
    step, below the round-off tolerances of these cases. Driven bodies would not
    do: between two prescribed bodies the effective mass is infinite and the
    engine leaves the dashpots out, while these cases check them too.
    ``damping_ratio`` is that of the same pair at unit mass: the dashpots are
    those of the unit-mass pair. Returns ``(scene, i, j)``."""
    ratio = damping_ratio * math.sqrt(MASS / HEAVY_MASS)
    return pair_scene(h, mode, section=section, R_over_r=R_over_r, damping_ratio=ratio,
                      sigma_r=sigma_r, mass=HEAVY_MASS)


def _timed(scene, n):
    t0 = time.perf_counter()
    scene.step(n)
    return time.perf_counter() - t0


# --------------------------------------------------------------------------- case 11


def crossing_error_bound(omega_h: float, n_grid: int = 4001) -> float:
    """Largest error, in units of ``1 / Omega``, of the zero crossing of ``sin(Omega t)``
    found by linear interpolation between two samples ``Omega h`` apart (maximised
    over where the zero falls between them)."""
    psi = np.linspace(0.0, omega_h, n_grid)[1:-1]
    sa, sb = -psi, omega_h - psi
    est = sa - np.sin(sa) * (sb - sa) / (np.sin(sb) - np.sin(sa))
    return float(np.max(np.abs(est)))


def zero_crossings(steps, x, h):
    """Times of sign changes of ``x`` between consecutive recorded steps (linear
    interpolation); ``steps`` are the step numbers of the samples."""
    steps = np.asarray(steps)
    x = np.asarray(x)
    ok = (np.diff(steps) == 1) & (x[:-1] * x[1:] < 0.0)
    k = np.flatnonzero(ok)
    return h * (steps[k] + x[k] / (x[k] - x[k + 1]))


def half_period_indices(times, first_estimate):
    """Integer half-period count of each crossing from the first, refining the period
    as the gaps grow (each gap is short enough that the count is unambiguous)."""
    half = 0.5 * first_estimate
    idx = np.zeros(len(times), np.int64)
    for c in range(1, len(times)):
        idx[c] = int(round((times[c] - times[0]) / half))
        half = (times[c] - times[0]) / idx[c]
    return idx


def axial_oscillation(mode="objective", hw=0.5, n_steps=100_000, window_periods=100,
                      speed=0.02):
    """Undamped free-free pair, relative speed ``speed`` along the axis at bonding.

    ``k = Kn = 2 kn`` (default section ``S = R = 1/2``: ``kn = 1/4``), ``m_eff = 1/2``,
    so ``w = 1``; the motion is a pure stretch (both interactions alike, no torque),
    linear in both displacement forms, so fact 1 holds: ``x_n = A sin(n Omega h)``,
    ``A = u0 (1 - beta)^(1/2) / w``. Recorded: the first and last
    ``window_periods`` periods step by step, and short probes (two periods) at
    doubling intervals in between so that every crossing gets its half-period
    count (:func:`half_period_indices`).

    Rows and tolerances:

    - period from the first and last crossings against ``2 pi / Omega``: each
      crossing time is off by at most ``delta`` (:func:`crossing_error_bound`),
      so the period by ``2 delta / (t_last - t_first)`` relative;
    - trajectory against ``A sin(n Omega h)`` and the drift of ``H~``:
      round-off, fact 4 (``H~`` is quadratic in the amplitude: twice that);
    - energy band ``(max E - min E) / min E`` against ``beta / (1 - beta)``:
      the recorded steps sample the band's edges only so closely; the deficit
      is computed from the exact discrete solution at the same steps;
    - drift: the mean of ``E`` over ``N`` consecutive steps is
      ``H~ + beta K_max / 2`` within ``beta K_max / (2 N sin(Omega h))``
      (``K_n = K_max cos^2(n Omega h)``, a sum of cosines bounded by
      ``1 / sin(Omega h)``), so the two windows' means differ by at most
      ``beta / ((1 - beta) N sin(Omega h))`` relative, plus round-off.
    """
    kn, _ = interaction_stiffness(RADIUS)       # S = 2 R / n_pts = R, R = r
    k = N_PTS * kn
    m_eff = MASS / 2.0
    w = math.sqrt(k / m_eff)
    h = hw / w
    beta = (0.5 * hw) ** 2
    omega = (2.0 / h) * math.asin(0.5 * hw)
    period = 2.0 * math.pi / omega
    amp = speed * math.sqrt(1.0 - beta) / w
    n_win = int(round(window_periods * period / h))
    probe = int(math.ceil(2.0 * period / h)) + 1
    recorded = set(range(1, n_win + 1)) | set(range(n_steps - n_win + 1, n_steps + 1))
    start = 2 * n_win
    while start + probe < n_steps - n_win:
        recorded |= set(range(start, start + probe))
        start *= 2
    recorded = sorted(recorded)
    with single_thread():
        scene, i, j = pair_scene(h, mode, vel_i=(-0.5 * speed, 0.0), vel_j=(0.5 * speed, 0.0))
        x, u, energy = [], [], []
        done = 0
        wall = 0.0
        for n in recorded:
            if n - 1 > done:
                wall += _timed(scene, n - 1 - done)
            wall += _timed(scene, 1)
            done = n
            p, v = scene.positions, scene.velocities
            x.append(float(np.linalg.norm(p[j] - p[i])) - L0)
            u.append(float(v[j, 0] - v[i, 0]))
            kin = 0.5 * MASS * float(np.sum(v * v)) + 0.5 * float(
                np.sum(scene.inertias * scene.omegas ** 2))
            energy.append(kin + 0.5 * k * x[-1] ** 2)
    steps = np.array(recorded)
    x, u, energy = np.array(x), np.array(u), np.array(energy)
    exact = amp * np.sin(steps * omega * h)
    h_mod = (1.0 - beta) * 0.5 * m_eff * u ** 2 + 0.5 * k * x ** 2
    h_mod0 = (1.0 - beta) * 0.5 * m_eff * speed ** 2
    roundoff = ROUNDING_OPS * n_steps * EPS * L0 / amp
    params = {"mode": mode, "h": h, "hw": hw}

    times = zero_crossings(steps, x, h)
    first = times[times < n_win * h]
    idx = half_period_indices(times, 2.0 * float(np.mean(np.diff(first))))
    measured_period = 2.0 * (times[-1] - times[0]) / (idx[-1] - idx[0])
    delta = crossing_error_bound(omega * h) / omega
    tol_period = 2.0 * delta / (times[-1] - times[0]) + 1e-12
    dispersion = period * w / (2.0 * math.pi) - 1.0

    k_exact = np.cos(steps * omega * h) ** 2          # K_n / K_max
    sampled_band = beta * (k_exact.max() - k_exact.min()) / ((1.0 - beta) + beta * k_exact.min())
    band_ref = beta / (1.0 - beta)
    band = (energy.max() - energy.min()) / energy.min()
    first_mean = float(np.mean(energy[:n_win]))
    last_mean = float(np.mean(energy[-n_win:]))
    tol_drift = band_ref / (n_win * math.sin(omega * h)) + 2.0 * roundoff
    rows = [
        CaseResult(CASE11, f"{mode}: period by zero crossings vs discrete 2 pi / Omega_h, "
                   f"h w = {hw}", period, measured_period, tol_period, n_steps, wall,
                   params=params,
                   note=f"{idx[-1] - idx[0]} half periods; {-dispersion:.3e} shorter than the "
                        "continuous 2 pi / w ((h w)^2 / 24); acceptance 1e-3"),
        CaseResult(CASE11, f"{mode}: max deviation from A sin(n Omega_h h), / A", 0.0,
                   float(np.max(np.abs(x - exact))) / amp, roundoff, n_steps, wall,
                   absolute=True, params=params, note="round-off, fact 4"),
        CaseResult(CASE11, f"{mode}: max drift of H~ = E - beta K, relative", 0.0,
                   float(np.max(np.abs(h_mod / h_mod0 - 1.0))), 2.0 * roundoff, n_steps,
                   wall, absolute=True, params=params, note="exact invariant of the map"),
        CaseResult(CASE11, f"{mode}: energy band (max E - min E) / min E vs beta / (1 - beta)",
                   band_ref, band, (band_ref - sampled_band) / band_ref + 2.0 * roundoff,
                   n_steps, wall, params=params,
                   note="the O((h w)^2) band of the symplectic step"),
        CaseResult(CASE11, f"{mode}: energy drift, mean of the last {window_periods} periods "
                   f"vs the first", 0.0, abs(last_mean / first_mean - 1.0), tol_drift,
                   n_steps, wall, absolute=True, params=params,
                   note=f"{n_steps} steps; acceptance 1e-3"),
    ]
    return rows


def step_solution(t, w, zeta):
    """Response to a unit static displacement (force ``k``) from rest of
    ``x'' + 2 zeta w x' + w^2 x = w^2``: under-, critically or over-damped."""
    t = np.asarray(t, float)
    if abs(zeta - 1.0) < 1e-12:
        return 1.0 - (1.0 + w * t) * np.exp(-w * t)
    if zeta > 1.0:
        s = w * math.sqrt(zeta * zeta - 1.0)
        return 1.0 - np.exp(-zeta * w * t) * (np.cosh(s * t) + zeta * w / s * np.sinh(s * t))
    wd = w * math.sqrt(1.0 - zeta * zeta)
    return 1.0 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))


def modified_equation(w, zeta, hw, implicit):
    """``(w~, zeta~)`` of the first-order modified equation (fact 3)."""
    ratio = 1.0 + zeta * hw if implicit else 1.0 - zeta * hw      # m~ / m
    return w / math.sqrt(ratio), zeta / math.sqrt(ratio)


def damped_recurrence(h, n, w, zeta, implicit):
    """The scheme itself on ``x'' + 2 zeta w x' + w^2 x = w^2`` from rest: ``x_1..x_n``."""
    c = 2.0 * zeta * w
    x = v = 0.0
    out = np.empty(n)
    for s in range(n):
        xm = x + 0.5 * h * v
        acc = w * w * (1.0 - xm) - c * v
        v = v + h * acc / (1.0 + h * c) if implicit else v + h * acc
        x = xm + 0.5 * h * v
        out[s] = x
    return out


def step_response(mode="objective", damping="explicit", hw=0.05, damping_ratio=CRITICAL_PAIR,
                  duration=20.0, force=0.01):
    """Body ``i`` fixed, force ``F`` on ``j`` along the axis from rest at the bond length.

    Section ``S = 1`` gives ``kn = 1/2``, ``k = Kn = 1``, and ``m_eff = m = 1``
    (``i`` fixed): ``w = 1``. Each interaction's dashpot is ``damping_ratio``
    times its own critical value ``2 sqrt(kn m)``, so the pair's damping ratio
    is ``zeta = damping_ratio sqrt(n_pts)``: the default ``damping_ratio = 1``
    of docs/model.md section 5.3 makes the pair overdamped (``zeta = sqrt 2``); ``1 /
    sqrt 2`` makes it critical, ``x(t) = (F / k)(1 - (1 + w t) e^(-w t))``.

    Rows (all lengths over ``F / k``):

    - the engine against the scheme's own recurrence (:func:`damped_recurrence`):
      round-off, fact 4;
    - the largest error against ``x(t)``: first order (fact 3). Reference: the
      modified equation's error ``e1 = max |x~(t) - x(t)|``; since the engine
      equals the recurrence, ``|e - e1| <= max |x_rec - x~| + round-off``
      (computed, O(h^2)), which is the relative tolerance;
    - overshoot ``max(0, max x k / F - 1)``: explicit dashpots give ``zeta~ =
      zeta (1 - zeta h w)^(-1/2) > 1``, an overdamped modified equation: no
      overshoot (round-off). The implicit treatment gives ``zeta~ < 1``: an
      overshoot ``exp(-pi zeta~ / (1 - zeta~^2)^(1/2))`` (``exp(-pi / sqrt(h w))``
      at ``zeta = 1``); the exponent's next-order terms are O(1), so the row
      allows a factor 2 (absolute tolerance = the reference).
    """
    section = 1.0
    kn, _ = interaction_stiffness(section)
    k = N_PTS * kn
    w = math.sqrt(k / MASS)
    zeta = damping_ratio * math.sqrt(N_PTS)
    h = hw / w
    n = int(round(duration / hw))
    implicit = damping == "implicit"
    static = force / k
    with single_thread():
        scene, i, j = pair_scene(h, mode, damping, section=section, damping_ratio=damping_ratio,
                                 driven_i=True)
        scene.apply_force(j, (force, 0.0))
        x = np.empty(n)
        wall = 0.0
        for s in range(n):
            wall += _timed(scene, 1)
            p = scene.positions
            x[s] = p[j, 0] - p[i, 0] - L0
    x /= static
    t = h * np.arange(1, n + 1)
    rec = damped_recurrence(h, n, w, zeta, implicit)
    w_mod, zeta_mod = modified_equation(w, zeta, hw, implicit)
    x_exact = step_solution(t, w, zeta)
    x_mod = step_solution(t, w_mod, zeta_mod)
    roundoff = ROUNDING_OPS * n * EPS * L0 / static
    err = float(np.max(np.abs(x - x_exact)))
    e1 = float(np.max(np.abs(x_mod - x_exact)))
    e2 = float(np.max(np.abs(rec - x_mod)))
    over = max(0.0, float(x.max()) - 1.0)
    over_ref = (math.exp(-math.pi * zeta_mod / math.sqrt(1.0 - zeta_mod ** 2))
                if zeta_mod < 1.0 else 0.0)
    label = f"{mode}, {damping} dashpots, zeta = {zeta:.3g}, h w = {hw}"
    params = {"mode": mode, "damping": damping, "h": h, "hw": hw, "zeta": zeta}
    rows = [
        CaseResult(CASE11, f"step response {label}: engine vs the scheme's recurrence, / (F/k)",
                   0.0, float(np.max(np.abs(x - rec))), roundoff, n, wall, absolute=True,
                   params=params, note="round-off, fact 4"),
        CaseResult(CASE11, f"step response {label}: max error vs x(t), / (F/k)", e1, err,
                   (e2 + roundoff) / e1, n, wall, params=params,
                   note=f"first order; reference from the modified equation "
                        f"(w~ = {w_mod:.4g}, zeta~ = {zeta_mod:.4g})"),
        CaseResult(CASE11, f"step response {label}: overshoot", over_ref, over,
                   max(over_ref, roundoff), n, wall, absolute=True, params=params,
                   note="none for explicit dashpots; exp(-pi zeta~ / sqrt(1 - zeta~^2)) "
                        "for the implicit treatment"),
    ]
    return rows, {"error": err, "modified_error": float(np.max(np.abs(x - x_mod))),
                  "h": h, "steps": n, "wall": wall}


def case_11_bonded_pair_axial(hw=0.5, n_steps=100_000, step_hw=0.05):
    """Bonded pair, axial: discrete frequency and bounded energy (undamped, ``h w =
    hw``, ``n_steps``), and the damped step response, both displacement forms and
    both dashpot treatments. See :func:`axial_oscillation` and :func:`step_response`."""
    rows = []
    for mode in MODES:
        rows += axial_oscillation(mode, hw, n_steps)
    for mode in MODES:
        for damping in ("explicit", "implicit"):
            for ratio in (CRITICAL_PAIR, 1.0):
                rows += step_response(mode, damping, step_hw, ratio)[0]
    return rows


# --------------------------------------------------------------------------- case 12

# (label, rotation angle, pivot, translation): rigid motions of the pair from bonding.
RIGID_MOTIONS = (
    ("translation (3, -2)", 0.0, (0.0, 0.0), (3.0, -2.0)),
    ("0.3 rad about centre i", 0.3, (0.0, 0.0), (0.0, 0.0)),
    ("pi/2 about the midpoint", 0.5 * math.pi, (0.5 * L0, 0.0), (0.0, 0.0)),
    ("2.5 rad about (10, 7)", 2.5, (10.0, 7.0), (0.0, 0.0)),
    ("pi about (-3, 4) and translation (1, 1)", math.pi, (-3.0, 4.0), (1.0, 1.0)),
    ("-5 rad about centre j", -5.0, (L0, 0.0), (0.0, 0.0)),
    ("5 pi (two and a half turns) about the midpoint", 5.0 * math.pi, (0.5 * L0, 0.0),
     (0.0, 0.0)),
)


def rigidly_moved_pair(mode, angle, pivot, shift, h=0.1, spin_h=0.2, max_substep=0.5,
                       R_over_r=1.0, damping_ratio=1.0):
    """A :func:`kinematic_pair` carried rigidly from its bonding configuration to ``X =
    R(angle)(x - pivot) + pivot + shift`` and given there the rigid velocity field
    of a spin ``W = spin_h / h`` about the moved pivot (``v = W z x (x - pivot')``,
    ``w = W``), such that the cohesion of the last step is evaluated exactly at
    ``q_m = X`` with that field: the path (chords of at most ``max_substep`` rad,
    each ``q_{n+1} = q_n + h v``) ends at ``X - (h / 2) v``. Returns ``(scene,
    steps, largest coordinate, W)``."""
    scene, i, j = kinematic_pair(h, mode, R_over_r=R_over_r, damping_ratio=damping_ratio)
    pivot = np.asarray(pivot, float)
    shift = np.asarray(shift, float)
    start = scene.positions
    spin = spin_h / h
    final = {b: _rot(angle, start[b] - pivot) + pivot + shift for b in (i, j)}
    field = {b: np.array([-spin * (final[b] - pivot - shift)[1],
                          spin * (final[b] - pivot - shift)[0]]) for b in (i, j)}
    n_sub = max(1, int(math.ceil(abs(angle) / max_substep)))
    reach = max(float(np.abs(x).max()) for x in final.values())
    for s in range(1, n_sub + 1):
        frac = s / n_sub
        now, now_ang = scene.positions, scene.angles
        for b in (i, j):
            target = _rot(frac * angle, start[b] - pivot) + pivot + frac * shift
            target_ang = frac * angle
            if s == n_sub:
                target = target - 0.5 * h * field[b]
                target_ang -= 0.5 * h * spin
            reach = max(reach, float(np.abs(target).max()))
            scene.set_velocity(b, (target - now[b]) / h, (target_ang - now_ang[b]) / h)
        scene.step(1)
    for b in (i, j):
        scene.set_velocity(b, field[b], spin)
    scene.step(1)
    return scene, n_sub + 1, reach, spin


def case_12_objectivity(h=0.1, spin_h=0.2, R_over_r=1.0):
    """Rigid motions of a bonded pair produce no force with the objective form.

    For each motion of :data:`RIGID_MOTIONS` (:func:`rigidly_moved_pair`, critical
    dashpots) the cohesion is evaluated at a rigid image ``X`` of the bonding
    configuration with a rigid velocity field (spin ``W``, ``W h = spin_h``).
    Objective form: ``Delta = R(-phi) d - l0 n0 = 0`` (``d`` turns by ``phi``), and
    the objective rate ``(v_q - v_p) - W z x d = W z x d - W z x d = 0``: no force,
    elastic or viscous. Tolerance on the largest force over ``kn l0``: round-off,
    ``ROUNDING_OPS (steps + 4) eps (X_max + l0) / l0`` on ``Delta`` (each chord
    step rounds the positions, of size up to ``X_max``; four more for the
    rotated offsets and the difference ``q - p``), and the same relative
    error on the point velocities (of size ``W (X_max + l0)``) times ``cn / kn``.

    Paper form (documented: not objective, docs/model.md section 5.4): ``Delta = d -
    l0 n0`` with ``d = l0 R(a) n0``, ``n = R(a) n0``: ``Delta_n = l0 (1 - cos a)``,
    ``Delta_t = l0 sin a``, and the point velocities differ by ``W z x d``: ``U_t =
    W l0``, so ``ft = -(kt l0 sin a + ct W l0) - (kn - kt) Delta_n Delta_t / |d|``
    (the last term: ``n`` turns with ``d`` in the gradient of the form's energy,
    ``|d| = l0``). The rows check these values
    (same round-off tolerance): a large rotation of a paper-form pair strains
    it by up to ``2 l0``, and its spin is damped.
    """
    rows = []
    kn, kt = interaction_stiffness(RADIUS * R_over_r)
    cn = 2.0 * math.sqrt(kn * MASS / 2.0)
    ct = 2.0 * math.sqrt(kt * MASS / 2.0)
    with single_thread():
        for mode in MODES:
            for label, angle, pivot, shift in RIGID_MOTIONS:
                t0 = time.perf_counter()
                scene, steps, reach, spin = rigidly_moved_pair(mode, angle, pivot, shift, h,
                                                               spin_h, R_over_r=R_over_r)
                wall = time.perf_counter() - t0
                df = scene.bonds()
                tol = ROUNDING_OPS * (steps + 4) * EPS * (reach + L0) / L0
                params = {"mode": mode, "angle": angle, "h": h, "spin": spin}
                if mode == "objective":
                    force = float(np.max(np.hypot(df.fn, df.ft))) / (kn * L0)
                    tol_f = tol * (1.0 + cn * spin / kn)
                    rows.append(CaseResult(CASE12, f"objective, {label}: largest bond force "
                                           "/ (kn l0)", 0.0, force, tol_f, steps, wall,
                                           absolute=True, params=params,
                                           note="round-off: no strain, no strain rate"))
                    continue
                note = "documented: the paper form is not objective"
                rows += [
                    CaseResult(CASE12, f"paper, {label}: Delta_n / l0 vs 1 - cos a",
                               1.0 - math.cos(angle), float(df.delta_n.max()) / L0, tol, steps,
                               wall, absolute=True, params=params, note=note),
                    CaseResult(CASE12, f"paper, {label}: Delta_t / l0 vs sin a", math.sin(angle),
                               float(df.delta_t.max()) / L0, tol, steps, wall, absolute=True,
                               params=params, note=note),
                    CaseResult(CASE12, f"paper, {label}: ft / (kn l0) vs -(kt sin a + ct W "
                               "+ (kn - kt)(1 - cos a) sin a) / kn",
                               -(kt * math.sin(angle) + ct * spin
                                 + (kn - kt) * (1.0 - math.cos(angle)) * math.sin(angle)) / kn,
                               float(df.ft.max()) / (kn * L0), tol * (1.0 + cn * spin / kn), steps,
                               wall, absolute=True, params=params, note=note),
                ]
    return rows


# --------------------------------------------------------------------------- case 13


def bending_reference(mode, rotation, R, kn, kt, l0=L0):
    """Linear response ``(dM_j, dM_i, dF_jt) / dtheta`` of a pair to a relative rotation.

    Points ``x + s R t0`` (s = +-1), ``n0 = x``. Rotating body ``b`` by ``dtheta_b``
    moves its points by ``dtheta_b z x (s R t0) = -s R dtheta_b n0``: along ``n``,
    by the lever arm ``R``. ``rotation = "antisymmetric"``: ``dtheta_i = -dtheta / 2``,
    ``dtheta_j = dtheta / 2``; ``"one-sided"``: ``dtheta_j = dtheta``.

    - Normal springs (both forms, both rotations): ``Delta_n = -s R dtheta``, force on
      ``j`` ``s kn R dtheta n0`` at lever ``s R t0``: torque ``-kn R^2 dtheta`` on ``j``,
      ``+kn R^2 dtheta`` on ``i``, per interaction: ``M_j = -Kn R^2 dtheta`` (zero for
      ``R/r = 0``), no net force.
    - Objective form, one-sided: the mean rotation ``phi = dtheta / 2`` turns the
      frame while the centre line stays, so ``Delta_t = -(l0 / 2) dtheta`` on each
      interaction: the force ``kt l0 dtheta / 2`` along ``t0`` on ``j`` (lever
      parallel, no lever torque) and the extra torque ``-(1/2) d x F = -kt l0^2 dtheta
      / 4`` on both bodies. Pair sums: ``M_j = -(Kn R^2 + Kt l0^2 / 4) dtheta``,
      ``M_i = (Kn R^2 - Kt l0^2 / 4) dtheta``, ``F_jt = Kt l0 dtheta / 2`` (angular
      momentum: ``M_i + M_j + l0 F_jt = 0``). This shear survives at ``R/r = 0``: a
      grain turning alone against its neighbour is resisted in the objective form.
      The antisymmetric rotation has ``phi = 0``: pure bending.
    - Paper form: points move along ``n0`` only: no shear at first order.
    """
    big_kn, big_kt = N_PTS * kn, N_PTS * kt
    bend = big_kn * R * R
    if mode == "objective" and rotation == "one-sided":
        shear = big_kt * l0 * l0 / 4.0
        return -(bend + shear), bend - shear, big_kt * l0 / 2.0
    return -bend, bend, 0.0


def bending_response(mode, rotation, R_over_r, section=0.5, dtheta=1e-4, h=1.0):
    """``(dM_j, dM_i, dF_jt) / dtheta`` by a central difference over ``+-dtheta``: a
    :func:`kinematic_pair` rotated during one step so that ``q_m`` has the
    rotation; the reactions (bond forces and torques) are those at ``q_m``.
    Returns the triple and the wall time."""
    out = []
    wall = 0.0
    for sgn in (1.0, -1.0):
        scene, i, j = kinematic_pair(h, mode, section=section, R_over_r=R_over_r)
        if rotation == "antisymmetric":
            scene.set_velocity(i, (0.0, 0.0), -sgn * dtheta / h)
            scene.set_velocity(j, (0.0, 0.0), sgn * dtheta / h)
        else:
            scene.set_velocity(j, (0.0, 0.0), 2.0 * sgn * dtheta / h)
        wall += _timed(scene, 1)
        out.append((scene.reaction(j)[2], scene.reaction(i)[2], scene.reaction(j)[1]))
    (mj_p, mi_p, fj_p), (mj_m, mi_m, fj_m) = out
    d = 2.0 * dtheta
    return ((mj_p - mj_m) / d, (mi_p - mi_m) / d, (fj_p - fj_m) / d), wall


def case_13_bending(ratios=(0.0, 1.0, 2.0), section=0.5, dtheta=1e-4):
    """Bending: moment of a relative rotation against :func:`bending_reference`.

    The same section ``S = 1/2`` (``kn = 1/4``) for every ``R/r``, so only the lever
    arm ``R = (R/r) r`` changes. Tolerance: the central difference cancels the
    even orders, leaving ``O(dtheta^2)`` relative with coefficients of order
    ``(l0 / R)^2 <= 16``: ``16 dtheta^2 < 2e-7``; round-off: points known to
    ``eps l0``, against displacements ``R dtheta``: 1e-11. We allow 1e-6, relative
    to the reference, or to ``Kn r^2`` (moments) and ``Kt l0 / 2`` (forces) when
    the reference is zero.
    """
    rows = []
    kn, kt = interaction_stiffness(section)
    tol = 1e-6
    names = ("dM_j / dtheta", "dM_i / dtheta", "dF_j,t / dtheta")
    scales = (N_PTS * kn * RADIUS ** 2, N_PTS * kn * RADIUS ** 2, N_PTS * kt * L0 / 2.0)
    with single_thread():
        for ratio in ratios:
            R = ratio * RADIUS
            for mode in MODES:
                for rotation in ("antisymmetric", "one-sided"):
                    got, wall = bending_response(mode, rotation, ratio, section, dtheta)
                    ref = bending_reference(mode, rotation, R, kn, kt)
                    params = {"mode": mode, "R_over_r": ratio, "rotation": rotation}
                    for name, g, r, scale in zip(names, got, ref, scales, strict=True):
                        zero = r == 0.0
                        rows.append(CaseResult(
                            CASE13, f"{mode}, {rotation} rotation, R/r = {ratio:g}: {name}"
                            + (" / scale" if zero else ""), 0.0 if zero else r,
                            g / scale if zero else g, tol, 2, wall, absolute=zero,
                            params=params,
                            note="zero at R/r = 0" if zero and "M" in name else ""))
    return rows


# --------------------------------------------------------------------------- case 14


def first_crossing_step(threshold, rate_h):
    """First step ``n`` (0-based) with ``(n + 1/2) rate_h > threshold``: the
    displacement at ``q_m`` of step ``n`` grows by ``rate_h`` per step from ``rate_h / 2``."""
    return int(math.floor(threshold / rate_h - 0.5)) + 1


def _drive(scene, motion, n, record=None):
    """``n`` single steps of a :func:`kinematic_pair` with the velocities ``motion =
    {body: (velocity, omega)}`` set before every step; ``record(scene)`` after each."""
    wall = 0.0
    for _ in range(n):
        for body, (velocity, omega) in motion.items():
            scene.set_velocity(body, velocity, omega)
        wall += _timed(scene, 1)
        if record is not None:
            record(scene)
    return wall


def axial_breakage(mode="objective", direction="tension", h=0.1, crossings=37.3,
                   sigma_r=5e-3):
    """A :func:`kinematic_pair`: ``i`` at rest, ``j`` moved at constant velocity ``V`` along ``n0``
    (``direction = "tension"``) or ``t0`` (``"shear"``), ``V h = a / crossings``
    with the threshold ``a = l0 sigma_r / E`` (shear: ``2 (1 + nu) l0 sigma_r_t / E``
    with the default ``sigma_r_t``, the same ``a``).

    At ``q_m`` of step ``n`` (0-based, the breakage log's step) the
    displacement is ``s = (n + 1/2) V h``. Tension: ``Delta_n = s`` in both forms.
    Shear: objective ``Delta_t = s`` (``phi = 0``, ``n = n0``); paper ``n = d / |d|``
    turns, ``Delta_t = s l0 / (l0^2 + s^2)^(1/2)``, reaching ``a`` at ``s = a l0 /
    (l0^2 - a^2)^(1/2)``, while ``Delta_n = s^2 / (l0^2 + s^2)^(1/2) << a``. So
    both interactions break at :func:`first_crossing_step` of that ``s`` (the
    threshold falls mid-step, ``crossings`` is not a half-integer). After the
    breakage ``j`` keeps going 20 steps and is then driven back through the
    bond length into compression (80 steps): a broken interaction must exert
    exactly no force.

    Rows: breakage step of each interaction (exact), its mode, the displacement
    stored at breakage (round-off: ``ROUNDING_OPS (n + 1) eps l0 / a``), the
    logged position (midpoint of the points, ``((l0 + s) / 2, +-R)`` in tension,
    ``(l0 / 2, s / 2 +- R)`` in shear; round-off), and the largest reaction on
    ``j`` after breakage (exactly 0).
    """
    a = L0 * sigma_r / E_PASTE
    rate_h = a / crossings
    V = rate_h / h
    axis = np.array([1.0, 0.0]) if direction == "tension" else np.array([0.0, 1.0])
    if direction == "shear" and mode == "paper":
        s_break = a * L0 / math.sqrt(L0 ** 2 - a ** 2)
    else:
        s_break = a
    n_break = first_crossing_step(s_break, rate_h)
    after = []
    with single_thread():
        scene, i, j = kinematic_pair(h, mode, sigma_r=sigma_r, damping_ratio=1.0)
        rest = (np.zeros(2), 0.0)
        wall = _drive(scene, {i: rest, j: (V * axis, 0.0)}, n_break + 20)
        log = scene.breakages()
        df = scene.bonds()

        def record(s):
            after.append(float(np.abs(s.reaction(j)).max()))

        wall += _drive(scene, {i: rest, j: (-V * axis, 0.0)}, 80, record)
    s_at = (n_break + 0.5) * rate_h
    R = RADIUS
    want_mode = "tension" if direction == "tension" else "shear"
    stored = df.delta_n if direction == "tension" else df.delta_t
    if direction == "tension":
        stored_ref = s_at
        mid = [((L0 + s_at) / 2.0, R), ((L0 + s_at) / 2.0, -R)]
    else:
        stored_ref = s_at * L0 / math.hypot(L0, s_at) if mode == "paper" else s_at
        mid = [(L0 / 2.0, s_at / 2.0 + R), (L0 / 2.0, s_at / 2.0 - R)]
    roundoff = ROUNDING_OPS * (n_break + 1) * EPS * L0
    label = f"{mode}, {direction} at constant speed"
    params = {"mode": mode, "h": h, "V": V}
    steps = n_break + 101
    rows = [
        CaseResult(CASE14, f"{label}: interactions logged", 2.0, float(len(log)), 0.0, steps,
                   wall, absolute=True, params=params),
    ]
    for k in range(min(len(log), 2)):
        ev = log[log.interaction == k].iloc[0]
        rows += [
            CaseResult(CASE14, f"{label}: point {k} breakage step", float(n_break),
                       float(ev.step), 0.0, steps, wall, absolute=True, params=params,
                       note=f"threshold crossed at step {s_break / rate_h - 0.5:.3f}"),
            CaseResult(CASE14, f"{label}: point {k} logged as {want_mode}", 1.0,
                       float(ev["mode"] == want_mode), 0.0, steps, wall, absolute=True,
                       params=params),
            CaseResult(CASE14, f"{label}: point {k} displacement at breakage / a", stored_ref / a,
                       float(stored.iloc[k]) / a, roundoff / a, steps, wall, absolute=True,
                       params=params, note="Delta_n" if direction == "tension" else "Delta_t"),
            CaseResult(CASE14, f"{label}: point {k} logged x", mid[k][0], float(ev.x), roundoff,
                       steps, wall, absolute=True, params=params),
            CaseResult(CASE14, f"{label}: point {k} logged y", mid[k][1], float(ev.y), roundoff,
                       steps, wall, absolute=True, params=params),
        ]
    rows.append(CaseResult(CASE14, f"{label}: largest reaction on j after breakage "
                           "(back into compression)", 0.0, max(after), 0.0, steps, wall,
                           absolute=True, params=params,
                           note="a broken interaction never acts again"))
    return rows


def compression_never_breaks(mode="objective", h=0.1, depth=20.0, sigma_r=5e-3, steps=400):
    """``j`` moved towards ``i`` down to ``Delta_n = -depth a`` (10 % of ``l0``; the
    discs stay apart): nothing breaks (``Delta_n > a`` only in tension)."""
    a = L0 * sigma_r / E_PASTE
    V = depth * a / (steps * h)
    with single_thread():
        scene, i, j = kinematic_pair(h, mode, sigma_r=sigma_r, damping_ratio=1.0)
        wall = _drive(scene, {i: ((0.0, 0.0), 0.0), j: ((-V, 0.0), 0.0)}, steps)
        df = scene.bonds()
    params = {"mode": mode, "h": h}
    return [
        CaseResult(CASE14, f"{mode}, compression to Delta_n = -{depth:g} a: interactions broken",
                   0.0, float(len(scene.breakages())), 0.0, steps, wall, absolute=True,
                   params=params),
        CaseResult(CASE14, f"{mode}, compression: Delta_n reached / a",
                   -depth + 0.5 * depth / steps, float(df.delta_n.min()) / a,
                   ROUNDING_OPS * steps * EPS * L0 / a, steps, wall, absolute=True,
                   params=params, note="at q_m of the last step"),
    ]


def bending_breakage(mode="objective", h=0.1, crossings=40.3, extra=10, sigma_r=5e-3):
    """A :func:`kinematic_pair` turning in opposite senses (``omega_j = -omega_i = W``): the
    relative rotation at ``q_m`` of step ``n`` is ``delta = 2 beta``, ``beta = theta_j``.
    The points then sit on the centre line's parallels: ``d = (l0 -+ 2 R sin beta) n0``
    exactly, for point 0 (``+R t0``) and point 1 (``-R t0``), in both forms (``phi
    = 0``): point 1 stretches, point 0 is compressed.

    - point 1 breaks (tension) at the first step with ``2 R sin beta > a``, point 0
      stays alive (compressed);
    - the rotation is then reversed; while ``beta < 0`` point 1 would be
      compressed: the torque on ``j`` must be point 0's alone, ``-kn R^2 sin 2
      beta`` (its force ``2 kn R sin beta`` along ``n0`` at the lever
      ``(-R sin beta, R cos beta)``; the objective extra torque vanishes, ``d``
      and ``F`` are parallel), not the pair's ``-2 kn R^2 sin 2 beta``. Tolerance
      1e-9: round-off of ``Delta_n`` (``eps l0`` against ``2 R beta`` of order ``a``);
    - point 0 breaks when ``-2 R sin beta > a``.

    The breakage steps follow from the exact angle sequence (``theta_j`` grows by
    ``W h`` per step; ``q_m`` adds ``W h / 2``); positions logged at the
    midpoints ``(l0 / 2, -+R cos beta)``.
    """
    a = L0 * sigma_r / E_PASTE
    R = RADIUS
    beta_star = math.asin(a / (2.0 * R))
    wh = beta_star / crossings
    W = wh / h
    n1 = first_crossing_step(beta_star, wh)
    phase1 = n1 + extra
    # phase 2 (omega reversed) from step phase1: beta_m(n) = wh (2 phase1 - n - 1/2)
    n0 = int(math.floor(2 * phase1 - 0.5 + beta_star / wh)) + 1
    kn, _ = interaction_stiffness(2.0 * R / N_PTS)
    torques = []

    def record(scene):
        torques.append((scene.n_steps - 1, float(scene.reaction(1)[2])))

    with single_thread():
        scene, i, j = kinematic_pair(h, mode, sigma_r=sigma_r)
        wall = _drive(scene, {i: ((0.0, 0.0), -W), j: ((0.0, 0.0), W)}, phase1)
        alive_mid = scene.bonds().alive.to_numpy().copy()
        wall += _drive(scene, {i: ((0.0, 0.0), W), j: ((0.0, 0.0), -W)}, n0 - phase1 + 5, record)
        log = scene.breakages()
    steps = n0 + 5
    params = {"mode": mode, "h": h, "omega": W}
    # torque checks while beta < 0 and point 0 alive: steps phase1 + ... < n0
    checks = [(n, tq) for n, tq in torques if wh * (2 * phase1 - n - 0.5) < 0.0 and n < n0]
    worst = 0.0
    for n, tq in checks:
        beta = wh * (2 * phase1 - n - 0.5)
        ref = -kn * R * R * math.sin(2.0 * beta)
        worst = max(worst, abs(tq / ref - 1.0))
    label = f"{mode}, bending by opposite rotations"
    rows = [
        CaseResult(CASE14, f"{label}: point 0 alive, point 1 broken after the first phase",
                   1.0, float(alive_mid[0] and not alive_mid[1]), 0.0, steps, wall,
                   absolute=True, params=params, note="the two interactions break apart"),
        CaseResult(CASE14, f"{label}: torque on j with point 1 broken and compressed, "
                   "largest relative error vs point 0 alone", 0.0, worst, 1e-9, steps, wall,
                   absolute=True, params=params,
                   note=f"{len(checks)} steps checked; both points would give twice"),
    ]
    expected = ((1, n1, -1.0), (0, n0, 1.0))
    for k, (point, n_ref, side) in enumerate(expected):
        if k >= len(log):
            rows.append(CaseResult(CASE14, f"{label}: breakage {k} logged", 1.0, 0.0, 0.0, steps,
                                   wall, absolute=True, params=params))
            continue
        ev = log.iloc[k]
        beta = wh * (n_ref + 0.5) if point == 1 else wh * (2 * phase1 - n_ref - 0.5)
        rows += [
            CaseResult(CASE14, f"{label}: breakage {k} is point {point}", float(point),
                       float(ev.interaction), 0.0, steps, wall, absolute=True, params=params),
            CaseResult(CASE14, f"{label}: point {point} breakage step", float(n_ref),
                       float(ev.step), 0.0, steps, wall, absolute=True, params=params),
            CaseResult(CASE14, f"{label}: point {point} logged as tension", 1.0,
                       float(ev["mode"] == "tension"), 0.0, steps, wall, absolute=True,
                       params=params),
            CaseResult(CASE14, f"{label}: point {point} logged y", side * R * math.cos(beta),
                       float(ev.y), ROUNDING_OPS * steps * EPS * L0, steps, wall,
                       absolute=True, params=params),
        ]
    return rows


def case_14_breakage(h=0.1):
    """Breakage at the thresholds, never in compression, point by point, for good.
    See :func:`axial_breakage`, :func:`compression_never_breaks` and
    :func:`bending_breakage`."""
    rows = []
    for mode in MODES:
        rows += axial_breakage(mode, "tension", h)
        rows += axial_breakage(mode, "shear", h)
        rows += compression_never_breaks(mode, h)
        rows += bending_breakage(mode, h)
    return rows


# --------------------------------------------------------------------------- case 15


def lattice_moduli(kn_pair, kt_pair):
    """Homogenised 2D ``(E, nu)`` of a triangular lattice (unit thickness) with pair
    stiffnesses ``Kn``, ``Kt``: ``lambda = (sqrt 3 / 4)(Kn - Kt)``, ``mu = (sqrt 3 / 4)
    (Kn + Kt)``, ``E = 4 mu (lambda + mu) / (lambda + 2 mu)``, ``nu = lambda / (lambda + 2 mu)``."""
    e = 2.0 * math.sqrt(3.0) * kn_pair * (kn_pair + kt_pair) / (3.0 * kn_pair + kt_pair)
    return e, (kn_pair - kt_pair) / (3.0 * kn_pair + kt_pair)


def column_lattice(n_cols=11, n_rows=12, spacing=1.0):
    """Triangular lattice with vertical close-packed columns ``sqrt(3)/2 l`` apart.

    Odd columns hold ``y = (k + 1/2) l``, k = 0..n_rows-1; even columns ``y = k l``,
    k = 1..n_rows-1, so the odd columns protrude at the bottom and at the top and
    the two edge columns (``n_cols`` odd) are even. Returns ``(centres, column,
    bottom, top)`` (``bottom``/``top``: the lowest/highest body of each column),
    and the nearest-neighbour pairs ``(i, j)``.
    """
    if n_cols % 2 == 0:
        raise ValueError("n_cols: must be odd (even edge columns)")
    pts, col = [], []
    for c in range(n_cols):
        ks = range(n_rows) if c % 2 else range(1, n_rows)
        for k in ks:
            pts.append((c * 0.5 * math.sqrt(3.0) * spacing,
                        (k + 0.5 * (c % 2)) * spacing))
            col.append(c)
    pts = np.array(pts)
    col = np.array(col)
    bottom = np.zeros(len(pts), bool)
    top = np.zeros(len(pts), bool)
    for c in range(n_cols):
        members = np.flatnonzero(col == c)
        bottom[members[np.argmin(pts[members, 1])]] = True
        top[members[np.argmax(pts[members, 1])]] = True
    dist = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
    i, j = np.nonzero(np.triu((dist > 0.5 * spacing) & (dist < 1.01 * spacing)))
    return pts, col, bottom, top, np.column_stack((i, j))


def lattice_test(mode="objective", R_over_r=1.0, strain=1e-5, n_cols=11, n_rows=12,
                 radius=0.3, section=0.5, h=None, check_every=500, max_steps=40_000,
                 settle=1e-9, damping_ratio=1.0):
    """Uniaxial stress of a :func:`column_lattice` (spacing ``l = 1``, discs of radius
    0.3 < l/2, unit density, ``S = 1/2`` per interaction: ``Kn = 2 kn = 1``).

    The lowest and the highest body of each column are driven in ``y`` (free in
    ``x`` and rotation), displaced by ``u_y = strain y``; the sides are free.
    The interior is first moved by the same ``u_y`` with no lateral strain (one
    step with ``v = u / h``, then all velocities zeroed; the lateral contraction
    is left to develop, so the start is not biased towards the reference), then
    relaxes under the dashpots (implicit own-body treatment, ``h`` half its
    spring limit) until ``nu`` and ``E`` change by less than ``settle`` over
    ``check_every`` steps.

    Why the reference is exact here: the lattice is a Bravais lattice, so in the
    affine state every bulk body sits at a centre of inversion and feels no net
    force or torque. With this orientation each side body (straight columns)
    misses the bonds at 150 and 210 degrees, whose forces sum to the traction
    ``sigma . e_x l = 0`` of uniaxial stress, and their torques cancel
    (``Delta_t`` changes sign between the two); top and bottom bodies miss
    mirror-image bonds (x forces and torques cancel) or the vertical one (no x
    force), their y force is the driver's; the corners are the non-protruding
    ends of even columns (missing 90, 150 and 210 degrees: balanced). So the
    affine state ``eps_x = -nu eps_y`` is the exact equilibrium of the finite
    lattice. Rotations enter it nowhere (``Delta_t = l t . eps . n`` in both
    forms, relative rotations zero), so ``R/r`` does not change ``E`` or ``nu``.

    Measurements: strains from a least-squares fit of the interior bodies'
    displacements (away from the driven bodies and the sides by two
    spacings); stress by Love-Weber over the interior bodies, ``sigma = -(1 /
    (N A_cell)) sum_bodies sum_interactions (1/2) F_j (x) (x_j - x_i)``, ``A_cell =
    (sqrt 3 / 2) l^2`` (``F_j`` the force on ``j``, tension positive); and from
    the top drivers: per pair of columns the top bodies miss the bonds crossing
    a horizontal cut of width ``sqrt 3 l``, the extra even column its vertical
    bond, so ``F_top = n_odd sqrt 3 l sigma + Kn l eps_y``.

    Tolerance 1e-4: geometric nonlinearity is O(strain) = 1e-5 relative; the
    relaxation is stopped when the measured moduli change by less than
    ``settle`` per ``check_every`` steps (the slowest mode then leaves less
    than 1e-6 of its amplitude); round-off of displacements ``u ~ strain L``
    at positions ``L``: 1e-11. The brief's acceptance is 2 %.
    """
    pts, col, bottom, top, pairs = column_lattice(n_cols, n_rows)
    driven = bottom | top
    kn, kt = interaction_stiffness(section, l0=1.0)
    e_ref, nu_ref = lattice_moduli(N_PTS * kn, N_PTS * kt)

    def build(dt):
        lattice = Scene(dt=dt, bond_displacement=mode, bond_damping="implicit")
        for b, p in enumerate(pts):
            lattice.add_disc(radius, p, density=1.0,
                             driven=(False, True, False) if driven[b] else False)
        paste = CohesionParams(R_over_r=R_over_r, E=E_PASTE, nu=NU, sigma_r=UNBREAKABLE,
                               damping_ratio=damping_ratio)
        for i, j in pairs:
            lattice.bond(int(i), int(j), paste, section=section)
        return lattice

    with single_thread():
        step = 0.5 * build(1.0).critical_dt("implicit") if h is None else h
        scene = build(step)
        t0 = time.perf_counter()
        disp = np.column_stack((np.zeros(len(pts)), strain * pts[:, 1]))
        for b in range(len(pts)):
            scene.set_velocity(b, disp[b] / step)
        scene.step(1)
        for b in range(len(pts)):
            scene.set_velocity(b, (0.0, 0.0))
        margin = 2.0
        x_lo, x_hi = pts[:, 0].min() + margin, pts[:, 0].max() - margin
        y_lo, y_hi = pts[:, 1].min() + 0.5 + margin, pts[:, 1].max() - 0.5 - margin
        inner = ((pts[:, 0] > x_lo) & (pts[:, 0] < x_hi) & (pts[:, 1] > y_lo)
                 & (pts[:, 1] < y_hi))

        def measure():
            u = scene.positions - pts
            design = np.column_stack((np.ones(inner.sum()), pts[inner]))
            cx = np.linalg.lstsq(design, u[inner, 0], rcond=None)[0]
            cy = np.linalg.lstsq(design, u[inner, 1], rcond=None)[0]
            eps_x, eps_y = cx[1], cy[2]
            df = scene.bonds()
            bi, bj = df.body_i.to_numpy(), df.body_j.to_numpy()
            pos = scene.positions
            branch = pos[bj] - pos[bi]
            force = df[["fx", "fy"]].to_numpy()
            weight = 0.5 * (inner[bi].astype(float) + inner[bj].astype(float))
            sigma = -np.einsum("k,ka,kb->ab", weight, force, branch) / (
                inner.sum() * 0.5 * math.sqrt(3.0))
            sigma = 0.5 * (sigma + sigma.T)
            f_top = -sum(scene.reaction(int(b))[1] for b in np.flatnonzero(top))
            n_odd = (n_cols - 1) // 2
            e_top = (f_top / eps_y - N_PTS * kn) / (n_odd * math.sqrt(3.0))
            return {"nu": -eps_x / eps_y, "E": sigma[1, 1] / eps_y, "E_top": e_top,
                    "sxx": sigma[0, 0] / sigma[1, 1], "sxy": sigma[0, 1] / sigma[1, 1],
                    "eps_y": eps_y}

        done = 1
        last = measure()
        while done < max_steps:
            scene.step(check_every)
            done += check_every
            now = measure()
            change = max(abs(now["nu"] - last["nu"]), abs(now["E"] - last["E"]) / abs(now["E"]))
            last = now
            if change < settle:
                break
        wall = time.perf_counter() - t0
    tol = 1e-4
    params = {"mode": mode, "R_over_r": R_over_r, "strain": strain, "h": step}
    label = f"{mode}, R/r = {R_over_r:g}"
    note = f"relaxed {done} steps, last change {change:.1e}; acceptance 2 %"
    return [
        CaseResult(CASE15, f"{label}: E (interior strain, Love-Weber stress)", e_ref, last["E"],
                   tol, done, wall, params=params, note=note),
        CaseResult(CASE15, f"{label}: nu (interior strains)", nu_ref, last["nu"], tol, done,
                   wall, params=params, note=note),
        CaseResult(CASE15, f"{label}: E (top driver force)", e_ref, last["E_top"], tol, done,
                   wall, params=params, note="F_top = n_odd sqrt 3 l sigma + Kn l eps_y"),
        CaseResult(CASE15, f"{label}: sigma_xx / sigma_yy (uniaxial stress)", 0.0, last["sxx"],
                   tol, done, wall, absolute=True, params=params),
    ]


def case_15_triangular_lattice(configs=(("objective", 0.0), ("objective", 1.0),
                                        ("objective", 2.0), ("paper", 1.0))):
    """Regular triangular lattice under uniaxial stress: ``E`` and ``nu`` against the
    homogenisation (:func:`lattice_moduli`), for several ``R/r`` and both forms.
    See :func:`lattice_test`."""
    rows = []
    for mode, ratio in configs:
        rows += lattice_test(mode, ratio)
    return rows


# --------------------------------------------------------------------------- case 16


def jittered_packing(n_side=20, spacing=1.6, jitter=0.02, size_range=(0.5, 1.5), seed=1):
    """Centres of a triangular lattice (``n_side`` x ``n_side``, spacing 1.6 so that
    diameters up to 1.5 never touch) jittered by up to ``jitter``, and radii with
    diameters uniform in ``size_range`` (the range of docs/model.md section 7). Returns
    ``(centres, radii, density)`` with the density making the mean mass 1."""
    rng = np.random.default_rng(seed)
    k, c = np.divmod(np.arange(n_side * n_side), n_side)
    pts = np.column_stack(((c + 0.5 * (k % 2)) * spacing, k * 0.5 * math.sqrt(3.0) * spacing))
    pts = pts + rng.uniform(-jitter, jitter, pts.shape)
    radii = 0.5 * rng.uniform(size_range[0], size_range[1], len(pts))
    return pts, radii, 1.0 / float(np.mean(math.pi * radii ** 2))


def bonded_packing(dt, R_over_r, damping="explicit", mode="objective", n_side=20, seed=1,
                   speed=1e-3, damping_ratio=1.0, sigma_r=1e6):
    """A :func:`jittered_packing` bonded by :func:`cdem.prep.network.bond_delaunay`
    (Delaunay pairs, mirror rule, Voronoi sections / 2), with random velocities (normal, standard
    deviation ``speed``, also for the spins). ``sigma_r = 1e6``: nothing breaks,
    so a breakage cannot mask a blow-up. Returns the scene and the network stats."""
    pts, radii, density = jittered_packing(n_side, seed=seed)
    vel = np.random.default_rng(seed + 1).normal(0.0, speed, (len(pts), 3))
    scene = Scene(dt=dt, bond_displacement=mode, bond_damping=damping)
    for b in range(len(pts)):
        scene.add_disc(radii[b], pts[b], velocity=vel[b, :2], omega=vel[b, 2], density=density)
    stats = bond_delaunay(scene, CohesionParams(R_over_r=R_over_r, sigma_r=sigma_r,
                                                damping_ratio=damping_ratio), section="voronoi")
    return scene, stats


BLOWUP_GROWTH = 1e3


def blows_up(scene, n_steps=2000, chunk=100):
    """True when the kinetic energy grows by ``BLOWUP_GROWTH`` or the state turns
    non-finite within ``n_steps`` (checked every ``chunk`` steps: the engine then
    raises ``RuntimeError``). The search runs above the predicted limit on purpose,
    so the engine's warning about it is silenced here."""
    k0 = scene.kinetic_energy()
    done = 0
    try:
        while done < n_steps:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", "dt = .* exceeds the predicted critical",
                                        RuntimeWarning)
                scene.step(chunk)
            done += chunk
            k = scene.kinetic_energy()
            if not math.isfinite(k) or k > BLOWUP_GROWTH * k0:
                return True
    except RuntimeError:
        return True
    return False


def observed_critical_dt(build, predicted, resolution=1.02, bracket=1.5, n_steps=2000,
                         max_factor=64.0):
    """Bisection (geometric) on ``dt`` for the blow-up of ``build(dt)``: starts from
    ``[predicted / bracket, predicted bracket]``, widens it by ``bracket`` until
    the lower end is stable and the upper end blows up, then halves it until
    ``hi / lo <= resolution``. Returns ``(lo, hi, probes)``."""
    lo, hi = predicted / bracket, predicted * bracket
    probes = 0

    def unstable(dt):
        nonlocal probes
        probes += 1
        return blows_up(build(dt), n_steps)

    while unstable(lo):
        hi, lo = lo, lo / bracket
        if lo < predicted / max_factor:
            return 0.0, hi, probes
    while not unstable(hi):
        lo, hi = hi, hi * bracket
        if hi > predicted * max_factor:
            return lo, math.inf, probes
    while hi / lo > resolution:
        mid = math.sqrt(lo * hi)
        if unstable(mid):
            hi = mid
        else:
            lo = mid
    return lo, hi, probes


def stability_rows(R_over_r, damping="explicit", mode="objective", n_side=20,
                   resolution=1.02, n_steps=2000):
    """Predicted ``critical_dt(damping)`` against the observed blow-up step.

    Blow-up: kinetic energy x ``BLOWUP_GROWTH`` within ``n_steps`` from random
    velocities of 1e-3 (:func:`blows_up`): an unstable mode grows by at least
    ``(1e3)^(1/2)`` in amplitude in 2000 steps only if its growth factor per
    step exceeds ``1 + 1.7e-3``, so the observed limit sits slightly above
    the true one (by a fraction of the bisection resolution for a sharp
    limit). Tolerance: the acceptance factor 1.5 (relative 0.5 on the
    ratio); the row reports ``observed = sqrt(lo hi)``.
    """
    def build(dt):
        return bonded_packing(dt, R_over_r, damping, mode, n_side)[0]

    t0 = time.perf_counter()
    with single_thread():
        probe, stats = bonded_packing(1.0, R_over_r, damping, mode, n_side)
        predicted = probe.critical_dt(damping)
        lo, hi, probes = observed_critical_dt(build, predicted, resolution, n_steps=n_steps)
    wall = time.perf_counter() - t0
    if lo > 0.0 and math.isfinite(hi):
        observed = math.sqrt(lo * hi)
    else:  # no blow-up found within max_factor of the prediction, or none stable
        observed = lo if lo > 0.0 else hi
    return [CaseResult(
        CASE16, f"{mode}, {damping} dashpots, R/r = {R_over_r:g}: observed blow-up dt / "
        "predicted critical_dt", 1.0, observed / predicted, 0.5, probes * n_steps, wall,
        params={"mode": mode, "damping": damping, "R_over_r": R_over_r,
                "n_bodies": n_side * n_side, "n_pairs": stats.get("n_after_reduction")},
        note=f"predicted {predicted:.4g}, stable at {lo:.4g}, blows up at {hi:.4g} "
             f"({probes} runs of {n_steps} steps); acceptance factor 1.5")]


def implicit_run(R_over_r, mode="objective", dt=0.1, n_side=20, n_steps=10_000, chunk=50):
    """The implicit own-body treatment at ``dt``: kinetic energy bounded.

    Undamped, the scheme keeps ``K <= K0 / (1 - (h w_max / 2)^2)`` (fact 1 applied
    to the top mode, ``w_max = 2 / critical_dt("none")``, starting from rest
    length: ``U0 = 0``); the dashpots only remove energy. Row: ``max K / K0``
    against 1 with that band as absolute tolerance (a blow-up gives 1e3 or more).
    The final ``K / K0`` is in the note.
    """
    t0 = time.perf_counter()
    with single_thread():
        scene, stats = bonded_packing(dt, R_over_r, "implicit", mode, n_side)
        omega_max = 2.0 / scene.critical_dt("none")
        k0 = scene.kinetic_energy()
        peak = 1.0
        done = 0
        try:
            while done < n_steps:
                scene.step(chunk)
                done += chunk
                peak = max(peak, scene.kinetic_energy() / k0)
        except (RuntimeError, ValueError):
            peak = math.inf
        final = scene.kinetic_energy() / k0 if math.isfinite(peak) else math.inf
    wall = time.perf_counter() - t0
    beta = (0.5 * dt * omega_max) ** 2
    band = 1.0 / (1.0 - beta) - 1.0 if beta < 1.0 else math.inf
    return [CaseResult(
        CASE16, f"{mode}, implicit dashpots, R/r = {R_over_r:g}, dt = {dt:g}: max kinetic "
        "energy / initial", 1.0, peak, band, n_steps, wall, absolute=True,
        params={"mode": mode, "R_over_r": R_over_r, "dt": dt, "n_bodies": n_side * n_side},
        note=f"sampled every {chunk} steps; final K / K0 = {final:.2e}; h w_max = "
             f"{dt * omega_max:.3f}")]


def case_16_stability(ratios=(0.0, 1.0, 2.0), n_side=20, resolution=1.02, implicit_steps=10_000):
    """Critical time step: prediction against blow-up (explicit dashpots, the
    acceptance case, and the paper form at the largest ``R/r``), the same for
    the implicit own-body treatment, and runs at ``dt = 0.1`` with implicit
    dashpots, on a 400-disc packing with diameters in [0.5, 1.5]. See
    :func:`stability_rows` and :func:`implicit_run`."""
    rows = []
    for ratio in ratios:
        rows += stability_rows(ratio, "explicit", n_side=n_side, resolution=resolution)
    rows += stability_rows(ratios[-1], "explicit", "paper", n_side=n_side, resolution=resolution)
    for ratio in ratios:
        rows += stability_rows(ratio, "implicit", n_side=n_side, resolution=resolution)
    rows += stability_rows(ratios[-1], "implicit", "paper", n_side=n_side, resolution=resolution)
    for ratio in ratios:
        rows += implicit_run(ratio, n_side=n_side, n_steps=implicit_steps)
    rows += implicit_run(ratios[-1], "paper", n_side=n_side, n_steps=implicit_steps)
    return rows


# --------------------------------------------------------------------------- energy test


def interaction_sections(scene, R_over_r):
    """Per-interaction sections of a scene bonded by ``bond_delaunay`` with the default
    rules: the same :func:`cdem.prep.network.build_network` call on the same
    centres, checked against the scene's pair list."""
    df = scene.bonds()
    radii = np.array([scene.equivalent_radius(b) for b in range(scene.n_bodies)])
    net = build_network(scene.positions, radii, section="voronoi", R_over_r=R_over_r,
                        n_pts=N_PTS)
    pairs = np.repeat(net.pairs, N_PTS, axis=0)
    if not np.array_equal(pairs, df[["body_i", "body_j"]].to_numpy()):
        raise RuntimeError("interaction_sections: the network does not match the scene's")
    return np.repeat(net.section, N_PTS)


def cluster_energy(mode, R_over_r, n_side=7, frac=0.5, n_samples=300, every=100, speed=1e-3,
                   nu=NU):
    """Undamped bonded cluster (a :func:`jittered_packing` of ``n_side^2`` discs) with
    random velocities (zero total momentum and angular momentum), ``h = frac
    critical_dt("none")`` (``h w_max = 2 frac``).

    Energy: the staggered ``E_s`` of fact 2 every ``every`` steps, with ``U`` from
    :meth:`Scene.bonds` (``Delta_n``, ``Delta_t`` at ``q_m``) and ``kn = E S / l0``,
    ``kt = kn / (2 (1 + nu))`` from the sections (:func:`interaction_sections`).
    ``E_s`` is exactly conserved for the linearised dynamics; what moves it are
    the energy's cubic terms (the turning of ``n`` and of the frame with the
    displacements), whose size relative to ``E`` is of the order of the largest
    strain ``eps = max(|Delta_n|, |Delta_t|) / l0`` reached (rotations enter the
    energy only through ``Delta``; a rigid turn of the objective form's frame not
    at all), weighted in Stoermer-Verlet's modified energy by ``(h w)^2``.
    Tolerance on the band ``(max - min) / mean`` and on the drift (mean of the
    last tenth of the samples against the first): ``(h w_max)^2 eps / 4``; the
    objective form, whose force is the exact gradient of its rotation-invariant
    energy, stays below it by more than an order of magnitude.

    Also: angular momentum ``L`` about the origin, exactly conserved when the
    cohesive forces and torques sum to zero about any point (objective form;
    round-off ``ROUNDING_OPS n eps`` times the sum of the initial ``|m x v| + |I
    w|``; the step conserves ``L`` because ``q_{n+1} = q_m + (h / 2) v_{n+1}`` and
    the forces act at ``q_m``). The paper form's ``L`` is documented.

    The paper form with ``kn != kt`` is not conservative: its force
    ``-(kn Delta_n n + kt Delta_t t)`` with ``n = d / |d|`` misses the term
    ``(kn - kt) Delta_n Delta_t / |d| t`` of the gradient of ``(1/2)(kn Delta_n^2 +
    kt Delta_t^2)`` (the curl of ``(n0 . n) n`` is not zero), so no energy of
    this form is conserved, and its ``E_s`` wanders. With ``nu = -1/2``
    (``kn = kt``) the force is ``-k (d - l0 n0)``, a gradient: conserved.
    """
    pts, radii, density = jittered_packing(n_side, seed=2)
    rng = np.random.default_rng(5)
    vel = rng.normal(0.0, speed, (len(pts), 3))
    mass = density * math.pi * radii ** 2
    inertia = 0.5 * mass * radii ** 2
    vel[:, :2] -= (mass[:, None] * vel[:, :2]).sum(axis=0) / mass.sum()
    centre = (mass[:, None] * pts).sum(axis=0) / mass.sum()
    rel = pts - centre
    ang_mom = (mass * (rel[:, 0] * vel[:, 1] - rel[:, 1] * vel[:, 0])).sum() + (
        inertia * vel[:, 2]).sum()
    spin = ang_mom / ((mass * (rel ** 2).sum(axis=1)).sum() + inertia.sum())
    vel[:, 0] += spin * rel[:, 1]
    vel[:, 1] -= spin * rel[:, 0]
    vel[:, 2] -= spin

    def build(dt, with_velocity):
        scene = Scene(dt=dt, bond_displacement=mode, bond_damping="explicit")
        for b in range(len(pts)):
            v = vel[b] if with_velocity else np.zeros(3)
            scene.add_disc(radii[b], pts[b], velocity=v[:2], omega=v[2], density=density)
        bond_delaunay(scene, CohesionParams(R_over_r=R_over_r, sigma_r=1e6, nu=nu,
                                            damping_ratio=0.0), section="voronoi")
        return scene

    t0 = time.perf_counter()
    with single_thread():
        probe = build(1.0, False)
        h = frac * probe.critical_dt("none")
        scene = build(h, True)
        df0 = scene.bonds()
        sections = interaction_sections(scene, R_over_r)
        l0 = np.linalg.norm(pts[df0.body_j] - pts[df0.body_i], axis=1)
        kn = E_PASTE * sections / l0
        kt = kn / (2.0 * (1.0 + nu))
        energy, strain, turn, momentum = [], 0.0, 0.0, []
        scale = float((mass * np.linalg.norm(pts, axis=1) * np.linalg.norm(vel[:, :2], axis=1)
                       ).sum() + (inertia * np.abs(vel[:, 2])).sum())
        for _ in range(n_samples):
            scene.step(every - 1)
            va = np.column_stack((scene.velocities, scene.omegas))
            scene.step(1)
            vb = np.column_stack((scene.velocities, scene.omegas))
            df = scene.bonds()
            dn, dt_ = df.delta_n.to_numpy(), df.delta_t.to_numpy()
            kin = 0.5 * float((mass * (va[:, 0] * vb[:, 0] + va[:, 1] * vb[:, 1])
                               + inertia * va[:, 2] * vb[:, 2]).sum())
            energy.append(kin + 0.5 * float((kn * dn ** 2 + kt * dt_ ** 2).sum()))
            strain = max(strain, float(np.max(np.maximum(np.abs(dn), np.abs(dt_)) / l0)))
            turn = max(turn, float(np.abs(scene.angles).max()))
            p = scene.positions
            momentum.append(float((mass * (p[:, 0] * vb[:, 1] - p[:, 1] * vb[:, 0])).sum()
                                  + (inertia * vb[:, 2]).sum()))
    wall = time.perf_counter() - t0
    energy = np.array(energy)
    tenth = max(n_samples // 10, 1)
    tol = (2.0 * frac) ** 2 * strain / 4.0
    band = float(np.ptp(energy) / np.mean(energy))
    drift = float(np.mean(energy[-tenth:]) / np.mean(energy[:tenth]) - 1.0)
    steps = n_samples * every
    params = {"mode": mode, "R_over_r": R_over_r, "h": h, "nu": nu, "bodies": len(pts)}
    label = f"{mode}, R/r = {R_over_r:g}" + (f", nu = {nu:g}" if nu != NU else "")
    note = f"largest strain {strain:.2e}, rotation {turn:.2e} rad; h w_max = {2 * frac:g}"
    rows = [
        CaseResult(CASE_ENERGY, f"{label}: energy band (max - min) / mean", 0.0, band, tol,
                   steps, wall, absolute=True, params=params, note=note),
        CaseResult(CASE_ENERGY, f"{label}: energy drift, last tenth vs first", 0.0, abs(drift),
                   tol, steps, wall, absolute=True, params=params, note=note),
    ]
    ang = float(np.max(np.abs(momentum)))
    rows.append(CaseResult(
        CASE_ENERGY, f"{label}: angular momentum, max / sum of the initial moments", 0.0,
        ang / scale, ROUNDING_OPS * steps * EPS if mode == "objective" else math.inf, steps,
        wall, absolute=True, params=params,
        note="conserved by the objective form" if mode == "objective"
        else "documented: the paper form's forces have a net moment"))
    return rows


def case_energy_bonded_cluster(ratios=(0.0, 1.0, 2.0), n_samples=300, every=100):
    """The energy test of docs/model.md section 5.4: undamped bonded clusters keep their
    energy, for
    each ``R/r`` and both forms, plus the paper form at ``kn = kt`` (``nu = -1/2``).
    See :func:`cluster_energy`."""
    rows = []
    for mode in MODES:
        for ratio in ratios:
            rows += cluster_energy(mode, ratio, n_samples=n_samples, every=every)
    for ratio in ratios:
        rows += cluster_energy("paper", ratio, n_samples=n_samples, every=every, nu=-0.5)
    # The paper form is not rotation invariant: the cluster's rotations strain it past
    # the linear regime of the band bound above. A conservative force under
    # Stoermer-Verlet still has an O(h^2) energy error with no secular part: halving
    # h divides the band and the drift by ~4 (the test accepts [3, 5.5]); shown for
    # the rows outside the linear bound.
    for ratio in ratios:
        coarse = cluster_energy("paper", ratio, frac=0.5, every=100)[:2]
        fine = cluster_energy("paper", ratio, frac=0.25, every=200)[:2]
        for a, b in zip(coarse, fine, strict=True):
            if a.passed:
                continue  # within the linear bound already
            rows.append(CaseResult(a.case, a.quantity + ": value at h / value at h/2", 4.0,
                                   a.measured / b.measured, 0.375, a.steps + b.steps,
                                   a.wall_time + b.wall_time, params=a.params,
                                   note="order 2, no secular drift"))
    return rows


# --------------------------------------------------------------------------- orders


def convergence_rows(hws=(0.2, 0.1, 0.05, 0.025), period_hws=(0.4, 0.2, 0.1, 0.05)):
    """Error against ``h`` (observed order ``p = log2(e_h / e_(h/2))``, ``h`` halved).

    - undamped period against the continuous ``2 pi / w``: the scheme's
      dispersion ``Omega / w - 1 = -(h w)^2 / 24 + ...``, second order (``p = 2``);
      the period is the engine's by zero crossings over 200 periods;
    - critically damped step response, explicit and implicit dashpots, largest
      error against ``x(t)``: first order (``p = 1``, fact 3), whose
      constant the modified equation gives; and against the modified
      equation's solution ``x~(t)``: second order (``p = 2``).
    """
    out = []

    def add(rows, settings, errors, note):
        orders = [float("nan")] + observed_orders(list(settings), errors)
        for r, p in zip(rows, orders, strict=True):
            r.params = {**r.params, "sweep": "h"}
            r.note = note + (f"; observed p = {p:.2f}" if math.isfinite(p) else "")
            out.append(r)

    rows, errs = [], []
    for hw in period_hws:
        n_steps = int(math.ceil(200 * 2.0 * math.pi / hw))
        r = axial_oscillation("objective", hw, n_steps, window_periods=20)[0]
        row = CaseResult(CASE11, f"period vs continuous 2 pi / w, h w = {hw}", 2.0 * math.pi,
                         r.measured, math.inf, r.steps, r.wall_time, params=dict(r.params))
        rows.append(row)
        errs.append(row.error)
    add(rows, period_hws, errs, "second order expected")
    for damping in ("explicit", "implicit"):
        rows, errs, mod_rows, mod_errs = [], [], [], []
        for hw in hws:
            rr, info = step_response("objective", damping, hw)
            rows.append(rr[1])
            errs.append(info["error"])
            mod_rows.append(CaseResult(
                CASE11, f"step response {damping}, h w = {hw}: max error vs the modified "
                "equation's x~(t), / (F/k)", 0.0, info["modified_error"], math.inf,
                info["steps"], info["wall"], absolute=True, params=dict(rr[1].params)))
            mod_errs.append(info["modified_error"])
        add(rows, hws, errs, "first order expected")
        add(mod_rows, hws, mod_errs, "second order expected")
    return out
