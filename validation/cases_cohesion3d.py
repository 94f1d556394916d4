"""Validation cases of the cohesive law in 3D (``Scene3D.bond``; docs/model.md section 11):
the stiffness of one bonded pair in its four modes, breakage at the thresholds, and an FCC
lattice against its homogenised moduli. Every ``case_*`` function returns
:class:`~validation.CaseResult` rows; its docstring gives the reference and the tolerance.

Units: the paste's ``E = 1``, ``nu = 0.25``; lengths in the pair's centre distance or the
lattice's bond length; densities 1.

How a small motion is imposed and its force read: both bodies of a pair are driven
(prescribed), so nothing but the imposed motion moves them. One step at the velocity
``u / h`` (or the angular velocity ``theta / h``) moves a body by exactly ``u`` (turns it
by exactly ``theta``: the rotation is integrated exactly, ``rigid3d``); the next step, at
zero velocity, evaluates the law at the moved configuration with no dashpot force, and
the body's reaction (``Scene3D.reaction``: its contacts, none here, and its bonds) is the
springs' force and torque about the centroid.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cdem.engine.laws.cohesion import CohesionParams, pair_frame3
from cdem.geometry3d import cube, tetrahedron
from cdem.scene3d import Scene3D
from validation import CaseResult
from validation.cases_cohesion import single_thread

E_PASTE = 1.0
NU = 0.25
N_PTS = 3
# sigma_r making the thresholds 10 l0: never reached.
UNBREAKABLE = 10.0
MODES = ("objective", "paper")

CASE_STIFF = "3D-10 bonded pair stiffness"
CASE_BREAK = "3D-11 breakage"
CASE_FCC = "3D-12 FCC lattice"

# Imposed motions: 1e-6 of the centre distance, 1e-6 rad.
SMALL = 1e-6
# The stiffness rows' tolerance: the law's terms of second order are SMALL of the first
# (geometric nonlinearity: a turn of the frame by the motion itself), rounding of the
# centre distance (positions ~ 3 l0, eps 2.2e-16) is 1e-10 of a 1e-6 motion; 10 x the
# larger. The issue asks 1 %.
STIFF_TOL = 10 * SMALL


def _pair_scene(mode, shapes, direction, R_over_r, h=1e-3):
    """Two driven bodies (``shapes``: ("sphere", r) or ("poly", vertices)) a distance 2
    apart along ``direction`` (unit), bonded with unbreakable paste; returns ``(scene, i,
    j, n0, R, kn, kt)`` with ``R, kn, kt`` as the law takes them (section ``pi R^2 / 3``,
    ``l0 = 2``)."""
    scene = Scene3D(dt=h, bond_displacement=mode)
    ids = []
    centre = np.array([0.3, -0.2, 0.5])
    for k, (kind, size) in enumerate(shapes):
        pos = centre + 2.0 * k * np.asarray(direction)
        if kind == "sphere":
            ids.append(scene.add_sphere(size, position=pos, driven=True))
        else:
            ids.append(scene.add_polyhedron(size, position=pos, driven=True))
    i, j = ids
    scene.bond(i, j, CohesionParams(E=E_PASTE, nu=NU, sigma_r=UNBREAKABLE, R_over_r=R_over_r))
    n0 = (scene.positions[j] - scene.positions[i])
    l0 = float(np.linalg.norm(n0))
    big_r = R_over_r * min(scene.equivalent_radius(i), scene.equivalent_radius(j))
    kn = E_PASTE * math.pi * big_r ** 2 / N_PTS / l0
    return scene, i, j, n0 / l0, big_r, kn, kn / (2.0 * (1.0 + NU))


def _impose(scene, moves):
    """One step with the given ``{body: (velocity, omega)}`` (the others at rest), then one
    at rest: returns the reactions ``{body: (6,)}`` of the second."""
    h = scene.dt
    for b, (v, w) in moves.items():
        scene.set_velocity(b, np.asarray(v) / h, np.asarray(w) / h)
    scene.step(1)
    for b in moves:
        scene.set_velocity(b, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    scene.step(1)
    return {b: scene.reaction(b) for b in moves}


def _perpendicular(n0, angle=0.7):
    """A unit vector orthogonal to ``n0`` at ``angle`` from the law's first point's axis
    (so that no result leans on the triangle's placement)."""
    t1, t2 = pair_frame3(n0)
    return math.cos(angle) * t1[0] + math.sin(angle) * t2[0]


PAIRS = {
    "two spheres r = 0.5": ((("sphere", 0.5), ("sphere", 0.5)), 1.0),
    "cube and tetrahedron, R/r = 0.6": ((("poly", cube(0.9)), ("poly", tetrahedron(1.3))), 0.6),
}


def pair_stiffness(mode="objective", pair="two spheres r = 0.5") -> list[CaseResult]:
    """3D-10: one bonded pair's four stiffnesses against the three-point formulas
    (docs/model.md section 11): axial ``3 kn``, shear ``3 kt``, twist about ``n0`` ``3 kt
    R^2``, bending ``(3/2) kn R^2``.

    The motions (each from the bonding configuration, a fresh scene each; the centre line
    oblique, ``(2, 1, 2) / 3``): ``j`` moved by ``u`` along ``n0`` (axial: ``F_j = -3 kn u
    n0``) or along a ``b`` orthogonal to it (shear: ``F_j = -3 kt u b``); ``j`` turned by
    ``theta`` about ``n0`` (twist: ``T_j = -3 kt R^2 theta n0``, each point sheared by
    ``R theta`` at the lever ``R``); ``i`` and ``j`` turned by ``-theta / 2`` and ``+theta
    / 2`` about ``b`` (bending: the points' stretch is ``theta R sin(phi)``, ``sum
    sin^2(phi) = 3/2`` over three points 120 degrees apart whatever ``b``, so ``T_j = -(3/2)
    kn R^2 theta b``; the pair's mean rotation is nil, so no shear enters). Tolerance
    :data:`STIFF_TOL`."""
    shapes, ratio = PAIRS[pair]
    direction = np.array([2.0, 1.0, 2.0]) / 3.0
    rows = []
    with single_thread():
        for quantity in ("axial", "shear", "twist", "bending"):
            scene, i, j, n0, big_r, kn, kt = _pair_scene(mode, shapes, direction, ratio)
            b = _perpendicular(n0)
            u = SMALL * 2.0
            theta = SMALL
            zero = np.zeros(3)
            t0 = time.perf_counter()
            if quantity == "axial":
                r = _impose(scene, {j: (u * n0, zero), i: (zero, zero)})[j]
                ref, got = 3 * kn, -float(r[0:3] @ n0) / u
            elif quantity == "shear":
                r = _impose(scene, {j: (u * b, zero), i: (zero, zero)})[j]
                ref, got = 3 * kt, -float(r[0:3] @ b) / u
            elif quantity == "twist":
                r = _impose(scene, {j: (zero, theta * n0), i: (zero, zero)})[j]
                ref, got = 3 * kt * big_r ** 2, -float(r[3:6] @ n0) / theta
            else:
                r = _impose(scene, {i: (zero, -0.5 * theta * b), j: (zero, 0.5 * theta * b)})[j]
                ref, got = 1.5 * kn * big_r ** 2, -float(r[3:6] @ b) / theta
            wall = time.perf_counter() - t0
            rows.append(CaseResult(CASE_STIFF, f"{mode}, {pair}: {quantity}", ref, got, STIFF_TOL,
                                   2, wall, params={"mode": mode, "R": big_r, "kn": kn},
                                   note="acceptance 1 %"))
    return rows


def case_3d_10_pair_stiffness() -> list[CaseResult]:
    """3D-10 for both relative displacements and both pairs (:func:`pair_stiffness`)."""
    rows = []
    for mode in MODES:
        for pair in PAIRS:
            rows += pair_stiffness(mode, pair)
    return rows


def breakage(mode="objective", kind="tension", sigma_r=2e-3, per_step=1.0 / 37.3,
             h=1e-3) -> list[CaseResult]:
    """3D-11: a pair pulled apart (``kind = "tension"``, along ``n0``) or sheared (along
    ``b`` orthogonal to it) at a constant speed breaks its three interactions at the step
    the law's threshold predicts, in the mode it predicts, for good.

    The pass of step ``s`` (0-based) sees the predicted configuration, displaced by ``u_s
    = v h (s + 1/2)``; ``v h = per_step x`` the threshold (not a divisor of it: no tie).
    The thresholds: ``Delta_n_max = l0 sigma_r / E`` and ``Delta_t_max = 2 (1 + nu) l0
    sigma_r_t / E = l0 sigma_r / E`` at the paper's ``sigma_r_t`` (docs/model.md section
    5.6). The pass's displacement: tension: ``Delta_n = u`` (both forms: the points move
    along ``n0``, which is ``d / |d|``); shear: ``|Delta_t| = u`` (objective: no rotation,
    ``Q = I``) or ``u l0 / sqrt(l0^2 + u^2)`` (paper: ``n`` turns with ``d``). Expected:
    the first ``s`` past the threshold, exactly (the acceptance: within one step); then
    reversing the motion as far leaves the three broken with no force (irreversible)."""
    direction = np.array([2.0, 1.0, 2.0]) / 3.0
    with single_thread():
        scene = Scene3D(dt=h, bond_displacement=mode)
        i = scene.add_sphere(0.5, position=(0.0, 0.0, 0.0), driven=True)
        j = scene.add_sphere(0.5, position=2.0 * direction, driven=True)
        paste = CohesionParams(E=E_PASTE, nu=NU, sigma_r=sigma_r, R_over_r=1.0)
        scene.bond(i, j, paste)
        l0 = 2.0
        threshold = l0 * sigma_r / E_PASTE
        axis = direction if kind == "tension" else _perpendicular(direction)
        du = per_step * threshold
        scene.set_velocity(j, du / h * axis)

        def seen(s):
            u = du * (s + 0.5)
            if kind == "shear" and mode == "paper":
                return u * l0 / math.sqrt(l0 * l0 + u * u)
            return u

        expected = next(s for s in range(10_000) if seen(s) > threshold)
        t0 = time.perf_counter()
        scene.step(expected + 5)
        events = scene.breakages()
        back = expected + 5
        scene.set_velocity(j, -du / h * axis)
        scene.step(back)
        scene.set_velocity(j, (0.0, 0.0, 0.0))
        scene.step(1)
        wall = time.perf_counter() - t0
        after = scene.bonds()
    label = f"{mode}, {kind}"
    steps = events.step.to_numpy() if len(events) else np.array([-1])
    modes = set(events["mode"]) if len(events) else set()
    return [
        CaseResult(CASE_BREAK, f"{label}: interactions broken", N_PTS, len(events), 0.0,
                   expected + 5, wall, absolute=True),
        CaseResult(CASE_BREAK, f"{label}: breakage step (pass of step s, 0-based)", expected,
                   float(steps.max()), 0.0, expected + 5, wall, absolute=True,
                   note="exact; acceptance: within one step"),
        CaseResult(CASE_BREAK, f"{label}: the three in the same step", 0.0,
                   float(steps.max() - steps.min()), 0.0, expected + 5, wall, absolute=True),
        CaseResult(CASE_BREAK, f"{label}: mode is {kind}", 1.0, float(modes == {kind}), 0.0,
                   expected + 5, wall, absolute=True),
        CaseResult(CASE_BREAK, f"{label}: back at the bonding configuration: alive", 0.0,
                   float(after.alive.sum()), 0.0, 2 * back, wall, absolute=True,
                   note="irreversible"),
        CaseResult(CASE_BREAK, f"{label}: back at the bonding configuration: |force|", 0.0,
                   float(np.abs(after[["fx", "fy", "fz"]].to_numpy()).max()), 0.0, 2 * back,
                   wall, absolute=True),
    ]


def case_3d_11_breakage() -> list[CaseResult]:
    """3D-11 in tension and shear for both forms (:func:`breakage`)."""
    rows = []
    for mode in MODES:
        for kind in ("tension", "shear"):
            rows += breakage(mode, kind)
    return rows


def fcc_moduli(kn_pair, kt_pair, a):
    """The homogenised cubic constants ``(C11, C12, C44)`` of an FCC lattice of cube edge
    ``a`` with nearest-neighbour bonds (length ``a / sqrt 2``) of pair stiffnesses ``Kn,
    Kt`` (docs/model.md section 11): ``C11 = 2 (Kn + Kt) / a``, ``C12 = (Kn - Kt) / a``,
    ``C44 = (Kn + Kt) / a``; and along a cube axis ``E = (C11 - C12)(C11 + 2 C12) / (C11 +
    C12)``, ``nu = C12 / (C11 + C12)``. Returns ``(C11, C12, C44, E, nu)``."""
    c11 = 2.0 * (kn_pair + kt_pair) / a
    c12 = (kn_pair - kt_pair) / a
    c44 = (kn_pair + kt_pair) / a
    return c11, c12, c44, (c11 - c12) * (c11 + 2 * c12) / (c11 + c12), c12 / (c11 + c12)


def fcc_sites(n_cells):
    """The FCC sites ``(i, j, k) a / 2``, ``i + j + k`` even, ``0 <= i, j, k <= 2 n_cells``
    (``a = sqrt 2``: bonds of length 1); returns ``(centres, boundary, pairs)``:
    ``boundary`` the sites with an index 0 or ``2 n_cells``, ``pairs`` the
    nearest-neighbour pairs."""
    m = 2 * n_cells
    idx = np.array([(i, j, k) for i in range(m + 1) for j in range(m + 1) for k in range(m + 1)
                    if (i + j + k) % 2 == 0])
    a = math.sqrt(2.0)
    pts = idx * (0.5 * a)
    boundary = ((idx == 0) | (idx == m)).any(axis=1)
    from scipy.spatial import cKDTree

    pairs = np.array(sorted(cKDTree(pts).query_pairs(1.0 + 1e-6)))
    return pts, boundary, pairs


def fcc_lattice(mode="objective", loading="axial", strain=1e-5, n_cells=3, radius=0.3,
                check_every=200, max_steps=20_000, settle=1e-8) -> list[CaseResult]:
    """3D-12: an FCC block of bonded spheres (bond length 1, radius 0.3: no contact) under
    an affine strain imposed on its boundary sites; the interior relaxes from the
    unstrained positions under the dashpots (damping ratio 1, explicit, ``h`` half the
    predicted limit) until the measured stress changes by less than ``settle`` (relative)
    over ``check_every`` steps.

    Why the reference is exact: every interior site keeps its 12 neighbours, and the
    lattice is a Bravais lattice: in the affine state each site is a centre of inversion
    and feels no net force; its three points see the same ``Delta`` (no rotation: the
    torques ``(sum a) x F = 0`` and ``-(1/2) sum d x F = 0`` since ``sum n n^T`` is
    isotropic), so the affine state with no rotation is the exact equilibrium of the
    interior. Loadings: ``axial`` (``eps_zz``: ``sigma_zz = C11 eps``, ``sigma_xx =
    sigma_yy = C12 eps``), ``shear`` (``eps_xy = eps_yx = eps / 2``: ``sigma_xy = C44
    eps``). Stress: Love-Weber over the interior sites, ``sigma = -(1 / (N V_site)) sum
    (1/2) F_j (x) (x_j - x_i)`` over their bonds, ``V_site = a^3 / 4``. The moduli along a
    cube axis follow from the measured ``C11, C12``.

    Tolerance 1e-4: geometric nonlinearity O(strain) = 1e-5 relative; the relaxation is
    stopped below ``settle``; rounding of displacements ``strain L`` at positions ``L``:
    1e-11. The issue asks 1 %."""
    pts, boundary, pairs = fcc_sites(n_cells)
    a = math.sqrt(2.0)
    centre = pts.mean(axis=0)
    eps = np.zeros((3, 3))
    if loading == "axial":
        eps[2, 2] = strain
    else:
        eps[0, 1] = eps[1, 0] = 0.5 * strain
    def build(dt):
        lattice = Scene3D(dt=dt, bond_displacement=mode)
        for b, p in enumerate(pts):
            lattice.add_sphere(radius, position=p, driven=bool(boundary[b]))
        paste = CohesionParams(E=E_PASTE, nu=NU, sigma_r=UNBREAKABLE, R_over_r=1.0)
        lattice.bond_pairs(pairs, paste)
        return lattice

    with single_thread():
        h = 0.5 * build(1.0).critical_dt()
        scene = build(h)
        kn = E_PASTE * math.pi * radius ** 2 / N_PTS / 1.0
        kt = kn / (2.0 * (1.0 + NU))
        c11, c12, c44, e_ref, nu_ref = fcc_moduli(N_PTS * kn, N_PTS * kt, a)
        disp = (pts - centre) @ eps.T
        for b in np.flatnonzero(boundary):
            scene.set_velocity(int(b), disp[b] / h)
        scene.step(1)
        for b in np.flatnonzero(boundary):
            scene.set_velocity(int(b), (0.0, 0.0, 0.0))
        inner = ~boundary
        v_site = a ** 3 / 4.0

        def stress():
            df = scene.bonds()
            bi, bj = df.body_i.to_numpy(), df.body_j.to_numpy()
            pos = scene.positions
            branch = pos[bj] - pos[bi]
            force = df[["fx", "fy", "fz"]].to_numpy()
            weight = 0.5 * (inner[bi].astype(float) + inner[bj].astype(float))
            sig = -np.einsum("k,ka,kb->ab", weight, force, branch) / (inner.sum() * v_site)
            return 0.5 * (sig + sig.T)

        t0 = time.perf_counter()
        done = 1
        last = stress()
        change = math.inf
        while done < max_steps:
            scene.step(check_every)
            done += check_every
            now = stress()
            change = float(np.abs(now - last).max() / np.abs(now).max())
            last = now
            if change < settle:
                break
        wall = time.perf_counter() - t0
        rot = float(np.abs(scene.omegas[inner]).max())
    tol = 1e-4
    label = f"{mode}, {loading}"
    params = {"mode": mode, "strain": strain, "h": h, "n_sites": len(pts)}
    note = f"relaxed {done} steps, last change {change:.1e}; acceptance 1 %"
    if loading == "axial":
        m11 = last[2, 2] / strain
        m12 = 0.5 * (last[0, 0] + last[1, 1]) / strain
        e_got = (m11 - m12) * (m11 + 2 * m12) / (m11 + m12)
        nu_got = m12 / (m11 + m12)
        return [
            CaseResult(CASE_FCC, f"{label}: C11 (sigma_zz / eps_zz)", c11, m11, tol, done, wall,
                       params=params, note=note),
            CaseResult(CASE_FCC, f"{label}: C12 (sigma_xx / eps_zz)", c12, m12, tol, done, wall,
                       params=params, note=note),
            CaseResult(CASE_FCC, f"{label}: E along a cube axis", e_ref, e_got, tol, done, wall,
                       params=params, note=note),
            CaseResult(CASE_FCC, f"{label}: nu along a cube axis", nu_ref, nu_got, tol, done,
                       wall, params=params, note=note),
            CaseResult(CASE_FCC, f"{label}: interior spin at rest [rad/step]", 0.0, rot * h,
                       1e-12, done, wall, absolute=True, params=params),
        ]
    return [CaseResult(CASE_FCC, f"{label}: C44 (sigma_xy / (2 eps_xy))", c44,
                       last[0, 1] / strain, tol, done, wall, params=params, note=note)]


def case_3d_12_fcc_lattice() -> list[CaseResult]:
    """3D-12 for both forms, axial and shear (:func:`fcc_lattice`)."""
    rows = []
    for mode in MODES:
        for loading in ("axial", "shear"):
            rows += fcc_lattice(mode, loading)
    return rows


CASE_STAB = "3D-13 stability"


def bonded_cluster(dt, damping, n=40, seed=0):
    """``n`` free spheres (radii 0.2-0.45, centres at least 0.9 apart in a cube of side 4,
    seeded), bonded to their Delaunay neighbours (``section: radius``, critical damping,
    unbreakable), thrown with small random velocities and spins; no gravity, no walls."""
    rng = np.random.default_rng(seed)
    scene = Scene3D(dt=dt, bond_damping=damping)
    pts = []
    while len(pts) < n:
        p = rng.uniform(0.0, 4.0, 3)
        if all(np.linalg.norm(p - q) > 0.9 for q in pts):
            pts.append(p)
    radii = rng.uniform(0.2, 0.45, n)
    for p, r in zip(pts, radii, strict=True):
        scene.add_sphere(r, position=p, velocity=rng.normal(0.0, 1e-3, 3),
                         omega=rng.normal(0.0, 1e-3, 3))
    scene.bond_delaunay(CohesionParams(E=E_PASTE, nu=NU, sigma_r=UNBREAKABLE,
                                       damping_ratio=1.0), section="radius")
    return scene


def stability(damping="explicit", factors=(0.8, 1.25), n_steps=3000) -> list[CaseResult]:
    """3D-13: the predicted critical step (``Scene3D.critical_dt``, docs/model.md sections
    5.7 and 11.1) against the observed one, for explicit dashpots and implicit own-body
    damping: :func:`bonded_cluster` at 0.8 of the prediction keeps its kinetic energy below
    its start for ``n_steps`` steps (the dashpots take it); at 1.25 it grows beyond 1e6
    times its start or blows up (an unstable mode grows geometrically, a factor > 1.01 a
    step near the limit: 1e6 is reached well within the steps). The bracket is the
    check; the predictions' spread between the treatments (explicit dashpots limit the
    step 60 times below the springs' own limit on these light spheres) is why
    ``bond_damping: auto`` exists."""
    import warnings

    limit = bonded_cluster(1.0, damping).critical_dt(damping)
    rows = []
    with single_thread():
        for f in factors:
            scene = bonded_cluster(f * limit, damping)
            start = scene.kinetic_energy()
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                try:
                    scene.step(n_steps)
                    ratio = scene.kinetic_energy() / start
                except RuntimeError:
                    ratio = math.inf
            wall = time.perf_counter() - t0
            stable = ratio < 1.0
            blew = ratio > 1e6
            expected = f < 1.0
            rows.append(CaseResult(
                CASE_STAB, f"{damping}, dt = {f:g} x predicted {limit:.4g}: "
                + ("stable" if expected else "unstable"), 1.0,
                float(stable if expected else blew), 0.0, n_steps, wall, absolute=True,
                params={"damping": damping, "dt": f * limit},
                note=f"kinetic energy x {ratio:.3g}"))
    return rows


def case_3d_13_stability() -> list[CaseResult]:
    """3D-13: predicted against observed stability, explicit and implicit (:func:`stability`)."""
    return stability("explicit") + stability("implicit")
