"""Physics tests of validation cases 1-4 and 8 (one body or one pair, known answers).

The scenes, references and tolerances live in :mod:`validation.cases_single`;
each case function's docstring derives its reference (Moreau-Jean update, Newton's
impact law, Coulomb friction, rigid-body statics and rolling) and the tolerance
(round-off, solver tolerance, or an O(h) bound). These tests assert every row,
and check the qualitative claims directly: each "iff" from both sides, the
absence of jitter at rest, the observed order of the first-order cases. A
tolerance here is never loosened to make a test pass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from validation import cases_single as cs


def assert_rows(rows):
    assert rows
    for row in rows:
        assert row.passed, row


# ------------------------------------------------------------------- case 1


def test_free_flight_is_exact_to_roundoff():
    """Moreau-Jean at theta = 1/2 is the exact Taylor step of the parabola; the
    bound is N eps times the magnitudes (one rounding per update)."""
    assert_rows(cs.case_1_free_flight())


def test_free_flight_bound_detects_a_first_order_scheme():
    """theta = 0.6 leaves (theta - 1/2) h g t of position error: far outside the
    round-off bound, so the case above can fail."""
    rows = cs.case_1_free_flight(theta=0.6, n_steps=200)
    failed = [r.quantity for r in rows if not r.passed]
    assert any("position" in q for q in failed), failed


# ------------------------------------------------------------------- case 2


BOUNCES = [(0.5, 4, 0.5 ** 0.5), (0.8, 4, 0.5 ** 0.5), (0.5, 5, 0.6)]
IMPACT_ROWS = ("rebound", "apex")


@pytest.mark.parametrize("e, n_sides, circumradius", BOUNCES)
def test_bouncing_polygon_impacts(e, n_sides, circumradius):
    """Newton's law at the impact step (ratio within 2 tol (1 + e) / e) and apex
    heights e^(2k) h0 within the O(h) impact-phase bound B_k, for a square and a
    pentagon landing flat (the shape does not enter a flat frictionless landing)."""
    rows = cs.bouncing_polygon(e=e, n_sides=n_sides, circumradius=circumradius)
    assert_rows([r for r in rows if r.quantity.startswith(IMPACT_ROWS)])


@pytest.mark.parametrize("e, n_sides, circumradius",
                         BOUNCES)
def test_bouncing_polygon_comes_to_rest(e, n_sides, circumradius):
    """Time to rest sqrt(2 h0 / g)(1 + e)/(1 - e) within h (N_b / e + (2 + e)/(e (1 - e))),
    then speed within the solver error of cancelling g h, and no drift."""
    rows = cs.bouncing_polygon(e=e, n_sides=n_sides, circumradius=circumradius)
    assert_rows([r for r in rows if not r.quantity.startswith(IMPACT_ROWS)])


def test_bounce_apex_bound_detects_a_wrong_restitution(monkeypatch):
    """The O(h) apex bound is tight enough to see a 2 % error in e."""
    real = cs.Scene.set_restitution

    def off(self, a, b, e):
        real(self, a, b, 1.02 * e)

    monkeypatch.setattr(cs.Scene, "set_restitution", off)
    rows = cs.bouncing_polygon(e=0.5, n_bounces=2)
    assert not all(r.passed for r in rows if r.quantity.startswith("apex"))


@pytest.mark.parametrize("e", [0.5, 0.8])
def test_bounce_comes_to_rest_without_jitter(e):
    """From the latest time the rest-time bound allows, the square keeps its two
    contacts every step, and its speed is the solver's error of cancelling g h
    (Moreau-Jean with an inelastic persistent contact: no chatter)."""
    h, tol = 1e-3, 1e-10
    scene, body = cs.bouncing_scene(e=e, h=h, tol=tol)
    t_ref, bound, _ = cs.rest_time_reference(e, 1.0, h)
    scene.step(int(math.ceil((t_ref + bound) / h)))
    rec = cs.StepRecord(scene, 3000)
    active = rec.stats[cs.STAT_ACTIVE].to_numpy()
    assert np.all(active == 2), np.unique(active)
    speed_bound = (cs.SOLVER_FACTOR * tol + 4 * cs.EPS) * cs.G * h
    assert np.abs(rec.vel[:, body]).max() <= speed_bound
    assert np.abs(rec.omega[:, body]).max() * 0.5 ** 0.5 <= speed_bound
    assert np.ptp(rec.pos[:, body, 1]) <= 3000 * h * speed_bound


# ------------------------------------------------------------------- case 3


@pytest.mark.parametrize("tilted", [False, True])
def test_block_sticks(tilted):
    """tan a <= mu and tan a <= b/H: no creep over 10^4 steps (round-off and
    2 tol of g h per step), corner forces (m g/2)(cos a -+ (H/b) sin a),
    friction sum m g sin a, each corner in its cone."""
    assert_rows(cs.block_sticks(tilted=tilted))


@pytest.mark.parametrize("tilted", [False, True])
def test_block_slides(tilted):
    """tan a > mu: acc = g (sin a - mu cos a) to solver tolerance and round-off
    (constant forces: Moreau-Jean is exact); corners (m g cos a / 2)(1 -+ mu H/b)."""
    assert_rows(cs.block_slides(tilted=tilted))


def test_block_tips():
    """tan a > b/H: rotation about the down-slope corner as the rigid pivot ODE."""
    assert_rows(cs.block_tips())


def test_block_sticks_iff_tan_below_mu():
    """Coulomb threshold from both sides, 1 % away from tan a = mu: below, the
    no-creep rows hold; above, they fail and the sliding rows hold instead
    (acceleration g cos a (tan a - mu), tiny but exact)."""
    mu = 0.5
    below = math.atan(0.99 * mu)
    above = math.atan(1.01 * mu)
    assert_rows(cs.block_sticks(angle=below, mu=mu))
    stuck_above = cs.block_sticks(angle=above, mu=mu, n_steps=2000)
    assert not stuck_above[0].passed, stuck_above[0]
    assert_rows(cs.block_slides(angle=above, mu=mu))


def test_block_tips_iff_tan_above_b_over_h():
    """Tipping threshold tan a = b / H for a 1 x 3 block with mu = 1, 2 degrees
    on either side: below it stays (with a positive up-slope corner force),
    above it rotates as the rigid pivot and the sticking rows fail."""
    b, H, mu = 1.0, 3.0, 1.0
    threshold = math.atan(b / H)
    below, above = threshold - math.radians(2.0), threshold + math.radians(2.0)
    assert_rows(cs.block_sticks(angle=below, mu=mu, b=b, H=H, n_steps=2000))
    assert_rows(cs.block_tips(angle=above, mu=mu, b=b, H=H, duration=1.0))
    tipping = cs.block_sticks(angle=above, mu=mu, b=b, H=H, n_steps=1000)
    assert not tipping[1].passed, tipping[1]  # the rotation row


# ------------------------------------------------------------------- case 4


@pytest.mark.parametrize("tilted", [False, True])
def test_disc_rolls(tilted):
    """mu >= tan(a)/3: acc = (2/3) g sin a, alpha = -acc / r, no slip, friction
    m g sin a / 3; one contact solved exactly, constant forces: round-off."""
    assert_rows(cs.disc_rolls(tilted=tilted))


def test_disc_slides():
    """mu < tan(a)/3: acc = g (sin a - mu cos a), alpha = -2 mu g cos(a) / r."""
    assert_rows(cs.disc_slides())


def test_disc_rolls_iff_mu_above_tan_over_three():
    """1 % on either side of mu = tan(a)/3: rolling rows hold above, sliding
    rows below (where the slip speed grows as g (sin a - 3 mu cos a) t)."""
    a = math.radians(30.0)
    threshold = math.tan(a) / 3.0
    assert_rows(cs.disc_rolls(angle=a, mu=1.01 * threshold))
    sliding = cs.disc_slides(angle=a, mu=0.99 * threshold)
    assert_rows(sliding)
    assert sliding[-1].measured > 0.0


def test_polygon_rolls_at_the_rimless_wheel_limit_cycle():
    """A 12-gon rolls at the rimless-wheel fixed point (w-, c, period by
    quadrature) within O(h) bounds; it does not accelerate like a disc."""
    assert_rows(cs.polygon_rolls())


def test_polygon_on_a_face_follows_coulomb():
    """12-gon on a face: at rest for tan a <= mu (and a < pi/N), sliding flat
    for tan a > mu with mu < tan(pi/N); same statics as the block."""
    assert_rows(cs.polygon_sticks(n_steps=2000))
    assert_rows(cs.polygon_slides())


# ------------------------------------------------------------------- case 8


def test_overlap_recovery():
    """25 % overlap: without recovery nothing moves and the overlap never grows;
    with recovery the pair separates at v_rec with kinetic energy
    (1/2) m_eff v_rec^2 (squares) or below 2 m_eff v_rec^2 / cos^2 d (pentagons)."""
    assert_rows(cs.case_8_overlap_recovery())


# ------------------------------------------------------------ convergence


def test_convergence_rows():
    """Every row of the h and tol sweeps within its bound; the tipping block,
    the smooth first-order case, shows p = 1 (0.9-1.1: the next term is O(h^2)
    relative to the O(h) one, a few % at these h); the tol sweeps fall at least
    in proportion to tol (p >= 0.5 per decade pair, measured 0.7-1.4)."""
    rows = cs.convergence_rows()
    assert_rows(rows)
    tips = [r for r in rows if r.quantity.startswith("tipping")]
    for p in cs.observed_orders([r.params["h"] for r in tips], [r.error for r in tips]):
        assert 0.9 <= p <= 1.1, p
    for prefix in ("rebound", "block: down-slope corner"):
        swept = [r for r in rows if r.quantity.startswith(prefix)]
        orders = cs.observed_orders([r.params["tol"] for r in swept], [r.error for r in swept])
        assert all(p >= 0.5 for p in orders), orders
