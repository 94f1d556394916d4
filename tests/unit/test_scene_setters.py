"""One source of truth (issue 25): after a step the scene's state is the engine's arrays
alone, and every setter called between two steps takes effect in the next one.

Each case steps a small scene, calls the setter, steps once more, and checks the step
against what the law gives for the new value (``q_{n+1} = q_n + h ((1 - theta) v_n +
theta v_{n+1})``; with nothing touching a free body, ``v_{n+1} = v_n + h F / m``).
"""

import numpy as np
import pytest

from cdem import CohesionParams, ContactParams, Scene
from cdem.geometry import box

H = 0.01


def _free_disc(**scene_options):
    scene = Scene(dt=H, **scene_options)
    b = scene.add_disc(0.5, position=(0.0, 0.0))
    scene.add_disc(0.5, position=(10.0, 0.0))  # far away: the scene has a second body
    scene.step(2)
    return scene, b


def test_after_a_step_the_scene_holds_no_per_body_state_beside_the_engine():
    scene = Scene(dt=H)
    for k in range(5):
        scene.add_disc(0.5, position=(1.05 * k, 0.0))
    scene.bond(0, 1, CohesionParams(sigma_r=1.0))
    scene.apply_force(2, (1.0, 0.0))
    scene.step(1)
    engine = scene.engine
    shared = {id(x) for x in (engine.fparams, engine.iparams, engine.mu, engine.e)}
    for name, value in vars(scene).items():
        assert not isinstance(value, list), name
        if isinstance(value, np.ndarray) and id(value) not in shared:
            assert value.shape[:1] != (scene.n_bodies,), name  # no per-body array
    assert vars(scene)["_staged"] is None  # the staging went into the engine


def test_velocity_set_between_steps_moves_the_body_in_the_next_step():
    scene, b = _free_disc()
    x0 = scene.positions[b].copy()
    scene.set_velocity(b, (1.0, -2.0), omega=3.0)
    scene.step(1)
    np.testing.assert_allclose(scene.positions[b], x0 + H * np.array([1.0, -2.0]), atol=1e-15)
    assert scene.omegas[b] == 3.0


def test_velocities_set_at_once_between_steps_take_effect():
    scene, b = _free_disc()
    x0 = scene.positions.copy()
    scene.set_velocities(np.array([[1.0, 0.0], [0.0, 1.0]]))
    scene.step(1)
    np.testing.assert_allclose(scene.positions - x0, H * np.array([[1.0, 0.0], [0.0, 1.0]]),
                               atol=1e-15)


def test_force_applied_between_steps_accelerates_the_body_in_the_next_step():
    scene, b = _free_disc()
    m = scene.masses[b]
    scene.apply_force(b, (2.0, 0.0), torque=0.5)
    scene.step(1)
    np.testing.assert_allclose(scene.velocities[b], (H * 2.0 / m, 0.0), rtol=1e-14)
    assert scene.omegas[b] == pytest.approx(H * 0.5 / scene.inertias[b], rel=1e-14)


def test_gravity_set_between_steps_acts_in_the_next_step():
    scene, b = _free_disc()
    scene.set_gravity((0.0, -3.0))
    scene.step(1)
    assert scene.velocities[b, 1] == pytest.approx(-3.0 * H, rel=1e-14)


def _sliding_block(mu):
    """A unit square sliding at speed 1 on a fixed floor under gravity 10."""
    scene = Scene(dt=H, gravity=(0.0, -10.0))
    scene.set_contact("grain", "wall", ContactParams(mu=mu))
    block = scene.add_polygon(box(1.0, 1.0), position=(0.0, 0.5), velocity=(1.0, 0.0),
                              material="grain")
    scene.add_polygon(box(20.0, 1.0), position=(0.0, -0.5), material="wall", driven=True)
    scene.step(3)
    return scene, block


