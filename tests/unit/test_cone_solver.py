"""The 3D local solve (``laws.contact3d.local_cone_solve``) against the slow reference
of ``tests/reference/cone.py`` on random Delassus blocks of real contacts (a point on two
bodies of random masses, inertias and lever arms), random free velocities and friction:
the engine's impulse is one of the reference's solutions, and solves the law (natural-map
residual at round-off)."""

from __future__ import annotations

import numpy as np
import pytest

from cdem.engine.laws.contact3d import (
    _slide_newton,
    local_cone_solve,
    slide_fixed_point,
    tangents,
)
from cdem.engine.layout import IWNN3, MU3, N_CONTACT3_FIELDS, W3, WI3
from tests.reference import cone

# Relative agreement: the reference's roots are refined to 1e-15 in angle, the engine's
# Newton step and its fixed point to 1e-14 in direction; W's conditioning multiplies that
# by at most ~1e3.
RTOL = 1e-9


def _random_block(rng):
    """W = H^T M^-1 H for a contact frame and two bodies with random inertia."""
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    t1x, t1y, t1z, t2x, t2y, t2z = tangents(*n)
    frame = np.array([n, [t1x, t1y, t1z], [t2x, t2y, t2z]])
    w = np.zeros((3, 3))
    for _ in range(2):
        m = rng.uniform(0.2, 5.0)
        a = rng.normal(size=(3, 3))
        inertia = a @ a.T + 0.1 * np.eye(3)
        r = rng.normal(size=3)
        c = np.cross(r, frame)  # rows: r x e_a
        w += np.eye(3) / m + c @ np.linalg.solve(inertia, c.T)
    return w


def _row(w, mu):
    cf = np.zeros((1, N_CONTACT3_FIELDS))
    for k, (a, b) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
        cf[0, W3 + k] = w[a, b]
        cf[0, WI3 + k] = np.linalg.inv(w)[a, b]
    cf[0, IWNN3] = 1.0 / w[0, 0]
    cf[0, MU3] = mu
    return cf


@pytest.mark.parametrize("seed", range(3))
def test_local_solve_matches_the_reference(seed):
    rng = np.random.default_rng(seed)
    regimes = {"separated": 0, "stick": 0, "slide": 0}
    for _ in range(60):
        w = _random_block(rng)
        mu = float(rng.choice([0.0, 0.1, 0.5, 1.0, 2.0]))
        q = rng.normal(size=3) * np.array([1.0, rng.uniform(0, 3), rng.uniform(0, 3)])
        r = np.array(local_cone_solve(_row(w, mu), 0, *q))
        refs = cone.solutions(q, w, mu)
        assert refs, (q, w, mu)
        scale = max(np.linalg.norm(refs[0]), 1e-300)
        assert min(np.linalg.norm(r - s) for s in refs) <= RTOL * scale, (r, refs)
        assert cone.natural_map_residual(r, q, w, mu) <= RTOL * max(scale, 1.0)
        if q[0] >= 0:
            regimes["separated"] += 1
        elif mu > 0 and np.hypot(r[1], r[2]) < mu * r[0] * (1 - 1e-12):
            regimes["stick"] += 1
        else:
            regimes["slide"] += 1
    assert all(v > 0 for v in regimes.values()), regimes


def test_sliding_sphere_on_a_plane_is_exact():
    """An isotropic tangential block (a sphere's contact) slides opposite to its slip:
    r_t = -mu r_n q_t / |q_t| exactly."""
    w = np.diag([2.0, 7.0, 7.0])
    q = np.array([-1.0, 3.0, 4.0])
    r = np.array(local_cone_solve(_row(w, 0.3), 0, *q))
    np.testing.assert_allclose(r, [0.5, -0.3 * 0.5 * 0.6, -0.3 * 0.5 * 0.8], rtol=1e-14)


@pytest.mark.parametrize("seed", range(3))
def test_newton_and_the_fixed_point_give_the_same_sliding_solution(seed):
    """The two sliding solvers of ``slide_direction`` (Newton first, the fixed point and
    scan where it fails) each land on one of the reference's solutions from the sticking
    trial's direction; Newton must succeed on most rows, or the fast path is dead code."""
    rng = np.random.default_rng(100 + seed)
    tried = newton_ok = 0
    while tried < 40:
        w = _random_block(rng)
        mu = float(rng.choice([0.1, 0.5, 1.0, 2.0]))
        q = rng.normal(size=3) * np.array([1.0, rng.uniform(0, 3), rng.uniform(0, 3)])
        stick = -np.linalg.solve(w, q)
        if q[0] >= 0 or (stick[0] > 0 and np.hypot(stick[1], stick[2]) <= mu * stick[0]):
            continue  # separated or sticking: no sliding solve
        tried += 1
        rt = np.hypot(stick[1], stick[2])
        d = (stick[1] / rt, stick[2] / rt)
        args = (q[0], q[1], q[2], w[0, 0], w[0, 1], w[0, 2], w[1, 1], w[1, 2], w[2, 2], mu)
        refs = cone.solutions(q, w, mu)
        scale = np.linalg.norm(refs[0])
        for solver in (_slide_newton, slide_fixed_point):
            rn, d1, d2, ok = solver(*args, *d)
            if solver is _slide_newton and not ok:
                continue
            assert ok, (solver, q, w, mu)
            r = np.array([rn, mu * rn * d1, mu * rn * d2])
            assert min(np.linalg.norm(r - s) for s in refs) <= RTOL * scale, (solver, r, refs)
            newton_ok += solver is _slide_newton
    assert newton_ok >= 30, newton_ok
