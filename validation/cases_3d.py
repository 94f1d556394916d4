"""Validation cases in 3D (``Scene3D``): one body or a few, with known answers, and the
settling pile. Every public ``case_*`` function builds its scenes through
:class:`cdem.Scene3D`, runs them and returns :class:`~validation.CaseResult` rows; its
docstring derives the reference and the tolerance. The tolerances are of the kinds of
:mod:`validation.cases_single` (whose constants are used here):

- round-off: Moreau-Jean at ``theta = 1/2`` integrates a constant force exactly, and a
  single contact, or a symmetric set, is solved exactly by the local solve, so a sliding
  or rolling body's acceleration is exact up to ``ROUNDING_OPS n eps`` of the state after
  ``n`` steps, and the solver's ``SOLVER_FACTOR tol`` of the impulse;
- solver: an impulse is known to ``SOLVER_FACTOR tol`` of its size (relative);
- time step: impacts are caught at the step whose predicted gap closes, so positions are
  off by O(h) (``theta h |v|`` of penetration at an inelastic landing).

Where the issue (issue 26) states a figure (1 % on the accelerations, 1e-6 on the
cradle's velocities and the resting cube's reaction, 1e-8 on its rotation), the row uses
the tighter of that and the derived bound, and says which.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cdem.geometry3d import axis_angle_quat, cube, quat_to_matrix, random_convex, tetrahedron
from cdem.scene3d import Scene3D
from validation import CaseResult
from validation.cases_single import EPS, ROUNDING_OPS, SOLVER_FACTOR

G = 9.81

CASE_REST = "3D-1 rest on a plane"
CASE_ROLL = "3D-2 sphere on incline"
CASE_BLOCK = "3D-3 cube on incline"
CASE_CRADLE = "3D-4 Newton's cradle"
CASE_BOUNCE = "3D-5 elastic bounce"
CASE_TETRA = "3D-6 tetrahedron on a vertex"
CASE_TOWER = "3D-7 tower of cubes"
CASE_EDGE = "3D-8 cube on an edge"
CASE_PILE = "3D-9 pile of polyhedra"


def _timed(scene, n, callback=None):
    t0 = time.perf_counter()
    scene.step(n, callback=callback)
    return time.perf_counter() - t0


# ------------------------------------------------------------------------- 3D-1


def rest_on_plane(h=1e-3, tol=1e-10, mu=0.5, n_steps=2000, g=G) -> list[CaseResult]:
    """3D-1: a sphere (radius 0.5) and a unit cube placed exactly on a fixed plane, at rest.

    References: nothing moves; each body's plane reaction is its weight ``m g``; the
    cube's four corner forces have their centre of pressure under the centroid (the
    forces at the four corners are one equation short of determined, a rigid body on
    four points: the diagonal mode ``(+, -, +, -)`` is left to the solver's history, so
    only the determinate resultants are compared).

    Tolerances: the solver cancels ``g h`` each step to ``SOLVER_FACTOR tol`` (plus a few
    eps of round-off), so a speed is at most ``s = (SOLVER_FACTOR tol + 4 eps) g h`` and
    a position drifts by at most ``n h s``; the reaction, an impulse, to ``SOLVER_FACTOR
    tol`` relative (the issue asks 1e-6); the centre of pressure to the same relative
    error times the half width; the cube's rotation: its angular velocity from an
    impulse error ``SOLVER_FACTOR tol m g h`` at lever ``0.5 sqrt 2`` is ``(SOLVER_FACTOR
    tol + 4 eps) m g h 0.71 / I``, and the angle turned ``n h`` times that, far below the
    issue's 1e-8, which is the tolerance of those rows.
    """
    scene = Scene3D(dt=h, gravity=(0.0, 0.0, -g), tol=tol, max_iter=100_000)
    scene.set_friction("body", "floor", mu)
    floor = scene.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material="floor")
    ball = scene.add_sphere(0.5, position=(0.0, 0.0, 0.5), material="body")
    box = scene.add_polyhedron(cube(1.0), position=(3.0, 0.0, 0.5), material="body")
    start = scene.positions
    q0 = scene.orientations[box]
    top_speed = np.zeros(3)
    top_turn = 0.0

    def watch(s):
        nonlocal top_turn
        top_speed[:] = np.maximum(top_speed, np.abs(np.hstack((s.velocities[box],
                                                              s.velocities[ball],
                                                              s.omegas[box]))).reshape(3, 3)
                                  .max(axis=1))
        top_turn = max(top_turn, 2.0 * math.acos(min(1.0, abs(float(s.orientations[box] @ q0)))))

    scene.steps_per_chunk = 100
    wall = _timed(scene, n_steps, watch)
    speed = (SOLVER_FACTOR * tol + 4 * EPS) * g * h
    drift = n_steps * h * speed
    params = {"h": h, "tol": tol, "mu": mu}
    rows = []
    for name, b in (("sphere", ball), ("cube", box)):
        moved = float(np.abs(scene.positions[b] - start[b]).max())
        rows.append(CaseResult(CASE_REST, f"{name}: max position drift", 0.0, moved,
                               drift, n_steps, wall, absolute=True, params=params,
                               note="n h (2 tol + 4 eps) g h"))
    cf = scene.contacts()
    for name, b in (("sphere", ball), ("cube", box)):
        mine = cf[(cf.body_i == floor) & (cf.body_j == b)]
        weight = scene.masses[b] * g
        rows.append(CaseResult(CASE_REST, f"{name}: plane reaction / weight", weight,
                               float(mine.fz.sum()), min(1e-6, SOLVER_FACTOR * tol + 1e-12),
                               n_steps, wall, params=params, note="2 tol (issue: 1e-6)"))
    corners = cf[(cf.body_i == floor) & (cf.body_j == box)]
    rows.append(CaseResult(CASE_REST, "cube: contact points", 4, len(corners), 0, n_steps,
                           wall, absolute=True, params=params))
    for axis, name in ((0, "x"), (1, "y")):
        centre = float((corners[["x", "y"][axis]] * corners.fz).sum() / corners.fz.sum())
        rows.append(CaseResult(CASE_REST, f"cube: centre of pressure {name} - centroid",
                               0.0, centre - scene.positions[box, axis],
                               0.5 * (SOLVER_FACTOR * tol + 1e-12) * 4, n_steps, wall,
                               absolute=True, params=params, note="4 corners x 2 tol x 0.5"))
    rows.append(CaseResult(CASE_REST, "cube: max omega norm", 0.0, float(top_speed[2]), 1e-8,
                           n_steps, wall, absolute=True, params=params, note="issue: 1e-8"))
    rows.append(CaseResult(CASE_REST, "cube: max angle turned", 0.0, top_turn, 1e-8, n_steps,
                           wall, absolute=True, params=params, note="issue: 1e-8"))
    return rows


def case_3d_1_rest() -> list[CaseResult]:
    """3D-1: a sphere and a cube at rest on a plane (no drift, weight, no rocking)."""
    return rest_on_plane()


# ------------------------------------------------------------------------- inclines


class Incline3D:
    """A fixed plane of slope ``angle`` (down-slope +x): with ``tilted=False`` the plane
    is z = 0 and gravity is rotated, ``g (sin a, 0, -cos a)``; with ``tilted=True`` the
    plane's normal is ``(-sin a, 0, cos a)`` under ``(0, 0, -g)``: the same physics, a
    rigid rotation of the scene, and the tilted form checks that nothing relies on
    axis-aligned normals. ``down``, ``normal``: the slope frame in the world."""

    def __init__(self, angle, tilted, h, tol, g=G):
        self.angle = angle
        if tilted:
            self.normal = np.array([-math.sin(angle), 0.0, math.cos(angle)])
            self.down = np.array([-math.cos(angle), 0.0, -math.sin(angle)])
            gravity = (0.0, 0.0, -g)
            self.q = axis_angle_quat([0.0, 1.0, 0.0], -angle)
        else:
            self.normal = np.array([0.0, 0.0, 1.0])
            self.down = np.array([1.0, 0.0, 0.0])
            gravity = (g * math.sin(angle), 0.0, -g * math.cos(angle))
            self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.scene = Scene3D(dt=h, gravity=gravity, tol=tol, max_iter=100_000)
        self.scene.add_plane((0.0, 0.0, 0.0), self.normal, material="floor")


def _accel_tolerance(tol, n_steps):
    """Relative error of a constant acceleration measured as ``v(n h) / (n h)``: the
    solver's ``SOLVER_FACTOR tol`` on the contact impulse and ``ROUNDING_OPS n eps`` of
    the velocity's round-off; the issue's 1 % is far looser."""
    return SOLVER_FACTOR * tol + ROUNDING_OPS * n_steps * EPS


def sphere_on_incline(angle=0.3, mu=0.5, tilted=False, h=1e-3, tol=1e-12, n_steps=1000,
                      radius=0.5, g=G) -> list[CaseResult]:
    """3D-2: a solid sphere from rest on an incline. Rolling without slip when ``mu >=
    (2/7) tan a``: ``a = (5/7) g sin a`` (``I = 2/5 m r^2``), angular acceleration ``a /
    r`` about the axis ``n x down``... the contact point at rest; otherwise sliding, ``a =
    g (sin a - mu cos a)`` and angular acceleration ``(5/2) mu g cos(a) / r``. One contact
    with constant forces: exact to :func:`_accel_tolerance`."""
    inc = Incline3D(angle, tilted, h, tol, g)
    scene = inc.scene
    scene.set_friction("body", "floor", mu)
    ball = scene.add_sphere(radius, position=radius * inc.normal, material="body")
    wall = _timed(scene, n_steps)
    t = n_steps * h
    rolls = mu >= 2.0 / 7.0 * math.tan(angle)
    acc = 5.0 / 7.0 * g * math.sin(angle) if rolls else g * (math.sin(angle)
                                                             - mu * math.cos(angle))
    alpha = acc / radius if rolls else 2.5 * mu * g * math.cos(angle) / radius
    axis = np.cross(inc.normal, inc.down)  # rolling down-slope turns about n x down
    bound = _accel_tolerance(tol, n_steps)
    params = {"h": h, "tol": tol, "mu": mu, "angle": angle, "tilted": tilted}
    regime = "rolling" if rolls else "sliding"
    rows = [CaseResult(CASE_ROLL, f"{regime}: acceleration down-slope", acc,
                       float(scene.velocities[ball] @ inc.down) / t, bound, n_steps, wall,
                       params=params, note="2 tol + 8 n eps (issue: 1 %)"),
            CaseResult(CASE_ROLL, f"{regime}: angular acceleration", alpha,
                       float(scene.omegas[ball] @ axis) / t, bound, n_steps, wall,
                       params=params, note="2 tol + 8 n eps")]
    if rolls:
        slip = scene.velocities[ball] - np.cross(scene.omegas[ball], radius * inc.normal)
        rows.append(CaseResult(CASE_ROLL, "rolling: contact point speed / centre speed", 0.0,
                               float(np.linalg.norm(slip) / np.linalg.norm(
                                   scene.velocities[ball])), bound, n_steps, wall,
                               absolute=True, params=params))
    return rows


def case_3d_2_sphere_on_incline() -> list[CaseResult]:
    """3D-2: a sphere rolls at (5/7) g sin a when mu >= (2/7) tan a, else slides."""
    rows = []
    for tilted in (False, True):
        rows += sphere_on_incline(mu=0.5, tilted=tilted)
        rows += sphere_on_incline(mu=0.05, tilted=tilted)
    return rows


def cube_on_incline(angle=0.3, mu=0.5, tilted=False, h=1e-3, tol=1e-12, n_steps=1000,
                    g=G) -> list[CaseResult]:
    """3D-3: a unit cube from rest flat on an incline: sticks when ``tan a <= mu`` (no
    creep: the drift bound of 3D-1, ``n h (SOLVER_FACTOR tol + 4 eps) g h``), else slides
    flat with ``a = g (sin a - mu cos a)`` (four sliding corners, constant forces: exact
    to :func:`_accel_tolerance`) and no rotation."""
    inc = Incline3D(angle, tilted, h, tol, g)
    scene = inc.scene
    scene.set_friction("body", "floor", mu)
    box = scene.add_polyhedron(cube(1.0), position=0.5 * inc.normal, orientation=inc.q,
                               material="body")
    start = scene.positions[box]
    wall = _timed(scene, n_steps)
    t = n_steps * h
    params = {"h": h, "tol": tol, "mu": mu, "angle": angle, "tilted": tilted}
    spin = float(np.abs(scene.omegas[box]).max())
    spin_bound = 8 * (SOLVER_FACTOR * tol + 4 * EPS) * g  # the rest's, times the lever
    if math.tan(angle) <= mu:
        drift = n_steps * h * (SOLVER_FACTOR * tol + 4 * EPS) * g * h
        return [CaseResult(CASE_BLOCK, "sticks: position drift", 0.0,
                           float(np.abs(scene.positions[box] - start).max()), drift, n_steps,
                           wall, absolute=True, params=params, note="n h (2 tol + 4 eps) g h"),
                CaseResult(CASE_BLOCK, "sticks: max omega norm", 0.0, spin, 1e-8, n_steps, wall,
                           absolute=True, params=params, note="issue: 1e-8")]
    acc = g * (math.sin(angle) - mu * math.cos(angle))
    return [CaseResult(CASE_BLOCK, "slides: acceleration down-slope", acc,
                       float(scene.velocities[box] @ inc.down) / t,
                       _accel_tolerance(tol, n_steps), n_steps, wall, params=params,
                       note="2 tol + 8 n eps (issue: 1 %)"),
            CaseResult(CASE_BLOCK, "slides: max omega norm", 0.0, spin, spin_bound, n_steps, wall,
                       absolute=True, params=params, note="solver error of the torque")]


def case_3d_3_cube_on_incline() -> list[CaseResult]:
    """3D-3: a cube sticks for tan a <= mu, else slides at g (sin a - mu cos a)."""
    rows = []
    for tilted in (False, True):
        rows += cube_on_incline(mu=0.5, tilted=tilted)
        rows += cube_on_incline(mu=0.2, tilted=tilted)
    return rows


# ------------------------------------------------------------------------- 3D-4


def newtons_cradle(gap=0.0, n_balls=5, speed=1.0, h=1e-3, tol=1e-12,
                   n_steps=400) -> list[CaseResult]:
    """3D-4: a row of ``n_balls`` equal spheres, restitution 1, frictionless, no gravity;
    the first moves at ``speed`` towards the others.

    With gaps (wider than a step's travel, so each impact is between two balls): each
    impact of equal masses with ``e = 1`` exchanges the velocities, so the last ball
    leaves at ``speed`` and the others rest. Exactly touching: every contact is active
    in the same step, and Newton's law for newly active contacts (``docs/engine.md``,
    "Which contacts are constrained"; the 2D engine's rule) asks ``u_n+ >= e speed`` at
    the struck contact and ``u_n+ >= 0`` at the others, with momentum conserved: the
    solution is the first ball at ``speed (2 / N - 1)`` and the others together at ``2
    speed / N`` (-0.6 and 0.4 for N = 5; it keeps the kinetic energy, ``(1 - 2/N)^2 +
    (N - 1) 4 / N^2 = 1``). Tolerance: the issue's 1e-6 on the velocities (the solver's
    2 tol, 2e-12, is below it).
    """
    scene = Scene3D(dt=h, tol=tol, max_iter=100_000)
    scene.set_restitution("ball", "ball", 1.0)
    balls = [scene.add_sphere(0.5, position=(k * (1.0 + gap), 0.0, 0.0), material="ball")
             for k in range(n_balls)]
    scene.set_velocity(balls[0], (speed, 0.0, 0.0))
    wall = _timed(scene, n_steps)
    v = scene.velocities[:, 0]
    if gap > 0.0:
        ref = np.zeros(n_balls)
        ref[-1] = speed
    else:
        ref = np.full(n_balls, 2.0 * speed / n_balls)
        ref[0] = speed * (2.0 / n_balls - 1.0)
    params = {"h": h, "tol": tol, "gap": gap}
    kind = "gaps" if gap > 0.0 else "touching"
    return [CaseResult(CASE_CRADLE, f"{kind}: ball {k} velocity", float(ref[k]), float(v[k]),
                       1e-6, n_steps, wall, absolute=True, params=params, note="issue: 1e-6")
            for k in range(n_balls)]


def case_3d_4_newtons_cradle() -> list[CaseResult]:
    """3D-4: Newton's cradle of 5 spheres, with small gaps and exactly touching."""
    return newtons_cradle(gap=0.01) + newtons_cradle(gap=0.0)


