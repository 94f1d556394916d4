"""The defects of issue 19's audit, reproduced, and the behaviour that replaced them.

Each test runs the real command in a subprocess (exit status, stderr, files) on a small
sample (40 pentagons, packed once). "One line" means one line on stderr and no
traceback; "nothing written" means the directory is as it was.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

CONFIG = """name: r
seed: 3
packing: {n_particles: 40, phi: 0.8}
cohesion: {z: 6.0}
contact: {mu_pp: 0.3, mu_pw: 0.5}
solver: {dt: 0.1, tol: 1.0e-4, max_iter: 200}
compression: {velocity: 2.5e-4, eps_max: 0.05, stop_fraction: 0.0, record_every: 20,
              snapshot_every: 400, checkpoint_every: 400, max_steps: 2400}
"""


def cdem(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "cdem.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def one_line(result):
    """The refusal's message: exactly one line, no traceback."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    return lines[0]


def tree(path: Path) -> dict:
    """Every file below ``path`` with its size and modification time."""
    return {str(p.relative_to(path)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(path.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("reliability")
    (root / "c.yaml").write_text(CONFIG, encoding="utf-8")
    result = cdem("pack", root / "c.yaml", "-o", root / "packed", "-q")
    assert result.returncode == 0, result.stderr
    return root


def start(root, out, *extra):
    return subprocess.Popen([sys.executable, "-m", "cdem.cli", "compress", str(root / "c.yaml"),
                             "--sample", str(root / "packed" / "sample.h5"), "-o", str(out),
                             "-q", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def wait_for(path: Path, timeout=120):
    t0 = time.time()
    while not path.exists():
        assert time.time() - t0 < timeout, f"{path} never appeared"
        time.sleep(0.05)


@pytest.mark.slow  # processes started, killed and resumed
def test_1_a_second_process_on_a_live_run_is_refused_and_the_run_is_intact(root, tmp_path):
    """Defect 1: --resume while the run is alive used to clear run.h5's flags under the
    writer and corrupt the run (61 rows, wrong E_M). Now the second process is refused
    at once (exit 2, one line naming the owner) and the first run's table is the
    uninterrupted run's."""
    ref = tmp_path / "ref"
    assert start(root, ref).wait() == 0
    out = tmp_path / "live"
    first = start(root, out)
    wait_for(out / "checkpoint.pkl")
    # Hold the owner still while the second process tries: on an idle machine the
    # 40-grain run can finish before a second interpreter has started, and a finished
    # run resumes to exit 0 (CI of 2026-12-22). A stopped process keeps its lock.
    os.kill(first.pid, signal.SIGSTOP)
    try:
        assert first.poll() is None, "the first run ended before it could be held"
        second = cdem("compress", root / "c.yaml", "-o", out, "--resume", "-q")
    finally:
        os.kill(first.pid, signal.SIGCONT)
    assert second.returncode == 2
    line = one_line(second)
    assert f"is in use by process {first.pid}" in line, line
    assert first.wait() == 0, first.stderr.read()
    assert (out / "stress_strain.csv").read_bytes() == (ref / "stress_strain.csv").read_bytes()


@pytest.mark.slow  # processes started, killed and resumed
def test_2_two_processes_started_at_once_one_owns_the_run(root, tmp_path):
    """Defect 2: two compress processes on one directory left run.h5 corrupt. Now one
    runs and the other is refused (exit 2), and run.h5 is whole."""
    out = tmp_path / "both"
    procs = [start(root, out) for _ in range(2)]
    codes = sorted(p.wait() for p in procs)
    assert codes == [0, 2], [p.stderr.read() for p in procs]
    with h5py.File(out / "run.h5", "r") as f:
        assert len(f["observables/strain/value"]) > 0
    plot = cdem("plot", out)
    assert plot.returncode == 0, plot.stderr


def test_3_an_alias_bomb_is_refused_at_once(tmp_path):
    """Defect 3: 468 bytes of YAML aliases under ``name`` grew past 2 GB. Now one line,
    under 200 MB and 5 CPU-s (the interpreter's start and cdem's imports take about 1-2;
    the expanded bomb took minutes and gigabytes), nothing written. CPU time, not wall
    time: the check must not depend on what else the machine runs."""
    levels = ["a: &a [" + ", ".join(['"lol"'] * 9) + "]"]
    for k in range(1, 9):
        prev, name = chr(ord("a") + k - 1), chr(ord("a") + k)
        levels.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 9) + "]")
    config = tmp_path / "bomb.yaml"
    config.write_text("\n".join(levels) + "\nname: *i\n", encoding="utf-8")
    before = tree(tmp_path)
    code = ("import resource, subprocess, sys; "
            "r = subprocess.run([sys.executable, '-m', 'cdem.cli', 'pack', sys.argv[1], "
            "'-o', sys.argv[2]], capture_output=True, text=True); "
            "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
            "print(r.returncode, u.ru_utime + u.ru_stime, u.ru_maxrss); "
            "sys.stderr.write(r.stderr)")
    result = subprocess.run([sys.executable, "-c", code, str(config), str(tmp_path / "out")],
                            capture_output=True, text=True, timeout=60)
    status, cpu_seconds, kilobytes = result.stdout.split()
    assert status == "2" and float(cpu_seconds) < 5.0 and int(kilobytes) < 200_000, result.stdout
    assert "aliases" in one_line(result)
    assert tree(tmp_path) == before


def test_4_resume_with_a_changed_key_is_one_line(root, tmp_path):
    """Defect 4: --resume --set cohesion.sigma_r=0.006 gave exit 1 and two tracebacks."""
    out = tmp_path / "changed"
    assert start(root, out, "--set", "compression.max_steps=400").wait() == 0
    before = tree(out)
    result = cdem("compress", root / "c.yaml", "-o", out, "--resume", "--set",
                  "compression.max_steps=400", "--set", "cohesion.sigma_r=0.006", "-q")
    assert result.returncode == 2
    assert "was started with another spec" in one_line(result)
    assert tree(out) == before


@pytest.mark.slow  # processes started, killed and resumed
def test_5_a_run_killed_before_its_first_checkpoint_has_a_way_out(root, tmp_path):
    """Defect 5: neither --resume nor a plain rerun could go on. Now both messages name
    --restart, which starts the run again."""
    out = tmp_path / "early"
    proc = start(root, out, "--set", "compression.checkpoint_every=100000")
    wait_for(out / "run.h5")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    resume = cdem("compress", root / "c.yaml", "-o", out, "--resume", "-q",
                  "--set", "compression.checkpoint_every=100000")
    assert resume.returncode == 2 and "--restart" in one_line(resume)
    again = cdem("compress", root / "c.yaml", "-o", out, "-q",
                 "--set", "compression.checkpoint_every=100000")
    assert again.returncode == 2 and "--restart" in one_line(again)
    restart = cdem("compress", root / "c.yaml", "-o", out, "--restart", "-q",
                   "--set", "compression.checkpoint_every=100000")
    assert restart.returncode == 0, restart.stderr
    assert (out / "summary.json").exists()


def test_6_plot_into_an_unwritable_place_is_one_line(root, tmp_path, monkeypatch):
    """Defect 6: a PermissionError traceback. The check asks the OS (os.access), which
    lets root write anywhere, so the unwritable directory is simulated in-process."""
    from typer.testing import CliRunner

    from cdem.cli import app

    out = tmp_path / "plotted"
    assert start(root, out, "--set", "compression.max_steps=400").wait() == 0
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: (
        False if Path(p) == out and mode & os.W_OK else real_access(p, mode)))
    result = CliRunner().invoke(app, ["plot", str(out)])
    assert result.exit_code == 2 and "cannot be written" in result.stderr, result.output
    assert not (out / "stress-strain.png").with_name(".stress-strain.tmp.png").exists()


def test_7_a_300_character_name_is_refused_before_anything(tmp_path):
    """Defect 7: it packed, then failed with 'File name too long', leaving runs/."""
    config = tmp_path / "long.yaml"
    config.write_text(CONFIG.replace("name: r", "name: " + "x" * 300), encoding="utf-8")
    result = cdem("compress", config, "-q", cwd=tmp_path)
    assert result.returncode == 2
    assert one_line(result).startswith("name: must be at most 100 characters")
    assert not (tmp_path / "runs").exists()


def _damaged_sample(root, tmp_path, how):
    import shutil

    path = tmp_path / f"{how}.h5"
    shutil.copyfile(root / "packed" / "sample.h5", path)
    with h5py.File(path, "r+") as f:
        if how == "nan":
            pos = f["grains/position"][()]
            pos[3, 0] = np.nan
            f["grains/position"][...] = pos
        elif how == "nopairs":
            del f["network/pairs"]
    return path


def test_8_a_sample_with_nan_positions_is_refused_before_it_is_copied(root, tmp_path):
    """Defect 8: a ValueError traceback, after sample.h5 had been copied."""
    bad = _damaged_sample(root, tmp_path, "nan")
    out = tmp_path / "nan"
    result = cdem("compress", root / "c.yaml", "--sample", bad, "-o", out, "-q")
    assert result.returncode == 2
    assert "NaN" in one_line(result)
    assert not out.exists()


def test_9_pack_into_a_finished_run_is_refused(root, tmp_path):
    """Defect 9: `cdem pack` silently replaced sample.h5 beside the old run."""
    out = tmp_path / "finished"
    assert start(root, out, "--set", "compression.max_steps=400").wait() == 0
    before = tree(out)
    result = cdem("pack", root / "c.yaml", "-o", out, "-q")
    assert result.returncode == 2 and "holds a compression run" in one_line(result)
    assert tree(out) == before


def test_10_a_sample_without_its_pairs_is_refused(root, tmp_path):
    """Defect 10: it ran with no cohesion and exit 0, summary.json still saying 262
    pairs."""
    bad = _damaged_sample(root, tmp_path, "nopairs")
    out = tmp_path / "nopairs"
    result = cdem("compress", root / "c.yaml", "--sample", bad, "-o", out, "-q")
    assert result.returncode == 2 and "no cohesive network" in one_line(result)
    assert not out.exists()


@pytest.mark.slow  # processes started, killed and resumed
def test_11_stale_temporaries_go_and_sweeps_complete_their_figures(root, tmp_path):
    """Defect 11: a killed checkpoint write left .checkpoint.pkl.<pid>.tmp for good; a
    sweep run killed between summary.json and its figure never got the figure."""
    import yaml

    out = tmp_path / "stale"
    out.mkdir()
    (out / ".checkpoint.pkl.12345.tmp").write_bytes(b"half")
    assert start(root, out, "--set", "compression.max_steps=400").wait() == 0
    assert not (out / ".checkpoint.pkl.12345.tmp").exists()
    sweep = tmp_path / "s.yaml"
    base = yaml.safe_load(CONFIG)
    base["compression"]["max_steps"] = 400
    sweep.write_text(yaml.safe_dump({"name": "s", "base": base,
                                     "grid": {"cohesion.sigma_r": [5e-3]}}), encoding="utf-8")
    done = tmp_path / "sweep"
    assert cdem("sweep", sweep, "-o", done, "--workers", "1", "-q").returncode == 0
    (figure,) = done.glob("runs/*/stress-strain.png")
    figure.unlink()
    assert cdem("sweep", sweep, "-o", done, "--workers", "1", "-q").returncode == 0
    assert figure.exists()


def test_11_usage_errors_are_one_line():
    """Defect 11: Typer's own usage errors came as a boxed panel."""
    for args in (("sweep", "x.yaml", "--workers", "0"), ("compress", "--bogus")):
        result = cdem(*args)
        assert result.returncode == 2
        assert one_line(result).startswith("cdem ")


def test_11_a_sample_of_other_packing_settings_is_named(root, tmp_path):
    """Defect 11: a 100-grain sample was accepted by a 500-grain config without a word;
    now a warning line names the difference (the sample's grains are used)."""
    config = tmp_path / "other.yaml"
    config.write_text(CONFIG.replace("n_particles: 40", "n_particles: 500"), encoding="utf-8")
    result = cdem("compress", config, "--sample", root / "packed" / "sample.h5", "-o",
                  tmp_path / "other", "-q", "--set", "compression.max_steps=200")
    assert result.returncode == 0, result.stderr
    assert "packing.n_particles 40 (spec: 500)" in result.stderr


@pytest.mark.slow  # processes started, killed and resumed
def test_a_run_killed_after_its_last_checkpoint_and_snapshot_resumes(root, tmp_path):
    """Found by scripts/stress_concurrency.py: killed after the last step's checkpoint
    and final snapshot, but before its summary, a resume wrote that snapshot again and
    failed (exit 1, 'snapshot step 2400 is not after the last one written'). Now it
    finishes with the uninterrupted table."""
    out = tmp_path / "last"
    # max_steps 2400: a checkpoint at the last step, and a final snapshot (not a
    # multiple of snapshot_every) after it
    snap = ("--set", "compression.snapshot_every=700")
    assert start(root, out, *snap).wait() == 0
    table = (out / "stress_strain.csv").read_bytes()
    (out / "summary.json").unlink()  # as if killed before the summary
    result = cdem("compress", root / "c.yaml", "-o", out, "--resume", "-q", *snap)
    assert result.returncode == 0, result.stderr
    assert (out / "stress_strain.csv").read_bytes() == table
