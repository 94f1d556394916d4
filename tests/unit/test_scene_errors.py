"""Bad input to the Scene API raises ValueError naming the argument."""

import math

import numpy as np
import pytest

from cdem import Scene
from cdem.geometry import box, regular_polygon

SQUARE = box(1.0, 1.0)


@pytest.mark.parametrize("kwargs, name", [
    ({"dt": 0.0}, "dt"), ({"dt": -1e-3}, "dt"), ({"dt": math.nan}, "dt"),
    ({"theta": 0.4}, "theta"), ({"theta": 1.1}, "theta"), ({"tol": 0.0}, "tol"),
    ({"max_iter": 0}, "max_iter"), ({"gravity": (0.0, math.inf)}, "gravity"),
    ({"gravity": (1.0, 2.0, 3.0)}, "gravity"), ({"recovery_rate": 2.0}, "recovery_rate"),
    ({"alert_distance": -1.0}, "alert_distance"),
])
def test_bad_scene_parameters_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        Scene(**kwargs)


@pytest.mark.parametrize("vertices, message", [
    (SQUARE[::-1], "counter-clockwise"),
    (np.array([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]]), "convex"),
    (np.array([[0, 0], [1, 0], [2, 0]]), "degenerate"),
    (np.array([[0, 0], [1, 0], [1, 0], [0, 1]]), "degenerate"),
    (np.array([[0, 0], [1, 0]]), "shape"),
    (np.array([[0, 0], [1, 0], [0, math.nan]]), "finite"),
    (np.array([[0, 0], [1, 0], [1, 0.5], [1, 1], [0, 1]]), "convex"),  # collinear vertex
])
def test_bad_polygons_are_refused(vertices, message):
    scene = Scene()
    with pytest.raises(ValueError, match=rf"^vertices:.*{message}"):
        scene.add_polygon(vertices)


def test_bad_body_state_and_properties():
    scene = Scene()
    with pytest.raises(ValueError, match=r"^radius: must be > 0"):
        scene.add_disc(0.0)
    with pytest.raises(ValueError, match=r"^radius: must be > 0"):
        scene.add_disc(-1.0)
    with pytest.raises(ValueError, match=r"^density: must be > 0"):
        scene.add_disc(1.0, density=0.0)
    with pytest.raises(ValueError, match=r"^position: must be finite"):
        scene.add_disc(1.0, position=(math.nan, 0.0))
    with pytest.raises(ValueError, match=r"^velocity: must be finite"):
        scene.add_polygon(SQUARE, velocity=(math.inf, 0.0))
    with pytest.raises(ValueError, match=r"^omega: must be finite"):
        scene.add_polygon(SQUARE, omega=math.nan)
    with pytest.raises(ValueError, match=r"^angle: must be finite"):
        scene.add_polygon(SQUARE, angle=math.inf)
    b = scene.add_disc(1.0)
    with pytest.raises(ValueError, match=r"^force: must be finite"):
        scene.apply_force(b, (math.nan, 0.0))
    with pytest.raises(ValueError, match=r"^body: no body with index 7"):
        scene.set_velocity(7, (0.0, 0.0))
    assert scene.n_bodies == 1  # nothing half-added


def test_bad_materials():
    scene = Scene()
    with pytest.raises(ValueError, match=r"^mu: friction must be >= 0 \(got -0.1\)"):
        scene.set_friction("a", "b", -0.1)
    with pytest.raises(ValueError, match=r"^e: restitution must be in \[0, 1\] \(got 1.5\)"):
        scene.set_restitution("a", "b", 1.5)
    with pytest.raises(ValueError, match=r"^e: restitution must be in \[0, 1\]"):
        scene.set_restitution("a", "b", -0.5)
    scene.set_friction("grain", "wall", 0.5)
    assert scene.friction("wall", "grain") == 0.5
    with pytest.raises(ValueError, match=r"^material: unknown material 'sand'"):
        scene.friction("grain", "sand")
    with pytest.raises(ValueError, match=r"^material: expected a non-empty name"):
        scene.add_disc(1.0, material="")


def test_polygon_mass_properties_match_closed_forms():
    """Rectangle: m = rho a b, I = m (a^2 + b^2) / 12; regular n-gon area
    (n / 2) R^2 sin(2 pi / n); a polygon given off-centre keeps its place."""
    scene = Scene()
    rect = scene.add_polygon(box(2.0, 0.5), density=3.0)
    m = 3.0 * 2.0 * 0.5
    assert scene.masses[rect] == pytest.approx(m, rel=1e-14)
    assert scene.inertias[rect] == pytest.approx(m * (4.0 + 0.25) / 12.0, rel=1e-14)
    pent = scene.add_polygon(regular_polygon(5, 1.0), density=1.0)
    assert scene.masses[pent] == pytest.approx(2.5 * math.sin(2 * math.pi / 5), rel=1e-14)
    shifted = scene.add_polygon(SQUARE + [2.0, 1.0], position=(1.0, 0.0), angle=math.pi / 2)
    assert scene.positions[shifted] == pytest.approx([0.0, 2.0], abs=1e-14)
    disc = scene.add_disc(0.5, density=2.0)
    md = 2.0 * math.pi * 0.25
    assert scene.inertias[disc] == pytest.approx(0.5 * md * 0.25, rel=1e-14)