# ------------------------------------------------------------------------- 3D-5


def elastic_bounce(h=1e-3, tol=1e-12, h0=1.0, n_steps=3000, g=G) -> list[CaseResult]:
    """3D-5: a sphere and a cube (landing flat) dropped from ``h0`` onto a plane, ``e = 1``,
    frictionless: the energy is kept.

    At ``theta = 1/2`` the flight keeps ``z + v^2 / (2 g)`` exactly (``z_{n+1} = z_n + h
    v_n - g h^2 / 2``, ``v_{n+1} = v_n - g h``), and an ``e = 1`` impact caught at the
    step whose predicted gap closes reverses the velocity at that step (the 2D case 2's
    derivation with ``e = 1``: the change ``(1 - e^2) g_n - h |v| (1 - e) / 2`` is 0). So
    the energy is kept to the solver's ``SOLVER_FACTOR tol (1 + e) / e`` of the impact
    velocity per impact (relative) and round-off (``ROUNDING_OPS n eps``). The cube's
    four corners are one impact, symmetric, so it does not turn.
    """
    scene = Scene3D(dt=h, gravity=(0.0, 0.0, -g), tol=tol, max_iter=100_000)
    scene.set_restitution("body", "floor", 1.0)
    scene.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material="floor")
    ball = scene.add_sphere(0.5, position=(0.0, 0.0, 0.5 + h0), material="body")
    box = scene.add_polyhedron(cube(1.0), position=(3.0, 0.0, 0.5 + h0), material="body")

    def energy(b):
        z = scene.positions[b, 2] - 0.5
        return float(z + scene.velocities[b] @ scene.velocities[b] / (2.0 * g))

    wall = _timed(scene, n_steps)
    t = n_steps * h
    impacts = math.ceil(t / (2.0 * math.sqrt(2.0 * h0 / g)))
    bound = impacts * 2.0 * SOLVER_FACTOR * tol * 2.0 + ROUNDING_OPS * n_steps * EPS
    params = {"h": h, "tol": tol, "h0": h0}
    return [CaseResult(CASE_BOUNCE, f"{name}: energy height z + v^2 / 2g", h0, energy(b),
                       bound, n_steps, wall, params=params,
                       note="impacts x 2 tol x 2 + 8 n eps")
            for name, b in (("sphere", ball), ("cube", box))] + [
        CaseResult(CASE_BOUNCE, "cube: max omega norm", 0.0, float(np.abs(scene.omegas[box]).max()),
                   1e-8, n_steps, wall, absolute=True, params=params, note="issue's rest figure")]


