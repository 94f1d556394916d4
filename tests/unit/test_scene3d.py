"""Scene3D: bad input raises one-line ValueErrors naming the argument; a driven body
keeps its prescribed motion and records its reactions; bonds are part 2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdem import Scene3D
from cdem.geometry3d import cube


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


def test_bonds_are_part_two():
    s = Scene3D()
    with pytest.raises(NotImplementedError, match="part 2"):
        s.bond(0, 1)
    with pytest.raises(NotImplementedError, match="part 2"):
        s.critical_dt()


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
