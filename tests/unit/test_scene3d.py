"""Scene3D: bad input raises one-line ValueErrors naming the argument; a driven body
keeps its prescribed motion and records its reactions; bonds are part 2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdem import Scene3D
from cdem.geometry3d import cube, tetrahedron


@pytest.mark.parametrize("call, message", [
    (lambda s: s.add_polyhedron(np.zeros((3, 3))), "^vertices: .*k >= 4"),
    (lambda s: s.add_polyhedron([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]),
     "^vertices: degenerate"),
    (lambda s: s.add_polyhedron(cube(), position=(0, np.nan, 0)), "^position: must be finite"),
    (lambda s: s.add_polyhedron(cube(), density=0.0), "^density: must be > 0"),
    (lambda s: s.add_sphere(0.5, density=-1.0), "^density: must be > 0"),
    (lambda s: s.add_sphere(-0.5), "^radius: must be > 0"),
    (lambda s: s.add_sphere(0.5, velocity=(0, 0, math.inf)), "^velocity: must be finite"),
    (lambda s: s.add_plane((0, 0, 0), (0, 0, 0)), "^normal: must be a nonzero vector"),
    (lambda s: s.add_polyhedron(cube(), orientation=(0, 0, 0, 0)), "^orientation: must be a unit"),
    (lambda s: s.add_polyhedron(cube(), orientation=(2, 0, 0, 0)), "^orientation: must be a unit"),
    (lambda s: s.add_sphere(0.5, driven=(True, False)), "^driven: expected a bool"),
    (lambda s: s.set_friction("a", "b", -0.1), "^mu: friction must be >= 0"),
    (lambda s: s.set_restitution("a", "b", 1.5), "^e: restitution must be in"),
])
def test_bad_input_is_refused_with_the_argument_named(call, message):
    with pytest.raises(ValueError, match=message) as err:
        call(Scene3D())
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("kw, message", [({"dt": 0.0}, "^dt: must be > 0"),
                                         ({"gravity": (0.0, -1.0)}, "^gravity: expected 3"),
                                         ({"theta": 0.2}, "^theta: must be in")])
def test_bad_scene_parameters_are_refused(kw, message):
    with pytest.raises(ValueError, match=message):
        Scene3D(**kw)


def test_a_nearly_unit_quaternion_is_normalised():
    s = Scene3D()
    b = s.add_polyhedron(cube(), orientation=(1.0 + 1e-9, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(s.orientations[b], [1.0, 0.0, 0.0, 0.0], atol=1e-15)


def test_bad_bond_input_is_refused_with_one_line():
    s = Scene3D()
    with pytest.raises(ValueError, match="no body with index 0"):
        s.bond(0, 1)
    a = s.add_sphere(0.5)
    b = s.add_sphere(0.5, position=(2.0, 0.0, 0.0))
    p = s.add_plane(point=(0.0, 0.0, -1.0))
    assert s.critical_dt() == math.inf                 # no bonds: no limit
    with pytest.raises(ValueError, match="bonded to itself"):
        s.bond(a, a)
    with pytest.raises(ValueError, match="is a plane"):
        s.bond(a, p)
    with pytest.raises(ValueError, match="n_pts: a 3D bond has 3"):
        s.bond(a, b, n_pts=1)
    with pytest.raises(ValueError, match="section: must be > 0"):
        s.bond(a, b, section=-1.0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'Young'"):
        s.bond(a, b, Young=1.0)
    with pytest.raises(ValueError, match="sigma_r"):
        s.bond(a, b, sigma_r=-1.0)
    s.bond(a, b)
    with pytest.raises(ValueError, match="bonded already"):
        s.bond(b, a)
    assert len(s.bond(b, a, replace=True)) == 3 and s.n_interactions == 3
    with pytest.raises(ValueError, match="bond_damping: must be one of auto, explicit, implicit"):
        Scene3D(bond_damping="semi")
    with pytest.raises(ValueError, match="bond_displacement: must be one of"):
        Scene3D(bond_displacement="corotational")
    with pytest.raises(ValueError, match="damping: must be explicit, implicit or none"):
        s.critical_dt("semi")


@pytest.mark.parametrize("mode", ["objective", "paper"])
def test_a_free_bonded_pair_conserves_momentum_and_angular_momentum(mode):
    """Two free polyhedra bonded and thrown with spins (no dashpots, no gravity): the bond
    forces sum to zero, so the momentum is conserved to rounding over 2000 steps (the bond
    works in stretch, shear, twist and bending meanwhile). In the objective form the torques
    sum to zero about any point too (the ``-(1/2) d x F`` terms), so the angular momentum
    about the origin (``sum m x v + I(q) w``) is conserved to rounding; the paper's form
    has a couple ``d x F`` whenever ``F`` is not along ``d`` (its tangential part), as in
    2D (docs/validation.md, the energy test): its angular momentum drifts, by > 1 %."""
    from cdem.geometry3d import quat_to_matrix

    s = Scene3D(dt=2e-3, bond_displacement=mode)
    a = s.add_polyhedron(cube(1.0), position=(0.0, 0.0, 0.0), velocity=(0.01, 0.0, -0.02),
                         omega=(0.05, -0.03, 0.02))
    b = s.add_polyhedron(tetrahedron(1.4), position=(1.3, 0.9, 0.4),
                         velocity=(-0.02, 0.01, 0.0), omega=(0.0, 0.04, -0.05))
    s.bond(a, b, E=1.0, nu=0.25, sigma_r=10.0, damping_ratio=0.0)
    assert s.dt < 0.5 * s.critical_dt("none")

    def totals():
        e = s.engine.bodies
        p = np.zeros(3)
        ang = np.zeros(3)
        for k in (a, b):
            m = s.masses[k]
            p += m * e.vel[k, 0:3]
            rot = quat_to_matrix(e.quat[k])
            inertia = rot @ np.diag(e.inertia[k]) @ rot.T
            ang += m * np.cross(e.pos[k], e.vel[k, 0:3]) + inertia @ e.vel[k, 3:6]
        return p, ang

    p0, l0 = totals()
    s.step(2000)
    p1, l1 = totals()
    bonds = s.bonds()
    assert bonds.alive.all() and (bonds.delta_t > 1e-4).all()   # sheared, not idle
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-13)
    if mode == "objective":
        np.testing.assert_allclose(l1, l0, rtol=0, atol=1e-12)
    else:
        assert np.linalg.norm(l1 - l0) > 0.01 * np.linalg.norm(l0)


def test_a_driven_platen_keeps_its_motion_and_records_the_reaction():
    """A driven box moving up at constant speed under a sphere that rests on it (g = 1):
    the box's velocity is untouched, and its reaction is the sphere's weight (plus the
    force that lifts it at constant speed: none), the sphere keeping the platen's speed."""
    s = Scene3D(dt=1e-3, gravity=(0.0, 0.0, -1.0), tol=1e-12)
    platen = s.add_polyhedron(cube(2.0), position=(0, 0, -1.0), driven=True)
    ball = s.add_sphere(0.5, position=(0, 0, 0.5))
    s.set_velocity(platen, (0.0, 0.0, 0.1))
    s.set_velocity(ball, (0.0, 0.0, 0.1))
    s.step(500)
    np.testing.assert_array_equal(s.velocities[platen], [0.0, 0.0, 0.1])
    assert s.positions[platen, 2] == pytest.approx(-1.0 + 0.05, abs=1e-12)
    weight = s.masses[ball] * 1.0
    assert s.reaction(platen)[2] == pytest.approx(-weight, rel=1e-9)
    assert s.velocities[ball, 2] == pytest.approx(0.1, abs=1e-9)


