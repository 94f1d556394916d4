"""Scene.track_reactions / mean_reaction: the mean force on a body over an interval.

Reference: the mean of the per-step reactions, summed in the same order by one step at
a time in Python; the compiled sum adds the same float64 values in the same order, so
the two agree exactly. Statics gives a second check: a square at rest on a fixed
floor under gravity g loads the floor with m g on average (to the solver's tolerance).
"""

from __future__ import annotations

import numpy as np
import pytest

from cdem import Scene

SQUARE = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])


def _scene():
    s = Scene(dt=1e-2, gravity=(0.0, -1.0), tol=1e-10, max_iter=1000)
    floor = s.add_polygon(SQUARE * [10.0, 1.0], position=(0.0, -0.5), material="wall",
                          driven=True)
    block = s.add_polygon(SQUARE, position=(0.0, 0.5 + 0.01), density=1.0)
    return s, floor, block


def test_mean_reaction_is_the_mean_of_the_steps_reactions():
    a, floor, block = _scene()
    b, _, _ = _scene()
    a.track_reactions([floor, block])
    total = np.zeros(3)
    for _ in range(60):  # the block falls 0.01, lands and rests
        b.step(1)
        total += b.reaction(floor)
    a.step(60)
    assert np.array_equal(a.mean_reaction(floor), total / 60)
    a.reset_mean_reactions()
    a.step(40)
    b_total = np.zeros(3)
    for _ in range(40):
        b.step(1)
        b_total += b.reaction(floor)
    assert np.array_equal(a.mean_reaction(floor), b_total / 40)
    # At rest, the floor carries the block's weight m g = 1 (solver tolerance 1e-10).
    assert a.mean_reaction(floor)[1] == pytest.approx(-1.0, abs=1e-8)
    assert a.mean_reaction(block)[1] == pytest.approx(1.0, abs=1e-8)


def test_mean_reaction_without_steps_is_the_last_reaction_and_untracked_is_refused():
    s, floor, block = _scene()
    s.step(30)
    s.track_reactions([floor])
    assert np.array_equal(s.mean_reaction(floor), s.reaction(floor))
    with pytest.raises(ValueError, match="not tracked"):
        s.mean_reaction(block)
