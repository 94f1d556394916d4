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