def case_3d_5_elastic_bounce() -> list[CaseResult]:
    """3D-5: an elastic frictionless bounce keeps the energy."""
    return elastic_bounce()


# ------------------------------------------------------------------------- 3D-6


def tetrahedron_on_vertex(h=1e-3, tol=1e-8, mu=0.5, tilt=0.05, n_steps=3000,
                          g=G) -> list[CaseResult]:
    """3D-6: a regular tetrahedron (circumradius 0.6) released with a vertex down, tilted
    by ``tilt`` from the vertical, 0.01 above a plane, ``e = 0``: it topples and comes to
    rest on a face.

    References: at rest, the kinetic energy is 0 (to the solver error, ``(SOLVER_FACTOR
    tol g h)^2`` per unit mass: we allow 1e-12 of ``m g d``, far above); a face lies on
    the plane (three contacts, the face normal anti-parallel to the plane's within 1e-6)
    and the centroid at the inradius ``R / 3`` above it, less the landing penetration
    (at most ``p = theta h v``, ``v <= sqrt(2 g 2R)`` by energy). Without overlap
    recovery the corners keep their landing penetrations, which may differ by up to
    ``p``: the face is tilted by at most ``p / H`` (``H`` the face triangle's height,
    ``sqrt(3)/2`` of an edge), so its normal's dot with the plane's is within
    ``(p / H)^2 / 2`` of -1.
    """
    scene = Scene3D(dt=h, gravity=(0.0, 0.0, -g), tol=tol, max_iter=100_000)
    scene.set_friction("body", "floor", mu)
    scene.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material="floor")
    r = 0.6
    q = axis_angle_quat([1.0, 0.0, 0.0], math.pi + tilt)  # the top vertex down, tilted
    tet = scene.add_polyhedron(tetrahedron(r), position=(0.0, 0.0, r + 0.01), orientation=q,
                               material="body")
    wall = _timed(scene, n_steps)
    mass = scene.masses[tet]
    rot = quat_to_matrix(scene.principal_orientations[tet])
    normals = scene.shape(tet).normals @ rot.T
    down = float(normals[:, 2].min())
    params = {"h": h, "tol": tol, "mu": mu, "tilt": tilt}
    pen = 0.5 * h * math.sqrt(2.0 * g * 2.0 * r)
    height = 0.5 * math.sqrt(3.0) * r * math.sqrt(8.0 / 3.0)  # edge = R sqrt(8/3)
    return [
        CaseResult(CASE_TETRA, "kinetic energy / (m g d) at the end", 0.0,
                   scene.kinetic_energy() / (mass * g * 2 * r), 1e-12, n_steps, wall,
                   absolute=True, params=params),
        CaseResult(CASE_TETRA, "resting face normal . plane normal", -1.0, down,
                   0.5 * (pen / height) ** 2, n_steps, wall, absolute=True, params=params,
                   note="(theta h v / H)^2 / 2"),
        CaseResult(CASE_TETRA, "active contacts", 3, int(scene.step_stats.active.iloc[-1]), 0,
                   n_steps, wall, absolute=True, params=params),
        CaseResult(CASE_TETRA, "centroid height (inradius R/3)", r / 3.0,
                   float(scene.positions[tet, 2]), pen, n_steps, wall, absolute=True,
                   params=params, note="theta h sqrt(2 g 2R)"),
    ]


