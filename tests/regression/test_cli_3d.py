"""`cdem pack` and `cdem compress` with `dimension: 3` (cdem.runs3d) end to end on a
120-sphere sample, and the one-line refusals of bad 3D input (issue 27, acceptance 6): a
2D shape in 3D, a 3D shape in 2D, a polyhedron of fewer than 4 vertices, phi beyond the
3D jamming fraction, a 2D-only key (elongation), n_pts against the dimension, a sample
of the other dimension, what 3D runs cannot do yet (dt auto), --resume without a
checkpoint; exit 2 and nothing written; a killed run resumed to the same files."""

from __future__ import annotations

import json

import h5py
import pandas as pd
import pytest
from typer.testing import CliRunner

from cdem.cli import app
from cdem.spec import JAMMING_3D

runner = CliRunner()

CONFIG = """name: tiny3d
dimension: 3
seed: 1
solver: {dt: 0.1, tol: 1.0e-4, max_iter: 200}
packing: {n_particles: 120, phi: 0.52, aspect_ratio: 1.5}
cohesion: {E: 1.0, nu: 0.25, sigma_r: 5.0e-3}
compression: {velocity: 2.0e-4, eps_max: 0.02, record_every: 50}
"""
COLUMNS = ("step", "strain", "stress_top", "stress_bottom", "lateral_x", "lateral_y",
           "broken_fraction", "broken_tension", "broken_shear")