def test_friction_set_between_steps_brakes_the_next_step():
    scene, block = _sliding_block(0.0)
    assert scene.velocities[block, 0] == pytest.approx(1.0, abs=1e-9)  # frictionless
    scene.set_friction("grain", "wall", 0.5)
    scene.step(1)
    # sliding: the floor's impulse is mu m g h along the slip, so v drops by mu g h
    assert scene.velocities[block, 0] == pytest.approx(1.0 - 0.5 * 10.0 * H, rel=1e-6)
    assert scene.friction("grain", "wall") == 0.5


def test_a_new_material_between_steps_keeps_the_run_going():
    scene, block = _sliding_block(0.5)
    scene.set_friction("grain", "ice", 0.0)  # a third material: the tables grow
    v = scene.velocities[block, 0]
    scene.step(1)
    assert scene.velocities[block, 0] == pytest.approx(v - 0.5 * 10.0 * H, rel=1e-6)
    assert scene.friction("grain", "ice") == 0.0


def test_freeze_between_steps_stops_the_body_for_the_next_step():
    scene, b = _free_disc(gravity=(0.0, -1.0))
    x0 = scene.positions[b].copy()
    scene.freeze([b])
    scene.step(3)
    np.testing.assert_array_equal(scene.positions[b], x0)
    assert scene.driven[b].all() and not scene.driven[1].any()
    assert scene.velocities[1, 1] < 0.0  # the other one still falls


def _pulled_pair(bonded):
    """Two discs 1.05 apart moving away from each other at 1e-3 each."""
    scene = Scene(dt=H, bond_damping="explicit")
    a = scene.add_disc(0.5, position=(0.0, 0.0), velocity=(-1e-3, 0.0))
    b = scene.add_disc(0.5, position=(1.05, 0.0), velocity=(1e-3, 0.0))
    if bonded:
        scene.bond(a, b, CohesionParams(sigma_r=1.0, damping_ratio=0.0))
    scene.step(2)
    return scene, a, b


def test_a_bond_added_between_steps_pulls_in_the_next_step():
    scene, a, b = _pulled_pair(bonded=False)
    v = scene.velocities[b, 0]
    assert v == 1e-3  # nothing acts yet
    new = scene.bond(a, b, CohesionParams(sigma_r=1.0, damping_ratio=0.0))
    assert list(new) == [0, 1] and scene.n_interactions == 2
    scene.step(1)
    assert scene.velocities[b, 0] < v and scene.velocities[a, 0] > -v  # pulled together
    assert scene.bonds()["fn"].gt(0).all()  # in tension


def test_a_bond_removed_between_steps_no_longer_pulls_in_the_next_step():
    scene, a, b = _pulled_pair(bonded=True)
    assert scene.bonds()["fn"].gt(0).all()
    v = scene.velocities.copy()
    assert scene.unbond([a, b]) == 2 and scene.n_interactions == 0
    scene.step(1)
    np.testing.assert_array_equal(scene.velocities, v)  # free flight: nothing acts


def test_a_body_added_between_steps_takes_part_in_the_next_step():
    scene, b = _free_disc(gravity=(0.0, -1.0))
    c = scene.add_disc(0.5, position=(3.0, 0.0), velocity=(0.5, 0.0))
    v = scene.velocities[b].copy()
    n = scene.n_steps
    scene.step(1)
    assert scene.n_steps == n + 1 and scene.n_bodies == 3
    assert scene.velocities[c, 0] == 0.5 and scene.velocities[c, 1] == pytest.approx(-H)
    assert scene.velocities[b, 1] == pytest.approx(v[1] - H)


def test_solver_settings_set_between_steps_are_the_engines():
    scene, _ = _free_disc()
    scene.set_recovery(0.3, rate=0.5)
    scene.set_watch_distance(1e-3)
    fp = scene.engine.fparams
    from cdem.engine import layout as L

    assert (fp[L.P_REC_SPEED], fp[L.P_REC_RATE], fp[L.P_WATCH]) == (0.3, 0.5, 1e-3)
    assert (scene.recovery_speed, scene.recovery_rate, scene.watch_distance) == (0.3, 0.5, 1e-3)
    scene.set_watch_distance(None)
    assert fp[L.P_WATCH] == 0.0 and scene.watch_distance is None