def case_3d_6_tetrahedron() -> list[CaseResult]:
    """3D-6: a tetrahedron dropped on a vertex comes to rest on a face."""
    return tetrahedron_on_vertex()


# ------------------------------------------------------------------------- 3D-7


def tower(n=10, h=1e-3, tol=1e-10, mu=0.5, n_steps=1000, g=G) -> list[CaseResult]:
    """3D-7: ``n`` unit cubes stacked exactly on a plane, friction ``mu``: the tower stands.

    References: nothing moves or turns; the interface ``k`` from the top carries ``k m
    g`` (statics). Tolerances: the Gauss-Seidel of a stack converges slowly (the 2D case
    5: about ``0.93 n^2`` sweeps a decade), so the error left when the relative change
    falls below ``tol`` is not ``2 tol``; the 2D catalogue bounds it by the contraction
    per sweep, ``rho / (1 - rho)`` times the last change with ``1 - rho`` about ``2.5 /
    (0.93 n^2)``: ``0.4 n^2 tol`` relative on the impulses (4e-9 here). Drift: ``n_steps h``
    times that of ``g h`` per step; rotation: the issue's 1e-8 (the corner impulses'
    diagonal mode, indeterminate, turns no cube).
    """
    scene = Scene3D(dt=h, gravity=(0.0, 0.0, -g), tol=tol, max_iter=1_000_000)
    scene.set_friction("cube", "cube", mu)
    scene.set_friction("cube", "floor", mu)
    floor = scene.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material="floor")
    cubes = [scene.add_polyhedron(cube(1.0), position=(0.0, 0.0, 0.5 + k), material="cube")
             for k in range(n)]
    start = scene.positions
    wall = _timed(scene, n_steps)
    err = 0.4 * n * n * tol
    params = {"h": h, "tol": tol, "mu": mu, "n": n}
    cf = scene.contacts()
    rows = [CaseResult(CASE_TOWER, "max position drift", 0.0,
                       float(np.abs(scene.positions - start).max()),
                       n_steps * h * (err + 4 * EPS) * g * h, n_steps, wall, absolute=True,
                       params=params, note="n h (0.4 n^2 tol) g h"),
            CaseResult(CASE_TOWER, "max omega component", 0.0,
                       float(np.abs(scene.omegas).max()), 1e-8, n_steps, wall, absolute=True,
                       params=params, note="issue: 1e-8")]
    below = [floor] + cubes[:-1]
    mass = scene.masses[cubes[0]]
    worst = 0.0
    for k, (a, b) in enumerate(zip(below, cubes, strict=True)):
        load = float(cf[(cf.body_i == a) & (cf.body_j == b)].fz.sum())
        worst = max(worst, abs(load / ((n - k) * mass * g) - 1.0))
    rows.append(CaseResult(CASE_TOWER, "worst interface load / (k m g) - 1", 0.0, worst, err,
                           n_steps, wall, absolute=True, params=params,
                           note="0.4 n^2 tol"))
    return rows


