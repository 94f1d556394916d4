"""Physics tests of the 3D cohesion cases (``validation/cases_cohesion3d.py``: the
references and tolerances are derived in each case function's docstring)."""

from __future__ import annotations

import pytest

from validation import cases_cohesion3d as cc


def assert_rows(rows):
    assert rows
    for row in rows:
        assert row.passed, row


@pytest.mark.parametrize("mode", cc.MODES)
@pytest.mark.parametrize("pair", list(cc.PAIRS))
def test_pair_stiffness_axial_shear_twist_bending(mode, pair):
    """3 kn, 3 kt, 3 kt R^2, (3/2) kn R^2 to 1e-5 (acceptance 1 %)."""
    assert_rows(cc.pair_stiffness(mode, pair))


@pytest.mark.parametrize("mode", cc.MODES)
@pytest.mark.parametrize("kind", ["tension", "shear"])
def test_breakage_at_the_predicted_step_for_good(mode, kind):
    """At the exact step the threshold predicts (a pass one step early or late fails),
    all three, in the predicted mode, and none back after the motion is reversed."""
    assert_rows(cc.breakage(mode, kind))


@pytest.mark.parametrize("mode", cc.MODES)
@pytest.mark.parametrize("loading", ["axial", "shear"])
def test_fcc_lattice_moduli(mode, loading):
    """C11, C12, E, nu along a cube axis, C44 to 1e-4 (acceptance 1 %)."""
    assert_rows(cc.fcc_lattice(mode, loading))


@pytest.mark.parametrize("damping", ["explicit", "implicit"])
def test_predicted_critical_step_brackets_the_observed_one(damping):
    """Stable at 0.8 of Scene3D.critical_dt, unstable at 1.25 (explicit and implicit)."""
    assert_rows(cc.stability(damping))
