"""The compiled engine against the slow NumPy reference (tests/reference/naive.py)."""

import numpy as np

from cdem import Scene
from cdem.geometry import box
from tests.reference import naive


def test_frictionless_disc_pile_matches_naive_reference():
    """12 discs dropped on a floor, frictionless, 800 steps.

    Reference: the naive step (all pairs, projected Gauss-Seidel to 1e-13).
    Both solve the same frictionless problem each step; its velocities are
    unique, so the two agree to the solver tolerance: 1e-10 relative to the
    largest speed over the run, accumulated over 800 steps (round-off and the
    engine's 1e-12 tolerance), i.e. a bound of about 1e-8 in position.
    """
    rng = np.random.default_rng(11)
    n = 12
    radius = rng.uniform(0.3, 0.6, n)
    pos = np.column_stack((rng.uniform(-2.0, 2.0, n), 0.7 + 0.8 * np.arange(n)))
    vel = rng.normal(0.0, 0.5, (n, 2))
    h, theta, g, alert = 2e-3, 0.5, (0.0, -9.81), 0.05
    scene = Scene(dt=h, gravity=g, theta=theta, tol=1e-12, max_iter=100_000,
                  alert_distance=alert)
    scene.add_polygon(box(40.0, 1.0), position=(0.0, -0.5), material="wall", driven=True)
    for k in range(n):
        scene.add_disc(radius[k], position=pos[k], velocity=vel[k], density=1.0)
    mass = np.pi * radius**2
    ref_pos, ref_vel = pos.copy(), vel.copy()
    for _ in range(800):
        ref_pos, ref_vel = naive.step(ref_pos, ref_vel, radius, mass, 0.0, h, theta, g, alert)
    scene.step(800)
    assert scene.step_stats["active"].max() >= 6  # several contacts were active
    np.testing.assert_allclose(scene.positions[1:], ref_pos, rtol=0, atol=1e-8)
    np.testing.assert_allclose(scene.velocities[1:], ref_vel, rtol=0, atol=1e-6)