def case_3d_7_tower() -> list[CaseResult]:
    """3D-7: a tower of ten cubes stands."""
    return tower()


# ------------------------------------------------------------------------- 3D-8


def cube_on_edge(offset=1e-3, h=1e-3, tol=1e-10, mu=0.8, n_steps=3000,
                 g=G) -> list[CaseResult]:
    """3D-8: a unit cube balanced on an edge (along y) on a plane, turned ``pi/4 +
    offset`` about y, so that its centroid is ``offset / sqrt 2`` beside the edge:
    it falls to that side and comes to rest on a face.

    Reference: with ``mu = 0.8`` the edge does not slip (the pivot's friction need stays
    below it), so the cube turns about the edge and rests with its centroid half a side
    from the edge's first position, on the side of the offset; tolerance: the landing's
    penetration and slip, O(theta h v) with ``v <= sqrt(2 g (0.71 - 0.5))`` (the
    centroid's drop), times 2 for the two contacts' rebound, plus the solver.
    """
    scene = Scene3D(dt=h, gravity=(0.0, 0.0, -g), tol=tol, max_iter=100_000)
    scene.set_friction("cube", "floor", mu)
    scene.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material="floor")
    angle = 0.25 * math.pi + offset
    q = axis_angle_quat([0.0, 1.0, 0.0], angle)
    zc = 0.5 * (math.cos(angle) + math.sin(angle))  # the lowest edge on the plane
    body = scene.add_polyhedron(cube(1.0), position=(0.0, 0.0, zc), orientation=q,
                                material="cube")
    world = cube(1.0) @ quat_to_matrix(q).T + [0.0, 0.0, zc]
    edge_x = float(world[np.isclose(world[:, 2], world[:, 2].min(), atol=1e-12), 0].mean())
    wall = _timed(scene, n_steps)
    side = math.copysign(1.0, offset)
    ref = edge_x + 0.5 * side
    v = math.sqrt(2.0 * g * (math.sqrt(0.5) - 0.5))
    rot = quat_to_matrix(scene.orientations[body])
    params = {"h": h, "tol": tol, "mu": mu, "offset": offset}
    return [CaseResult(CASE_EDGE, "final centroid x (edge x + side / 2)", ref,
                       float(scene.positions[body, 0]), 2.0 * h * v, n_steps, wall,
                       absolute=True, params=params, note="2 theta h v x 2"),
            CaseResult(CASE_EDGE, "a face down: largest face-axis z", 1.0,
                       float(np.abs(rot[2]).max()), 2.0 * h * v, n_steps, wall, absolute=True,
                       params=params),
            CaseResult(CASE_EDGE, "kinetic energy at the end", 0.0, scene.kinetic_energy(),
                       1e-20, n_steps, wall, absolute=True, params=params)]