def test_auto_damping_takes_explicit_within_its_limit_and_implicit_beyond():
    from validation.cases_cohesion3d import bonded_cluster

    limit = bonded_cluster(1.0, "auto").critical_dt("explicit")
    below = bonded_cluster(0.5 * limit, "auto")
    assert below.bond_damping_used is None          # chosen at the first step
    below.step(1)
    assert below.bond_damping_used == "explicit"
    above = bonded_cluster(4.0 * limit, "auto")
    above.step(10)
    assert above.bond_damping_used == "implicit"
    assert above.critical_dt() == above.critical_dt("implicit") > 4.0 * limit


def _random_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _box(a, b, c):
    return cube(1.0) * np.array([a, b, c])


@pytest.mark.parametrize("mode", ["objective", "paper"])
def test_bonds_taken_at_any_orientation_are_unstrained(mode):
    """Two elongated boxes (distinct principal inertias) at random orientations: bonded,
    the points coincide with their bonding positions, so the first step's forces are
    rounding (1e-12 of a unit displacement's); a missing transpose of the principal frame
    in the offsets or the bonding quaternions would give forces of order kn R."""
    rng = np.random.default_rng(7)
    s = Scene3D(dt=1e-3, bond_displacement=mode)
    a = s.add_polyhedron(_box(1.0, 0.5, 0.3), orientation=_random_quat(rng), driven=True)
    b = s.add_polyhedron(_box(0.8, 0.6, 0.2), position=(1.1, 0.4, -0.3),
                         orientation=_random_quat(rng), driven=True)
    s.bond(a, b, E=1.0, sigma_r=10.0)
    s.step(1)
    table = s.bonds()
    assert np.abs(table[["fx", "fy", "fz"]].to_numpy()).max() < 1e-12
    assert table.delta_n.abs().max() < 1e-12 and table.delta_t.max() < 1e-12