@pytest.fixture(scope="module")
def run3d(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli3d")
    cfg = d / "s3.yaml"
    cfg.write_text(CONFIG)
    result = runner.invoke(app, ["compress", str(cfg), "-o", str(d / "run"), "-q"])
    assert result.exit_code == 0, result.output
    return d, cfg


def test_a_3d_compression_writes_its_files(run3d):
    d, _ = run3d
    out = d / "run"
    rows = pd.read_csv(out / "stress_strain.csv")
    assert tuple(rows.columns[:4]) == COLUMNS[:4] and set(COLUMNS) <= set(rows.columns)
    s = json.loads((out / "summary.json").read_text())
    assert s["dimension"] == 3 and s["n_particles"] == 120
    assert s["stop_reason"] in ("post_peak", "eps_max")
    assert s["steps"] == rows.step.iloc[-1]
    assert s["nu_M"] == pytest.approx(0.5 * (s["nu_M_x"] + s["nu_M_y"]))
    assert s["peak_stress"] == pytest.approx(rows.stress_top.max())
    assert "dimension: 3" in s["spec_yaml"] and s["seed"] == 1 and s["cdem_version"]
    with h5py.File(out / "sample.h5") as f:
        assert f.attrs["dimension"] == 3 and f["grains/position"].shape == (120, 3)
        assert abs(f.attrs["phi"] - 0.52) < 1e-9
    assert (out / "stress-strain.png").stat().st_size > 0


def test_a_finished_3d_run_is_not_overwritten_without_restart(run3d):
    d, cfg = run3d
    before = (d / "run" / "summary.json").read_text()
    result = runner.invoke(app, ["compress", str(cfg), "-o", str(d / "run"), "-q"])
    assert result.exit_code == 2 and "--restart" in result.output
    assert (d / "run" / "summary.json").read_text() == before


def test_the_same_spec_and_seed_give_the_same_numbers(run3d, tmp_path):
    d, cfg = run3d
    result = runner.invoke(app, ["compress", str(cfg), "-o", str(tmp_path / "again"), "-q",
                                 "--sample", str(d / "run" / "sample.h5")])
    assert result.exit_code == 0, result.output
    assert ((tmp_path / "again" / "stress_strain.csv").read_bytes()
            == (d / "run" / "stress_strain.csv").read_bytes())


def _refused(tmp_path, args, config=CONFIG, *sets):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(config)
    out = tmp_path / "out"
    cmd = [args, str(cfg), "-o", str(out), "-q"]
    for s in sets:
        cmd += ["--set", s]
    result = runner.invoke(app, cmd)
    lines = [x for x in result.output.strip().splitlines() if x]
    assert result.exit_code == 2, result.output
    assert len(lines) == 1, result.output
    assert not out.exists() or not any(out.iterdir()), list(out.iterdir())
    return lines[0]


@pytest.mark.parametrize("command", ["pack", "compress"])
@pytest.mark.parametrize("setting, words", [
    ("packing.shape=pentagon", "pentagon is a 2D shape"),
    ("packing.shape=random_convex packing.n_vertices=3", "at least 4 vertices"),
    ("packing.shape=cube packing.phi=0.78", "beyond the 3D jamming fraction of cube grains"),
    ("packing.shape=random_convex packing.n_vertices=8 packing.elongation=2",
     "has no meaning"),
    (f"packing.phi={JAMMING_3D['sphere'] + 0.01}", "beyond the 3D jamming fraction"),
    ("cohesion.n_pts=2", "a 3D pair has 3 cohesion points"),
    ("cohesion.section=edge", "3D sections"),
    ("dimension=4", "dimension: must be one of 2, 3"),
])
def test_bad_3d_input_is_one_line_and_writes_nothing(tmp_path, command, setting, words):
    assert words in _refused(tmp_path, command, CONFIG, *setting.split())


def test_a_3d_shape_in_2d_is_refused(tmp_path):
    line = _refused(tmp_path, "pack", CONFIG.replace("dimension: 3", "dimension: 2")
                    .replace("aspect_ratio: 1.5}", "aspect_ratio: 1.5, shape: sphere}"))
    assert "sphere is a 3D shape" in line


@pytest.mark.parametrize("setting, words", [("solver.dt=auto", "solver.dt: auto"),
                                            ("solver.error_budget=0.01", "error_budget")])
def test_what_3d_runs_cannot_do_yet_is_refused(tmp_path, setting, words):
    assert words in _refused(tmp_path, "compress", CONFIG, setting)


def test_the_run_file_keeps_one_clock(run3d):
    """run.h5's breakages are on the snapshots' and the rows' clock, the compression's
    steps (the scene's count also holds the platen's seating before them): every
    breakage falls between the first and the last snapshot, its time is its step x dt,
    and the broken count of the last snapshot is the breakages' count."""
    import numpy as np

    d, _ = run3d
    with h5py.File(d / "run" / "run.h5") as f:
        snaps = f["particles/grains/position/step"][()]
        brk = f["breakages/step"][()]
        alive = f["connectivity/bond_alive/value"][-1]
        assert len(brk) > 0 and snaps[0] == 0
        assert 0 < brk.min() and brk.max() <= snaps[-1]
        np.testing.assert_allclose(f["breakages/time"][()], brk * 0.1)
        assert len(brk) == int((alive == 0).sum())


def test_resume_without_a_checkpoint_is_refused_in_3d(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(CONFIG)
    result = runner.invoke(app, ["compress", str(cfg), "-o", str(tmp_path / "o"), "-q",
                                 "--resume"])
    assert result.exit_code == 2 and "--resume: no checkpoint to resume from" in result.output
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


RESUME_CONFIG = CONFIG.replace(
    "compression: {velocity: 2.0e-4, eps_max: 0.02, record_every: 50}",
    "compression: {velocity: 2.0e-4, eps_max: 0.02, record_every: 50, stop_fraction: 0.0,\n"
    "              snapshot_every: 100, checkpoint_every: 200, max_steps: 600}")


def test_a_killed_3d_run_resumes_to_the_same_files(run3d, tmp_path, monkeypatch):
    """Killed at step 350 (its checkpoint at 200; rows to 350 and snapshots to 300 on
    disk), resumed with --resume, the run gives the uninterrupted run's stress_strain.csv
    byte for byte and the same run.h5 datasets (positions, bonds' states, contacts,
    breakages, observables); the kill is an exception raised from the row callback, in
    process, after the row is written."""
    import shutil

    import numpy as np

    import cdem.experiments.uniaxial3d as u3

    d, _ = run3d
    cfg = tmp_path / "r.yaml"
    cfg.write_text(RESUME_CONFIG)
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    for out in (whole, killed):
        out.mkdir()
        shutil.copyfile(d / "run" / "sample.h5", out / "sample.h5")
    assert runner.invoke(app, ["compress", str(cfg), "-o", str(whole), "-q"]).exit_code == 0
    real = u3.compress3d

    class Kill(Exception):
        pass

    def killing(*args, progress=None, **kw):
        def row(r):
            progress(r)
            if r["step"] == 350:
                raise Kill

        return real(*args, progress=row, **kw)

    monkeypatch.setattr(u3, "compress3d", killing)
    result = runner.invoke(app, ["compress", str(cfg), "-o", str(killed), "-q"])
    assert isinstance(result.exception, Kill)
    assert not (killed / "summary.json").exists() and (killed / "checkpoint.pkl").exists()
    assert pd.read_csv(killed / "stress_strain.csv").step.max() == 350
    monkeypatch.setattr(u3, "compress3d", real)
    result = runner.invoke(app, ["compress", str(cfg), "-o", str(killed), "-q", "--resume"])
    assert result.exit_code == 0, result.output
    assert (killed / "stress_strain.csv").read_bytes() == (whole / "stress_strain.csv").read_bytes()
    with h5py.File(whole / "run.h5") as a, h5py.File(killed / "run.h5") as b:
        for name in ("particles/grains/position/value", "particles/grains/position/step",
                     "connectivity/bond_alive/value", "contacts/rows", "contacts/offset",
                     "breakages/interaction", "breakages/z", "observables/stress_top/value"):
            np.testing.assert_array_equal(a[name][()], b[name][()], err_msg=name)
    s1 = json.loads((whole / "summary.json").read_text())
    s2 = json.loads((killed / "summary.json").read_text())
    assert s1["E_M"] == s2["E_M"] and s1["steps"] == s2["steps"] == 600


def test_a_sample_of_the_other_dimension_is_refused(run3d, tmp_path):
    d, _ = run3d
    cfg2 = tmp_path / "c2.yaml"
    cfg2.write_text("name: two\nsolver: {dt: 0.1}\ncompression: {}\ncohesion: {}\n")
    result = runner.invoke(app, ["compress", str(cfg2), "-o", str(tmp_path / "o"), "-q",
                                 "--sample", str(d / "run" / "sample.h5")])
    assert result.exit_code == 2, result.output
    assert "a 3D sample, and the spec's dimension is 2" in result.output
    assert not (tmp_path / "o").exists()


def test_the_spec_refuses_what_the_packing_refuses():
    """The spec's 3D jamming fraction is the packing's (a spec refused early, not a
    packing that fails late), and the spec names the shapes the packing builds."""
    from cdem.prep.packing3d import GRAIN_SHAPES_3D, SPHERE_JAMMING
    from cdem.spec import SHAPES_3D

    assert JAMMING_3D["sphere"] == SPHERE_JAMMING
    assert set(SHAPES_3D) == set(GRAIN_SHAPES_3D) == set(JAMMING_3D)


def test_a_3d_checkpoint_of_another_engine_layout_is_refused():
    """The 3D kernels index the state without bounds checks, as 2D's: a scene whose
    state another version laid out (here an int-state array one counter short, or bond
    rows of another width) is named by ``Scene3D.layout_problem``, which ``--resume``
    refuses in one line (the run's files untouched: the check comes first)."""
    import numpy as np

    from cdem.scene3d import Scene3D

    s = Scene3D(dt=1e-3)
    a = s.add_sphere(0.5, position=(0.0, 0.0, 0.0))
    b = s.add_sphere(0.5, position=(1.0, 0.0, 0.0))
    from cdem.engine.laws.cohesion import CohesionParams

    s.bond_delaunay(CohesionParams(E=1.0, nu=0.25, sigma_r=5e-3), bodies=[a, b])
    s.step(1)
    assert s.layout_problem() is None
    good = s.engine
    assert "istate" in s.layout_problem(good._replace(istate=good.istate[:-1].copy()))
    bonds = good.bonds._replace(bf=np.zeros((3, 4)))
    assert "bonds" in s.layout_problem(good._replace(bonds=bonds))

    class EarlierScene:   # what a checkpoint of a cdem before the layout unpickles to
        pass

    assert Scene3D.layout_problem(EarlierScene()) == "a scene of an earlier cdem"


def test_resume_of_a_finished_3d_run_draws_its_missing_figure(run3d, tmp_path):
    """A run killed between its summary.json (its finished mark) and its figure: --resume
    runs nothing, says so, and draws the figure, as 2D's (the table and summary
    untouched)."""
    import shutil

    d, cfg = run3d
    out = tmp_path / "copy"
    shutil.copytree(d / "run", out)
    (out / "stress-strain.png").unlink()
    before = {n: (out / n).read_bytes() for n in ("summary.json", "stress_strain.csv")}
    result = runner.invoke(app, ["compress", str(cfg), "-o", str(out), "--resume"])
    assert result.exit_code == 0, result.output
    assert "finished already" in result.output
    assert (out / "stress-strain.png").stat().st_size > 0
    assert before == {n: (out / n).read_bytes() for n in before}