def case_3d_8_cube_on_edge() -> list[CaseResult]:
    """3D-8: a cube balanced on an edge falls to the side its offset gives."""
    return cube_on_edge(offset=1e-3) + cube_on_edge(offset=-1e-3)


# ------------------------------------------------------------------------- 3D-9


SPHERE_JITTER = 0.9


def pile_scene(n=2000, seed=0, h=2e-3, tol=1e-4, max_iter=500, mu=0.3, g=1.0, pitch=1.1,
               spheres=False):
    """``n`` random convex polyhedra (8-20 vertices, bounding radius 0.5) or spheres
    (radius 0.5) on a grid of ``pitch`` in a square box of five planes, released from rest
    under ``g``. Returns the scene. Spheres start off the grid's columns by up to
    :data:`SPHERE_JITTER` of the gap across (seeded): on the grid itself they would land
    in stacked columns, one contact a sphere, and no heap would form."""
    rng = np.random.default_rng(seed)
    side = max(int(math.ceil(math.sqrt(n / 10.0))), 2)
    width = side * pitch + 0.4
    scene = Scene3D(dt=h, gravity=(0.0, 0.0, -g), tol=tol, max_iter=max_iter, seed=seed)
    scene.set_friction("grain", "grain", mu)
    scene.set_friction("grain", "wall", mu)
    for point, normal in (((0, 0, 0), (0, 0, 1)), ((-width / 2, 0, 0), (1, 0, 0)),
                          ((width / 2, 0, 0), (-1, 0, 0)), ((0, -width / 2, 0), (0, 1, 0)),
                          ((0, width / 2, 0), (0, -1, 0))):
        scene.add_plane(point, normal, material="wall")
    for k in range(n):
        ix, iy, iz = k % side, (k // side) % side, k // (side * side)
        pos = (-width / 2 + 0.2 + pitch * (ix + 0.5), -width / 2 + 0.2 + pitch * (iy + 0.5),
               0.6 + pitch * iz)
        if spheres:
            shift = SPHERE_JITTER * (pitch - 1.0) * rng.uniform(-0.5, 0.5, 2)
            scene.add_sphere(0.5, position=(pos[0] + shift[0], pos[1] + shift[1], pos[2]),
                             material="grain")
        else:
            scene.add_polyhedron(random_convex(int(rng.integers(8, 21)), rng, 0.5),
                                 position=pos, material="grain")
    return scene


def settling_pile(n=2000, h=2e-3, tol=1e-4, max_iter=500, n_steps=6000,
                  seed=0) -> list[CaseResult]:
    """3D-9: ``n`` random convex polyhedra settle in a box (g = 1, h = 2e-3).

    Reference: Moreau-Jean without overlap recovery never lets an overlap grow once the
    contact has a row: a row within the alert distance is closed at ``u_n >= -g /
    (theta h)``, i.e. it lands at contact. An overlap comes only from the solver's
    error on the row's velocity, ``SOLVER_FACTOR tol`` of the impulse's velocity change
    per step (the largest closing speed ``v``, over ``theta h``), or from a pair that
    jumps from beyond the alert distance into overlap in one step (``theta h v >
    alert``, impossible at these speeds). Tolerance on the deepest overlap: ``theta h v
    (1 + SOLVER_FACTOR tol) `` summed over the landing steps, bounded by ``h v_max``
    with ``v_max = sqrt(2 g z_max)`` (no body outruns a free fall from the top); the
    kinetic energy at the end below 1e-3 of its peak (settled).
    """
    scene = pile_scene(n=n, seed=seed, h=h, tol=tol, max_iter=max_iter)
    z_max = float(scene.positions[:, 2].max())
    peak = 0.0
    deepest = 0.0

    def watch(s):
        nonlocal peak, deepest
        peak = max(peak, s.kinetic_energy())
        cf = s.contacts()
        if len(cf):
            deepest = max(deepest, float(-cf.gap.min()))

    scene.steps_per_chunk = 100
    wall = _timed(scene, n_steps, watch)
    v_max = math.sqrt(2.0 * 1.0 * z_max)
    params = {"h": h, "tol": tol, "n": n}
    return [CaseResult(CASE_PILE, "deepest overlap seen", 0.0, deepest, h * v_max, n_steps,
                       wall, absolute=True, params=params, note="h sqrt(2 g z_max)"),
            CaseResult(CASE_PILE, "kinetic energy at the end / peak", 0.0,
                       scene.kinetic_energy() / peak, 1e-3, n_steps, wall, absolute=True,
                       params=params),
            CaseResult(CASE_PILE, "grains below the floor", 0,
                       int((scene.positions[5:, 2] < 0.0).sum()), 0, n_steps, wall,
                       absolute=True, params=params)]
