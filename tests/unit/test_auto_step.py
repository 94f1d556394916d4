"""``solver.dt: auto`` (cdem.stability.auto_step): the step is the smallest of the
accuracy, stability and loading limits, each from its stated rule."""

from __future__ import annotations

import math

import pytest

from cdem.spec import SpecError, load_spec
from cdem.stability import auto_step

# A made-up calibration: error 0.2 % up to dt = springs_dt, 0.6 % at 2x, 2 % at 4x.
ROWS = ((0.25, 0.002), (0.5, 0.001), (1.0, 0.002), (2.0, 0.006), (4.0, 0.02))


def test_the_accuracy_limit_is_the_largest_step_within_the_margin():
    # budget 1 %: AUTO_MARGIN (0.75) of it is 0.75 %, met up to ratio 2 (0.6 %)
    got = auto_step(0.01, springs_dt=0.2, damped_dt=10.0, platen_speed=1e-5,
                    break_displacement=5e-3, calibration=ROWS)
    assert got["limit"] == "accuracy" and got["accuracy_ratio"] == 2.0
    assert got["dt"] == pytest.approx(0.4) and got["tol"] == pytest.approx(1.666e-4)
    # 0.5 %: 0.375 % allowed, ratio 1 (the errors up to it: 0.2 %, 0.1 %, 0.2 %)
    got = auto_step(0.005, 0.2, 10.0, 1e-5, 5e-3, calibration=ROWS)
    assert got["dt"] == pytest.approx(0.2) and got["tol"] == pytest.approx(0.5 * 1.666e-4)


def test_a_step_after_a_larger_error_is_not_taken():
    rows = ((0.5, 0.001), (1.0, 0.009), (2.0, 0.001))  # 2.0 is lucky: not taken
    got = auto_step(0.01, 0.2, 10.0, 1e-5, 5e-3, calibration=rows)
    assert got["accuracy_ratio"] == 0.5


def test_stability_and_loading_limits():
    got = auto_step(0.01, 0.2, damped_dt=0.3, platen_speed=1e-5, break_displacement=5e-3,
                    calibration=ROWS)
    assert got["limit"] == "stability" and got["dt"] == pytest.approx(0.15)
    # a fast platen: budget x break displacement / speed = 0.01 x 5e-3 / 1e-3 = 0.05
    got = auto_step(0.01, 0.2, 10.0, platen_speed=1e-3, break_displacement=5e-3,
                    calibration=ROWS)
    assert got["limit"] == "loading" and got["dt"] == pytest.approx(0.05)
    got = auto_step(0.01, 0.2, 10.0, 0.0, math.inf, calibration=ROWS)
    assert got["rate_dt"] == math.inf and got["limit"] == "accuracy"


def test_a_budget_below_the_calibration_is_refused():
    with pytest.raises(ValueError, match=r"^solver.error_budget: 0.001 is below"):
        auto_step(0.001, 0.2, 10.0, 1e-5, 5e-3, calibration=ROWS)


def test_the_spec_takes_auto_and_a_budget(tmp_path):
    spec = load_spec(None, ["solver.dt=auto", "solver.error_budget=0.02"])
    assert spec.solver.dt == "auto" and spec.solver.error_budget == 0.02
    with pytest.raises(SpecError, match=r"solver.error_budget: must be > 0"):
        load_spec(None, ["solver.error_budget=0"])
    from cdem.spec import packing_dt

    assert packing_dt(load_spec(None, ["solver.dt=auto"], )) == 0.1
