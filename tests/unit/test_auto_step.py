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


def test_the_committed_calibration_is_the_measured_one():
    """AUTO_CALIBRATION is the tuple scripts/auto_calibration.py measured and wrote into
    docs/auto-calibration.md (its rows: dt / springs_dt increasing, errors finite), and
    with it a 1 % budget takes the smallest calibrated step while 2 % takes dt 0.1 on
    the benchmark's springs' limit (0.2198; the report's table)."""
    import ast
    from pathlib import Path

    from cdem.stability import AUTO_CALIBRATION

    report = (Path(__file__).resolve().parents[2] / "docs" / "auto-calibration.md").read_text()
    line = next(x for x in report.splitlines() if x.strip().startswith("AUTO_CALIBRATION ="))
    assert ast.literal_eval(line.split("=", 1)[1].strip()) == AUTO_CALIBRATION
    ratios = [r for r, _ in AUTO_CALIBRATION]
    assert len(AUTO_CALIBRATION) >= 4 and ratios == sorted(ratios)
    assert all(math.isfinite(e) and e >= 0 for _, e in AUTO_CALIBRATION)
    one = auto_step(0.01, 0.2198, 1.455, 2e-5, 5e-3)
    two = auto_step(0.02, 0.2198, 1.455, 2e-5, 5e-3)
    assert one["limit"] == two["limit"] == "accuracy"
    assert one["dt"] == pytest.approx(0.115 * 0.2198) and two["dt"] == pytest.approx(
        0.46 * 0.2198)


def test_dt_auto_runs_and_records_its_choice(tmp_path):
    """A small compression with solver.dt: auto: the step it ran with is the one
    auto_step gave, recorded in summary.json with why."""
    import json

    from cdem.api import compress

    spec = load_spec(None, data={
        "name": "t", "seed": 1, "packing": {"n_particles": 40, "phi": 0.75}, "cohesion": {},
        "solver": {"dt": "auto", "error_budget": 0.02},
        "compression": {"velocity": 2.5e-4, "max_steps": 200, "record_every": 20,
                        "snapshot_every": 100, "checkpoint_every": 100}})
    compress(spec, out=tmp_path / "run", quiet=True)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    auto = summary["solver_auto"]
    assert summary["dt"] == pytest.approx(auto["dt"]) and auto["error_budget"] == 0.02
    assert auto["limit"] in ("accuracy", "stability", "loading")
    assert 0 < auto["dt"] <= min(auto["springs_dt"] * 3.6803, 0.5 * auto["damped_dt"],
                                  auto["rate_dt"])


def test_a_budget_beside_a_fixed_step_is_refused():
    """A budget is what dt: auto meets; with a fixed dt it would be silently ignored
    (issue 29): one line naming the key, the fixed step and the way out."""
    with pytest.raises(SpecError, match=r"^solver.error_budget: takes effect only with "
                                        r"solver.dt: auto \(solver.dt is 0.1\)"):
        load_spec(None, ["solver.dt=0.1", "solver.error_budget=0.01"])
    assert load_spec(None, ["solver.dt=0.1"]).solver.dt == 0.1  # the default budget is fine