def test_objective_bonds_do_not_resist_a_rigid_rotation_of_the_pair():
    """The pair above turned rigidly by 1e-3 rad about its midpoint (both driven for one
    step at the rigid motion's velocities, which turns the centres to first order only):
    the objective form's forces are those of the second-order error of that motion, ``kn
    theta^2 l0``, against the paper form's ``kt theta l0`` (it sees the turn as shear): a
    ratio of about ``theta kn / kt`` = 2.5e-3; below 1e-2. A wrong frame would give forces
    of the paper form's order."""
    rng = np.random.default_rng(8)
    forces = {}
    for mode in ("objective", "paper"):
        s = Scene3D(dt=1.0, bond_displacement=mode)
        qa, qb = _random_quat(rng), _random_quat(rng)
        a = s.add_polyhedron(_box(1.0, 0.5, 0.3), orientation=qa, driven=True)
        b = s.add_polyhedron(_box(0.8, 0.6, 0.2), position=(1.1, 0.4, -0.3), orientation=qb,
                             driven=True)
        s.bond(a, b, E=1.0, sigma_r=10.0)
        mid = 0.5 * (s.positions[a] + s.positions[b])
        w = 1e-3 * np.array([0.3, -0.8, 0.5]) / np.linalg.norm([0.3, -0.8, 0.5])
        for k in (a, b):
            s.set_velocity(k, np.cross(w, s.positions[k] - mid), omega=w)
        s.step(1)
        for k in (a, b):
            s.set_velocity(k, (0.0, 0.0, 0.0))
        s.step(1)
        forces[mode] = np.abs(s.bonds()[["fx", "fy", "fz"]].to_numpy()).max()
    assert forces["paper"] > 1e-5
    assert forces["objective"] < 1e-2 * forces["paper"]


