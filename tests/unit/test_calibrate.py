"""The calibration's search (cdem/calibrate.py) on a synthetic model, without simulations.

The fake compression maps a run's spec to a summary with the structure measured on the
real model (docs/calibration.md): E_M = E f(nu), peak = E g(sigma_r / E, nu), nu_M = h(nu),
exactly invariant when E and sigma_r scale together, plus a fixed offset per packing
seed (the same packings at every point, as the calibration's replicates). The search
must converge on reachable targets, refuse unreachable ones with the range reached,
stop at its budget, and replay itself on resume.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from cdem.calibrate import CSV, calibrate, make_plan
from cdem.cli import app

runner = CliRunner()

BASE = {"name": "fk", "seed": 1, "packing": {"n_particles": 40, "phi": 0.75},
        "cohesion": {"E": 1.0, "nu": 0.25, "sigma_r": 5e-3},
        "compression": {"velocity": 2.5e-4, "eps_max": 0.015}}
# The packings' offsets: seeds 1, 2, 3, ... (mean 0 over the first three).
OFFSETS = (0.0, 1.0, -1.0, 0.5, -0.5)


def fake_summary(spec: dict) -> dict:
    """E_M = E 1.1 k^0.25, peak = E 0.85 s (s / 5e-3)^0.05 k^0.6, nu_M = 0.18 + 0.12 ln(1/k)
    with k = 1.25 / (1 + nu), s = sigma_r / E: nonlinear in s and nu, linear in the scale."""
    c = spec["cohesion"]
    e, s, nu, r = c["E"], c["sigma_r"] / c["E"], c["nu"], c["R_over_r"]
    k = 1.25 / (1.0 + nu)
    eps = OFFSETS[(spec["seed"] - 1) % len(OFFSETS)]
    return {"E_M": e * 1.1 * k ** 0.25 * (1 + 0.02 * eps) * (1 + 0.03 * (r - 1)),
            "peak_stress": e * 0.85 * s * (s / 5e-3) ** 0.05 * k ** 0.6 * (1 + 0.05 * eps),
            "nu_M": 0.18 + 0.12 * math.log(1.0 / k) + 0.01 * eps,
            "peak_strain": 0.8 * s, "phi": 0.8, "z": 5.7, "steps": 1000,
            "wall_time_s": 1.0}


class Fake:
    """The evaluator: writes each run's summary.json where ``cdem compress`` would (so a
    resumed calibration finds it), and can be killed after ``kill_after`` runs."""

    def __init__(self, kill_after: int | None = None, fail=lambda spec: False):
        self.runs, self.kill_after, self.fail = 0, kill_after, fail

    def __call__(self, runs, out):
        for run in runs:
            if self.kill_after is not None and self.runs >= self.kill_after:
                raise KeyboardInterrupt  # the driver killed mid-round
            self.runs += 1
            if self.fail(run.spec):
                yield run, {"status": "failed", "error": "InstabilityError: blew up"}
                continue
            summary = {**fake_summary(run.spec), "seed": run.seed, "config_hash": run.run_id}
            d = Path(out) / "runs" / run.run_id
            d.mkdir(parents=True, exist_ok=True)
            (d / "summary.json").write_text(json.dumps(summary))
            yield run, {"status": "ok", "summary": summary}


def config(tmp_path: Path, data: dict = BASE) -> Path:
    path = tmp_path / "base.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def hidden_targets(plan, values: dict) -> list[str]:
    """The targets a hidden point gives: means over the calibration's own replicates."""
    runs = plan.point_runs(values)
    means = {m: sum(fake_summary(r.spec)[m] for r in runs) / len(runs)
             for m in ("E_M", "nu_M", "peak_stress")}
    return [f"{m}={v!r}" for m, v in means.items()]


def run(tmp_path, targets, out="out", data=BASE, evaluator=None, figure=False, **kw):
    plan = make_plan(config(tmp_path, data), targets, **kw)
    outcome = calibrate(plan, tmp_path / out, evaluator=evaluator or Fake(), quiet=True,
                        figure=figure)
    return plan, outcome


