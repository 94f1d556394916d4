"""`cdem compress` end to end on a small sample: files, contract columns, resume, errors.

The sample (60 pentagons) is packed once per session; runs use a fast platen
(2.5e-4 instead of the paper's 2e-5) so a couple of thousand steps reach the peak.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import pandas as pd
import pytest
from typer.testing import CliRunner

from cdem.cli import app
from cdem.io.run_file import check_h5md
from cdem.io.xdmf import read_xdmf_paths

runner = CliRunner()

CONFIG = """name: small
seed: 2
packing: {n_particles: 60, phi: 0.8}
cohesion: {z: 6.0}
contact: {mu_pp: 0.3, mu_pw: 0.5}
solver: {dt: 0.1, tol: 1.0e-4, max_iter: 200}
compression: {velocity: 2.5e-4, eps_max: 0.05, stop_fraction: 0.3, record_every: 40,
              snapshot_every: 800, checkpoint_every: 400, max_steps: 2400}
"""
CSV_COLUMNS = ("step", "time", "strain", "stress_top", "stress_bottom", "broken_fraction",
               "broken_tension", "broken_shear", "n_contacts", "kinetic_energy",
               "solver_iterations", "solver_residual")
SUMMARY_KEYS = ("E_M", "E_M_r2", "nu_M", "peak_stress", "peak_strain", "phi", "phi_grain",
                "phi_disc", "phi_basis", "phi_label", "z", "n_particles", "n_pairs", "steps",
                "wall_time_s", "cdem_version", "config_hash")


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    root = tmp_path_factory.mktemp("compress")
    config = root / "small.yaml"
    config.write_text(CONFIG, encoding="utf-8")
    result = runner.invoke(app, ["pack", str(config), "-o", str(root / "packed"), "--quiet"])
    assert result.exit_code == 0, result.output
    return root


def _compress(workdir, out, *extra):
    return runner.invoke(app, ["compress", str(workdir / "small.yaml"), "--sample",
                               str(workdir / "packed" / "sample.h5"), "-o", str(out),
                               "--quiet", *extra])


@pytest.fixture(scope="module")
def full_run(workdir):
    out = workdir / "full"
    result = _compress(workdir, out)
    assert result.exit_code == 0, result.output
    return out


def test_a_run_writes_every_contract_file(full_run):
    for name in ("sample.h5", "run.h5", "run.xdmf", "stress_strain.csv", "summary.json",
                 "stress-strain.png"):
        assert (full_run / name).is_file(), name
    table = pd.read_csv(full_run / "stress_strain.csv")
    assert set(CSV_COLUMNS) <= set(table.columns)
    assert table.step.is_monotonic_increasing and table.step.iloc[0] == 0
    summary = json.loads((full_run / "summary.json").read_text())
    assert set(SUMMARY_KEYS) <= set(summary)
    assert summary["steps"] == int(table.step.iloc[-1])


def test_the_summary_names_phi_by_its_basis(full_run):
    # docs/model.md section 7.1: phi stays the grains' fraction (sample.h5's phi); the
    # spec's phi (0.8, on the default disc basis) is phi_disc, printed first in phi_label.
    summary = json.loads((full_run / "summary.json").read_text())
    with h5py.File(full_run / "sample.h5", "r") as f:
        attrs = dict(f.attrs)
    assert summary["phi"] == summary["phi_grain"] == attrs["phi"] == attrs["phi_grain"]
    assert summary["phi_disc"] == attrs["phi_disc"] and summary["phi_basis"] == "disc"
    assert summary["phi_disc"] == pytest.approx(0.8, abs=0.005)
    assert summary["phi_label"] == (f"{summary['phi_disc']:.4f} (disc; grain "
                                    f"{summary['phi_grain']:.4f})")


def test_run_file_is_h5md_and_the_xdmf_names_only_existing_data(full_run):
    assert check_h5md(full_run / "run.h5") == []
    paths = read_xdmf_paths(full_run / "run.xdmf")
    assert paths
    with h5py.File(full_run / "run.h5", "r") as f:
        for path, dims in paths:
            assert path in f, path
            assert tuple(f[path].shape) == tuple(dims), path
        assert f["parameters/spec_yaml"][()].decode().startswith("name: small")


def test_platens_carry_the_same_stress_before_the_peak(full_run):
    # Quasi-static check (docs/model.md section 8), from 10 % of the peak on (below, the platen's
    # start-up wave). In the elastic part, before the first breakage, the platens must
    # agree within the benchmark's 2 % of the peak even at this 12x faster platen
    # (measured 0.3 %). A breakage releases a stress wave that reaches the two platens
    # at different times: with E_M ~ 2 and a mean grain mass of 1 per unit area, it
    # crosses the ~9 grain diameters of the sample in ~6 time units (60 steps), and it
    # is damped in a few crossings. So beyond the first breakage a mismatch over 2 % is
    # allowed only within two rows (80 steps) of a row with new breakages (measured:
    # 2 rows over 2 %, up to 18 %, each 80 and 40 steps after breakages).
    table = pd.read_csv(full_run / "stress_strain.csv")
    k = int(table.stress_top.idxmax())
    peak = table.stress_top.iloc[k]
    assert peak > 0
    pre = table.iloc[: k + 1].copy()
    mismatch = (pre.stress_top - pre.stress_bottom).abs() / peak
    loaded = pre.stress_top >= 0.1 * peak
    new_breaks = pre.n_broken.diff().fillna(0) > 0
    first = pre.step[new_breaks].min() if new_breaks.any() else pre.step.iloc[-1] + 1
    elastic = loaded & (pre.step < first)
    assert elastic.sum() >= 5
    assert mismatch[elastic].max() <= 0.02, mismatch[elastic].max()
    after_break = new_breaks.astype(float).rolling(3, min_periods=1).max() > 0
    over = loaded & (mismatch > 0.02)
    assert after_break[over].all(), list(pre.step[over & ~after_break])


def test_resume_after_kill_gives_the_same_table(workdir, full_run):
    out = workdir / "killed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "cdem.cli", "compress", str(workdir / "small.yaml"),
           "--sample", str(workdir / "packed" / "sample.h5"), "-o", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, env=env)
    deadline = time.time() + 120
    table = out / "stress_strain.csv"
    try:
        while time.time() < deadline:
            if (out / "checkpoint.pkl").exists() and table.exists():
                rows = len(table.read_text().splitlines()) - 1
                if rows * 40 > 1000:  # past the checkpoint at step 800 or later
                    break
            if proc.poll() is not None:
                pytest.fail("the run ended before it could be killed")
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert not (out / "summary.json").exists()
    # the command as first typed, plus --resume: accepted with the run's own sample
    # (the same content), refused with another one
    other = workdir / "other-sample.h5"
    shutil.copyfile(workdir / "packed" / "sample.h5", other)
    with h5py.File(other, "r+") as f:
        f.attrs["seed"] = int(f.attrs["seed"]) + 1
    resume = ["compress", str(workdir / "small.yaml"), "-o", str(out), "--resume", "--quiet"]
    result = runner.invoke(app, [*resume, "--sample", str(other)])
    assert result.exit_code == 2 and "is not the sample the run" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    result = runner.invoke(app, [*resume, "--sample", str(workdir / "packed" / "sample.h5")])
    assert result.exit_code == 0, result.output
    assert (out / "stress_strain.csv").read_bytes() == (full_run / "stress_strain.csv").read_bytes()
    assert check_h5md(out / "run.h5") == []


def test_bad_sample_files_exit_2_and_write_nothing(workdir, tmp_path):
    text = tmp_path / "text.h5"
    text.write_text("nope")
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    for sample, message in ((tmp_path / "absent.h5", "no such file"),
                            (text, "not an HDF5 file"), (other, "not a cdem sample")):
        out = tmp_path / "out"
        result = runner.invoke(app, ["compress", str(workdir / "small.yaml"), "--sample",
                                     str(sample), "-o", str(out), "--quiet"])
        assert result.exit_code == 2
        assert message in result.stderr
        assert not out.exists()


def test_contradictory_or_impossible_options_exit_2(workdir, full_run, tmp_path):
    sample = str(workdir / "packed" / "sample.h5")
    config = str(workdir / "small.yaml")
    cases = [
        (["--sample", sample, "--resume", "-o", str(tmp_path / "a")], "--resume, --sample"),
        (["--resume", "-o", str(tmp_path / "b")], "no checkpoint"),
        (["--sample", sample, "-o", str(full_run)], "holds a run already"),
    ]
    blocker = tmp_path / "file"
    blocker.write_text("x")
    cases.append((["--sample", sample, "-o", str(blocker / "sub")], "cannot be written"))
    for extra, message in cases:
        result = runner.invoke(app, ["compress", config, "--quiet", *extra])
        assert result.exit_code == 2, (extra, result.output)
        assert message in result.stderr, (extra, result.stderr)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_an_instability_stops_with_exit_1_and_keeps_the_rows(workdir, tmp_path):
    # Unbreakable bonds 1e6 times stiffer than the paste, undamped: dt = 0.1 is 400x
    # their predicted critical step (the engine warns), the state blows up within steps.
    out = tmp_path / "blowup"
    result = _compress(workdir, out, "--set", "cohesion.E=1e6", "--set", "cohesion.sigma_r=1e6",
                       "--set", "cohesion.damping_ratio=0", "--set", "compression.max_steps=400")
    assert result.exit_code == 1, result.output
    assert "instability" in result.stderr and "step" in result.stderr
    table = pd.read_csv(out / "stress_strain.csv")
    assert len(table) >= 1
    shutil.rmtree(out)


def test_a_sample_packed_into_the_run_directory_is_reused(workdir, tmp_path):
    out = tmp_path / "reuse"
    config = str(workdir / "small.yaml")
    assert runner.invoke(app, ["pack", config, "-o", str(out), "--quiet"]).exit_code == 0
    before = (out / "sample.h5").stat().st_mtime_ns
    result = runner.invoke(app, ["compress", config, "-o", str(out), "--quiet", "--set",
                                 "compression.max_steps=80", "--set", "cohesion.sigma_r=1e-2"])
    assert result.exit_code == 0, result.output
    assert (out / "sample.h5").stat().st_mtime_ns == before  # bond constants do not repack


def test_orientation_distributions_at_any_snapshot(full_run):
    from cdem.analysis.orientations import snapshot_orientations

    first = snapshot_orientations(full_run / "run.h5", 0)
    last = snapshot_orientations(full_run / "run.h5", -1)
    assert first["step"] == 0 and last["step"] > 0
    # Every interaction is intact at step 0; some broke by the end (post-peak stop).
    assert first["broken_histogram"].sum() == 0
    assert last["broken_histogram"].sum() > 0
    assert first["bond_histogram"].sum() == last["bond_histogram"].sum() + last[
        "broken_histogram"].sum()
    assert 0.0 <= last["fabric_bonds"] < 2.0


def test_a_checkpoint_of_another_engine_layout_is_refused():
    """The kernels index the state arrays without bounds checks: a checkpoint whose
    arrays another version laid out (here the pair cache of before the cached polygon
    call, 3 columns) must be refused, not resumed."""
    from cdem import Scene
    from cdem.experiments.uniaxial import _check_layout
    from cdem.geometry import regular_polygon

    scene = Scene(dt=1e-3)
    scene.add_polygon(regular_polygon(5, 0.5))
    scene.step(1)
    _check_layout(scene)  # this version's own layout passes
    assert scene.layout_problem() is None
    old = scene.engine.pairs._replace(pair_skip=scene.engine.pairs.pair_skip[:, :3].copy())
    assert "pair cache" in scene.layout_problem(scene.engine._replace(pairs=old))

    class EarlierScene:  # what a checkpoint of cdem before the engine layout unpickles to
        pass

    with pytest.raises(ValueError, match="another cdem engine"):
        _check_layout(EarlierScene())


def test_resume_of_a_finished_run_changes_nothing(workdir, full_run, tmp_path):
    out = tmp_path / "finished"
    shutil.copytree(full_run, out)
    (out / "stress-strain.png").unlink()  # as if killed while drawing it
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    result = runner.invoke(app, ["compress", str(workdir / "small.yaml"), "-o", str(out),
                                 "--resume"])
    assert result.exit_code == 0, result.output
    assert "finished already" in result.stderr and "nothing to resume" in result.stderr
    after = {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.name != ".lock"}
    assert (out / "stress-strain.png").is_file()  # completed
    assert {k: v for k, v in after.items() if k != "stress-strain.png"} == {
        k: v for k, v in before.items() if k != ".lock"}


def test_the_diameter_section_is_the_radius_section_at_R_over_r_1(workdir, tmp_path):
    """``section: diameter`` (S = 2 min(r_i, r_j) / n_pts) and ``radius`` (S = 2 R /
    n_pts) are the same expression at R/r = 1, so the studies run with ``radius`` at
    R/r = 1 stand for the new default: the two tables must be byte-identical (any
    difference in S would show in the stress columns within the first rows)."""
    tables = []
    for rule in ("radius", "diameter"):
        out = tmp_path / rule
        result = _compress(workdir, out, "--set", f"cohesion.section={rule}",
                           "--set", "compression.max_steps=800")
        assert result.exit_code == 0, result.output
        tables.append((out / "stress_strain.csv").read_bytes())
    assert tables[0] == tables[1]
    # away from R/r = 1 the rules differ (S = 2 r_min / n_pts against 2 R / n_pts): a
    # diameter run that fell back to radius at compress time would match it here
    rot = []
    for rule in ("radius", "diameter"):
        result = _compress(workdir, tmp_path / f"rot-{rule}", "--set", f"cohesion.section={rule}",
                           "--set", "cohesion.R_over_r=2.0", "--set", "compression.max_steps=800")
        assert result.exit_code == 0, result.output
        rot.append((tmp_path / f"rot-{rule}" / "stress_strain.csv").read_bytes())
    assert rot[0] != rot[1] and rot[1] != tables[1]


def test_voronoi_on_a_sample_packed_without_voronoi_sections_is_refused(workdir, tmp_path):
    """The voronoi rule reads the sample's stored sections; a sample packed with another
    rule stores 2 R / n_pts or 2 r_min / n_pts there, which would be used silently."""
    out = tmp_path / "vor"
    result = _compress(workdir, out, "--set", "cohesion.section=voronoi")
    assert result.exit_code == 2
    assert "cohesion.section: voronoi needs a sample packed with section voronoi" in \
        result.output
    assert not out.exists() or not any(out.iterdir())


# The loading's start hits the top platen a few elastic-wave transits before the bottom one
# carries anything: at a small step the top's first rows peak and fall back (issue 29).
TRANSIENT_CONFIG = """name: transient
seed: 1
packing: {n_particles: 200, phi: 0.84, dt: 0.1}
cohesion: {z: 6.0}
contact: {mu_pp: 0.3, mu_pw: 0.5}
solver: {dt: 0.1}
compression: {velocity: 1.0e-4, eps_max: 0.01, stop_fraction: 0.6, record_every: 50,
              snapshot_every: 100000, checkpoint_every: 100000, max_steps: 100000}
