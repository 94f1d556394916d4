"""Gaps between grains (cdem.prep.gaps) against exact geometry.

References: two unit squares side by side at a gap g (edge to edge, distance g);
corner to corner along the diagonal (distance g, Pythagoras); overlapping by g (the
separating-axis depth -g). Tolerances are round-off (1e-12 d).
"""

import math

import numpy as np
import pytest

from cdem.geometry import box
from cdem.prep.gaps import close_pairs, gap_counts


def _squares(offset, angle=0.0):
    shapes = [box(1.0, 1.0), box(1.0, 1.0)]
    return shapes, np.array([[0.0, 0.0], offset]), np.array([0.0, angle])


@pytest.mark.parametrize("g", [1e-5, 5e-4, 3e-3])
def test_edge_to_edge_gap(g):
    pairs, gaps = close_pairs(*_squares((1.0 + g, 0.3)))
    assert pairs.tolist() == [[0, 1]]
    assert gaps[0] == pytest.approx(g, abs=1e-12)


def test_corner_to_corner_gap_is_euclidean():
    g = 4e-3
    d = 1.0 + g / math.sqrt(2.0)  # corners (0.5, 0.5) and (0.5 + g/sqrt2, ...) apart by g
    _, gaps = close_pairs(*_squares((d, d)))
    assert gaps[0] == pytest.approx(g, abs=1e-12)


def test_overlap_is_negative_depth():
    _, gaps = close_pairs(*_squares((1.0 - 2e-3, 0.1)))
    assert gaps[0] == pytest.approx(-2e-3, abs=1e-12)


def test_counts_by_threshold():
    shapes = [box(1.0, 1.0)] * 4
    positions = np.array([[0.0, 0.0], [1.00005, 0.0], [2.0006, 0.0], [3.0056, 0.0]])
    counts = gap_counts(shapes, positions, np.zeros(4))
    # gaps 5e-5, 5.5e-4, 5e-3 between neighbours; the rest are farther than 1e-2.
    assert counts == {1e-4: 1, 1e-3: 2, 1e-2: 3}