@pytest.mark.parametrize("hidden", [
    {"cohesion.E": 1.6, "cohesion.sigma_r": 8e-3, "cohesion.nu": 0.15},
    {"cohesion.E": 0.7, "cohesion.sigma_r": 3e-3, "cohesion.nu": 0.35},
    {"cohesion.E": 3.0, "cohesion.sigma_r": 2e-2, "cohesion.nu": -0.5},
])
def test_blind_recovery_of_hidden_parameters(tmp_path, hidden):
    """Targets from hidden parameters (means over the same seeds) are met in a few
    points, and E, sigma_r and nu come back (the fake's map is one to one)."""
    plan = make_plan(config(tmp_path), ["E_M=1"])
    targets = hidden_targets(plan, hidden)
    plan, outcome = run(tmp_path, targets, figure=hidden["cohesion.E"] == 1.6)
    assert outcome.status == "converged" and outcome.exit_code == 0
    df = pd.read_csv(tmp_path / "out" / CSV)
    assert df.run_id.nunique() <= 18  # the first round's 6 runs and at most 4 steps
    best = df[df.point == outcome.best].iloc[0]
    assert best["cohesion.E"] == pytest.approx(hidden["cohesion.E"], rel=0.05)
    assert best["cohesion.sigma_r"] == pytest.approx(hidden["cohesion.sigma_r"], rel=0.05)
    assert best["cohesion.nu"] == pytest.approx(hidden["cohesion.nu"], abs=0.1)
    calibrated = yaml.safe_load((tmp_path / "out" / "calibrated.yaml").read_text())
    assert calibrated["cohesion"]["E"] == best["cohesion.E"]
    for name in ("report.md", "calibration.json"):
        assert (tmp_path / "out" / name).is_file(), name
    if hidden["cohesion.E"] == 1.6:  # the figure, and cdem plot's default for the directory
        from cdem.plot import make_figure

        png = (tmp_path / "out" / "calibration.png").read_bytes()
        assert png.startswith(b"\x89PNG") and make_figure(tmp_path / "out").name == \
            "calibration.png"


def test_the_first_step_applies_the_measured_ratios_exactly(tmp_path):
    """The first round gives E_M / E and peak / sigma_r; where they do not depend on
    sigma_r / E (E_M here) the first step meets the target to rounding."""
    plan, outcome = run(tmp_path, ["E_M=2.5", "peak_stress=1e-2"],
                        free=["cohesion.E,cohesion.sigma_r"])
    df = pd.read_csv(tmp_path / "out" / CSV)
    first_step = df[df.point == 1]
    assert first_step.E_M.mean() == pytest.approx(2.5, rel=1e-5)
    assert outcome.status == "converged" and df.point.max() <= 2


def test_an_unreachable_target_is_refused_with_the_range_reached(tmp_path):
    plan, outcome = run(tmp_path, ["E_M=1.8", "nu_M=0.45", "peak_stress=0.009"])
    assert outcome.status == "out_of_reach" and outcome.exit_code == 1
    assert outcome.message.startswith(
        "nu_M 0.45: out of reach with cohesion.nu in [-0.9, 0.49]: nu_M reached 0.1")
    assert "\n" not in outcome.message
    assert pd.read_csv(tmp_path / "out" / CSV).run_id.nunique() <= 12  # no budget spent


def test_a_metric_no_free_key_moves_is_reported_with_its_sensitivity(tmp_path):
    plan, outcome = run(tmp_path, ["E_M=1.8", "phi=0.9"])
    assert outcome.status == "unresponsive"
    assert outcome.message.startswith("phi 0.9: does not respond to cohesion.E, "
                                      "cohesion.sigma_r, cohesion.nu (measured d phi/d ")
    assert outcome.message.endswith("phi reached 0.8-0.8")


def test_the_budget_ends_a_calibration(tmp_path):
    plan, outcome = run(tmp_path, ["E_M=3.5", "nu_M=0.05", "peak_stress=0.03"],
                        max_runs=8)
    assert outcome.status == "budget" and outcome.exit_code == 1
    assert outcome.message.startswith("budget spent: 6 runs (--max-runs 8")
    assert (tmp_path / "out" / "calibrated.yaml").is_file()  # the best point so far


