"""Physics tests of the 3D validation cases (``validation/cases_3d.py``: the references
and tolerances are derived in each case function's docstring). Each "iff" is checked
from both sides where the case has one. The 2000-grain pile is ``slow``."""

from __future__ import annotations

import math

import pytest

from validation import cases_3d as c3


def assert_rows(rows):
    assert rows
    for row in rows:
        assert row.passed, row


def test_sphere_and_cube_rest_on_a_plane():
    """No drift, each reaction the weight, the cube's centre of pressure under its
    centroid, no rocking (|omega| and the angle turned below 1e-8)."""
    assert_rows(c3.case_3d_1_rest())


@pytest.mark.parametrize("tilted", [False, True])
def test_sphere_rolls_iff_mu_above_two_sevenths_tan(tilted):
    """1 % on either side of mu = (2/7) tan a: rolling at (5/7) g sin a above, sliding
    at g (sin a - mu cos a) below; exact to round-off and the solver."""
    a = 0.3
    threshold = 2.0 / 7.0 * math.tan(a)
    assert_rows(c3.sphere_on_incline(angle=a, mu=1.01 * threshold, tilted=tilted))
    assert_rows(c3.sphere_on_incline(angle=a, mu=0.99 * threshold, tilted=tilted))
    assert_rows(c3.sphere_on_incline(angle=a, mu=0.5, tilted=tilted))


@pytest.mark.parametrize("tilted", [False, True])
def test_cube_sticks_iff_tan_below_mu(tilted):
    """1 % on either side of tan a = mu: no creep below, g (sin a - mu cos a) above."""
    a = 0.3
    assert_rows(c3.cube_on_incline(angle=a, mu=1.01 * math.tan(a), tilted=tilted))
    sliding = c3.cube_on_incline(angle=a, mu=0.99 * math.tan(a), tilted=tilted)
    assert_rows(sliding)
    assert sliding[0].quantity.startswith("slides") and sliding[0].measured > 0.0


def test_newtons_cradle_with_gaps_and_touching():
    """Gaps: the last ball leaves at the first's speed, the others rest; touching: the
    simultaneous-impact answer (-0.6, 0.4, 0.4, 0.4, 0.4)."""
    assert_rows(c3.case_3d_4_newtons_cradle())


def test_elastic_bounce_keeps_the_energy():
    assert_rows(c3.case_3d_5_elastic_bounce())


def test_tetrahedron_dropped_on_a_vertex_comes_to_rest_on_a_face():
    assert_rows(c3.case_3d_6_tetrahedron())


def test_tower_of_ten_cubes_stands():
    assert_rows(c3.case_3d_7_tower())


def test_cube_on_an_edge_falls_to_the_side_of_its_offset():
    assert_rows(c3.case_3d_8_cube_on_edge())


@pytest.mark.slow
def test_pile_of_500_polyhedra_settles():
    """500 random convex polyhedra settle, the deepest overlap within h sqrt(2 g z_max)
    (about 5 min on one thread). Before three narrow-phase fixes (2026-12-24: the
    incident face, the clipped deepest vertex, the patch reduction) it reached 0.039 d
    against 0.0081."""
    assert_rows(c3.settling_pile(n=500))


@pytest.mark.slow
def test_pile_of_2000_polyhedra_settles():
    """2000 random convex polyhedra (8-20 vertices) settle in a box, the deepest overlap
    within h sqrt(2 g z_max). 22 min on two threads (2026-12-24, after the Newton
    sliding solve and before that day's narrow-phase fixes; about an hour before):
    `.ci/run` leaves it out, run it by hand with `python -m pytest -m slow -k
    pile_of_2000`."""
    assert_rows(c3.settling_pile())