def test_critical_dt_of_an_anisotropic_pair_matches_the_world_frame_eigenproblem():
    """``Scene3D.critical_dt("none")`` (principal-frame rotations, diagonal inertia) against
    the generalised eigenproblem ``K u = w^2 M u`` with the world inertia tensors (dense,
    scipy.linalg.eigh): the same ``2 / w_max`` to 1e-9."""
    import scipy.linalg

    from cdem.engine.laws.cohesion import interaction_tangents3
    from cdem.geometry3d import quat_to_matrix
    from cdem.stability import _assemble3

    rng = np.random.default_rng(9)
    s = Scene3D(dt=1e-3)
    a = s.add_polyhedron(_box(1.0, 0.3, 0.1), orientation=_random_quat(rng))
    b = s.add_polyhedron(_box(0.7, 0.5, 0.2), position=(1.0, 0.3, 0.2),
                         orientation=_random_quat(rng))
    s.bond(a, b, E=1.0, sigma_r=10.0)
    e = s.engine
    k = _assemble3(interaction_tangents3(e.bodies.pos, e.bodies.quat, e.bonds.bb, e.bonds.bf,
                                         True, False), e.bonds.bb, 2).toarray()
    k = 0.5 * (k + k.T)
    m = np.zeros((12, 12))
    for body in (a, b):
        rot = quat_to_matrix(e.bodies.quat[body])
        m[6 * body:6 * body + 3, 6 * body:6 * body + 3] = np.eye(3) / e.bodies.invm[body]
        m[6 * body + 3:6 * body + 6, 6 * body + 3:6 * body + 6] = (
            rot @ np.diag(e.bodies.inertia[body]) @ rot.T)
    w2 = scipy.linalg.eigh(k, m, eigvals_only=True)[-1]
    assert s.critical_dt("none") == pytest.approx(2.0 / np.sqrt(w2), rel=1e-9)


def test_one_implicit_step_of_an_anisotropic_body_is_the_backward_euler_formula():
    """A spinning elongated box bonded to a driven sphere, implicit own-body damping: one
    step's angular velocity is ``(I(q_m) + h D) ^-1 (I(q_n) w_n + h D w_n + h tau)`` and its
    velocity ``v_n + h F / (m + h D_t)`` (docs/model.md sections 5.7, 11.1), with ``tau``,
    ``F`` the step's cohesive torque and force and ``D`` the body's own dashpots; to
    1e-12 relative."""
    from cdem.geometry3d import quat_to_matrix

    rng = np.random.default_rng(10)
    h = 0.05
    s = Scene3D(dt=h, bond_damping="implicit")
    box = s.add_polyhedron(_box(1.0, 0.4, 0.2), orientation=_random_quat(rng),
                           velocity=(0.01, -0.02, 0.005), omega=(0.3, -0.2, 0.4))
    ball = s.add_sphere(0.4, position=(1.2, 0.2, 0.1), driven=True)
    s.bond(box, ball, E=1.0, sigma_r=10.0, damping_ratio=1.0)
    e = s.engine
    q_n = e.bodies.quat[box].copy()
    v_n = e.bodies.vel[box].copy()
    s.step(1)
    e = s.engine
    inertia = e.bodies.inertia[box]
    r_n, r_m = quat_to_matrix(q_n), quat_to_matrix(e.quat_m[box])
    d_t, d_r = e.bonds.damp[box]
    assert d_t > 0 and d_r > 0
    force, torque = e.bonds.fcoh[box, 0:3], e.bonds.fcoh[box, 3:6]
    lhs = r_m @ np.diag(inertia) @ r_m.T + h * d_r * np.eye(3)
    rhs = r_n @ np.diag(inertia) @ r_n.T @ v_n[3:6] + h * d_r * v_n[3:6] + h * torque
    np.testing.assert_allclose(s.omegas[box], np.linalg.solve(lhs, rhs), rtol=1e-12)
    mass = s.masses[box]
    np.testing.assert_allclose(s.velocities[box], v_n[0:3] + h * force / (mass + h * d_t),
                               rtol=1e-12)


def test_breakage_steps_count_on_after_the_scene_is_rebuilt():
    """Adding a body rebuilds the engine; the breakage step is still the scene's."""
    s = Scene3D(dt=1e-3)
    a = s.add_sphere(0.5, driven=True)
    b = s.add_sphere(0.5, position=(2.0, 0.0, 0.0), driven=True)
    s.bond(a, b, E=1.0, sigma_r=1e-3)            # breaks at Delta_n = 2e-3
    s.set_velocity(b, (0.1, 0.0, 0.0))           # 1e-4 a step
    s.step(5)
    s.add_sphere(0.5, position=(0.0, 5.0, 0.0))
    s.step(20)
    got = s.breakages()
    assert s.n_steps == 25 and len(got) == 3
    assert (got.step == 20).all()   # the pass of step s sees 1e-4 (s + 1/2): > 2e-3 at s = 20