def test_failed_points_shrink_the_step_then_end_the_calibration(tmp_path):
    """A region where every run fails (nu < -0.2): the steps back off towards the best
    point; three failed points in a row end it, naming the error."""
    plan, outcome = run(tmp_path, ["E_M=3.5", "nu_M=0.05", "peak_stress=0.03"],
                        evaluator=Fake(fail=lambda s: s["cohesion"]["nu"] < -0.2))
    assert outcome.status == "failed"
    assert "points in a row failed, the last: seed 1: InstabilityError: blew up" in \
        outcome.message
    df = pd.read_csv(tmp_path / "out" / CSV)
    assert set(df.status) == {"ok", "failed"}


def test_a_killed_calibration_resumes_to_the_same_rows(tmp_path):
    targets = ["E_M=1.8", "nu_M=0.15", "peak_stress=0.009"]
    plan, whole = run(tmp_path, targets, out="whole")
    config_file = config(tmp_path)
    with pytest.raises(KeyboardInterrupt):
        calibrate(make_plan(config_file, targets), tmp_path / "killed",
                  evaluator=Fake(kill_after=7), quiet=True, figure=False)
    assert len(pd.read_csv(tmp_path / "killed" / CSV)) == 7
    again = Fake()
    resumed = calibrate(make_plan(config_file, targets), tmp_path / "killed", evaluator=again,
                        quiet=True, resume=True, figure=False)
    assert again.runs == len(pd.read_csv(tmp_path / "whole" / CSV)) - 7  # the rest only
    assert (resumed.status, resumed.best) == (whole.status, whole.best)
    assert ((tmp_path / "killed" / CSV).read_bytes()
            == (tmp_path / "whole" / CSV).read_bytes())
    # each session records the compressions it ran: 7, the rest, then none when read back
    calibrate(make_plan(config_file, targets), tmp_path / "killed", evaluator=Fake(),
              quiet=True, resume=True, figure=False)
    sessions = json.loads((tmp_path / "killed" / "calibration.json").read_text())["sessions"]
    assert [x["compressions"] for x in sessions] == [7, again.runs, 0]
    assert [x["compressions_started"] > 0 for x in sessions] == [True, True, False]


def test_resume_refusals(tmp_path):
    run(tmp_path, ["E_M=1.2"], free=["cohesion.E"])
    plan = make_plan(config(tmp_path), ["E_M=1.2"], free=["cohesion.E"])
    with pytest.raises(Exception, match="holds a calibration already; continue it with"):
        calibrate(plan, tmp_path / "out", evaluator=Fake(), quiet=True, figure=False)
    other = make_plan(config(tmp_path), ["E_M=1.3"], free=["cohesion.E"])
    with pytest.raises(Exception, match="was started with another targets"):
        calibrate(other, tmp_path / "out", evaluator=Fake(), quiet=True, resume=True)
    with pytest.raises(Exception, match="no calibration to resume"):
        calibrate(plan, tmp_path / "new", evaluator=Fake(), quiet=True, resume=True)


def test_the_loading_follows_the_material(tmp_path):
    """dt ~ E^-1/2, V_c ~ sigma_r / E^1/2, eps_max ~ sigma_r / E (model units); the
    packing's step is pinned so every point uses the same samples."""
    plan = make_plan(config(tmp_path, {**BASE, "solver": {"dt": 0.1}}), ["E_M=1"])
    data = plan.point_config({"cohesion.E": 4.0, "cohesion.sigma_r": 1e-2, "cohesion.nu": 0.25})
    assert data["solver"]["dt"] == pytest.approx(0.05)
    assert data["compression"]["velocity"] == pytest.approx(2.5e-4 * 2 / 2)
    assert data["compression"]["eps_max"] == pytest.approx(0.015 * 2 / 4)
    assert data["packing"]["dt"] == 0.1
    runs = plan.point_runs({"cohesion.E": 4.0, "cohesion.sigma_r": 1e-2, "cohesion.nu": 0.25})
    start = plan.point_runs({"cohesion.E": 1.0, "cohesion.sigma_r": 5e-3, "cohesion.nu": 0.25})
    assert [r.packing_id for r in runs] == [r.packing_id for r in start]
    assert [r.seed for r in runs] == [1, 2, 3]