"""


@pytest.fixture(scope="module")
def transient_sample(tmp_path_factory):
    root = tmp_path_factory.mktemp("transient")
    config = root / "transient.yaml"
    config.write_text(TRANSIENT_CONFIG, encoding="utf-8")
    result = runner.invoke(app, ["pack", str(config), "-o", str(root / "packed"), "--quiet"])
    assert result.exit_code == 0, result.output
    return root


@pytest.mark.parametrize("dt", [0.0125, 0.05, 0.1, 0.2, 0.4, 0.8])
def test_the_post_peak_stop_never_fires_on_the_start_up_transient(transient_sample, dt):
    """The same 200-grain sample loaded at every step from 0.0125 to 0.8 for its first
    8 t0 (half an elastic-wave transit of its 17 d height): the stop must not fire there.
    Before the quasi-static peak (issue 29) the run at dt 0.0125 ended "post_peak" at
    step 200 (2.5 t0) with E_M null: the top platen's start-up impact (its first rows,
    the bottom at 0) had fallen below 0.6 of itself. The strain reached, 5e-5, is 1/80 of
    the sample's peak strain, so no real peak can have passed."""
    steps = int(round(8.0 / dt))
    out = transient_sample / f"run-{dt}"
    result = runner.invoke(app, ["compress", str(transient_sample / "transient.yaml"),
                                 "--sample", str(transient_sample / "packed" / "sample.h5"),
                                 "-o", str(out), "--quiet", "--set", f"solver.dt={dt}",
                                 "--set", f"compression.max_steps={steps}",
                                 "--set", f"compression.record_every={max(steps // 40, 1)}"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "max_steps", summary["stop_reason"]


def test_a_ramp_starts_the_platen_at_rest_and_loses_half_its_travel(workdir, tmp_path):
    """compression.ramp_time T: the top platen's speed rises linearly from 0 to V_c over
    T, so its travel after s steps of dt is V_c dt s^2 / (2 R) within the ramp (R = T / dt
    steps) and V_c dt (s - R / 2) after it: the ramped run's strain over the unramped
    one's is s / (2 R), then 1 - R / (2 s). Reference: those closed forms (the chunks'
    midpoint speeds integrate the linear rise exactly); tolerance 1e-9, the rounding of
    platen positions of about 10 d moved by 1e-4 d."""
    base = ["--set", "compression.max_steps=400"]
    assert _compress(workdir, tmp_path / "flat", *base).exit_code == 0
    result = _compress(workdir, tmp_path / "ramp", *base, "--set", "compression.ramp_time=20")
    assert result.exit_code == 0, result.output
    flat = pd.read_csv(tmp_path / "flat" / "stress_strain.csv")
    ramp = pd.read_csv(tmp_path / "ramp" / "stress_strain.csv")
    assert list(flat.step) == list(ramp.step)
    ratio = ((ramp.strain - ramp.strain[0]) / (flat.strain - flat.strain[0]))[1:]
    s, r = flat.step[1:].to_numpy(float), 200.0
    expected = [k / (2 * r) if k <= r else 1 - r / (2 * k) for k in s]
    assert ratio.to_numpy() == pytest.approx(expected, rel=1e-9)
    summary = json.loads((tmp_path / "ramp" / "summary.json").read_text())
    assert summary["config_hash"] != json.loads(
        (tmp_path / "flat" / "summary.json").read_text())["config_hash"]