def test_a_physical_config_runs_in_the_pastes_units(tmp_path):
    """With a units section the model runs at E = 1: points that differ only in E are
    the same runs, and stress targets convert (69GPa in a file in MPa)."""
    data = {**BASE, "units": {"stress": "MPa"},
            "cohesion": {"E": 60000.0, "sigma_r": 300.0, "nu": 0.25}}
    plan = make_plan(config(tmp_path, data), ["E_M=69GPa", "peak_stress=200"])
    assert [t.value for t in plan.targets] == [69000.0, 200.0]
    a = plan.point_runs({"cohesion.E": 60000.0, "cohesion.sigma_r": 300.0, "cohesion.nu": 0.25})
    b = plan.point_runs({"cohesion.E": 30000.0, "cohesion.sigma_r": 150.0, "cohesion.nu": 0.25})
    assert [r.run_id for r in a] == [r.run_id for r in b]
    assert a[0].spec["cohesion"]["E"] == 1.0
    assert a[0].spec["cohesion"]["sigma_r"] == pytest.approx(5e-3)
    half = plan.point_config({"cohesion.E": 60000.0, "cohesion.sigma_r": 150.0,
                              "cohesion.nu": 0.25})
    assert half["compression"]["velocity"] == pytest.approx(2.5e-4 / 2)  # V_c ~ sigma_r / E
    assert half["units"] == {"stress": "MPa"} and half["cohesion"]["E"] == 60000.0


@pytest.mark.parametrize("args, line", [
    (["--target", "E_m=1"], "--target E_m: not a numeric summary.json metric; one of E_M, "),
    (["--target", "steps=100"], "--target steps: a bookkeeping field of the run, not a "),
    (["--target", "E_M=-1"], "--target E_M: must be > 0 (got -1)"),
    (["--target", "E_M=0"], "--target E_M: must be > 0 (got 0)"),
    (["--target", "E_M=abc"], "--target E_M: expected a number, optionally with a stress "),
    (["--target", "E_M=1GPa"], "--target E_M: a value with a unit needs a units section"),
    (["--target", "E_M=1", "--free", "cohesion.foo"],
     "--free cohesion.foo: unknown key (got 'cohesion.foo')"),
    (["--target", "E_M=1", "--free", "cohesion.section"],
     "--free cohesion.section: not a numeric key; the search moves keys continuously"),
    (["--target", "E_M=1", "--free", "packing.n_particles"],
     "--free packing.n_particles: an integer key; the search moves keys continuously"),
    (["--target", "E_M=1", "--free", "cohesion"],
     "--free cohesion: a section, not a key; give its keys (got 'cohesion')"),
    (["--target", "E_M=1", "--free", "cohesion.z"],
     "--free cohesion.z: no start value, the config gives null; set one with --set"),
    (["--target", "E_M=1", "--free", "cohesion.nu=0.3:0.4"],
     "--free cohesion.nu: the config's value 0.25 is outside the range 0.3:0.4"),
    (["--target", "E_M=1", "--tol", "0"], "--tol: must be > 0 (got 0)"),
    (["--target", "E_M=1", "--tol", "nu_M=0.01"],
     "--tol nu_M: not one of the targets (got nu_M=0.01)"),
    (["--target", "E_M=1", "--max-runs", "2"],
     "--max-runs: 2 runs cannot hold the first round (6: the start point and 1 probe"),
    (["--target", "E_M=1", "--set", "cohesion.E=-1"], "cohesion.E: must be > 0 (got -1)"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, line):
    out = tmp_path / "out"
    result = runner.invoke(app, ["calibrate", str(config(tmp_path)), "-o", str(out), *args])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(line), lines
    assert not out.exists()


def test_an_unwritable_out_exits_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = runner.invoke(app, ["calibrate", str(config(tmp_path)), "--target", "E_M=1",
                                 "-o", str(blocker / "out")])
    assert result.exit_code == 2
    assert result.stderr.strip().startswith("out: ")
    assert blocker.read_text() == "x"
