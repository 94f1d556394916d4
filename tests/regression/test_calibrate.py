"""`cdem calibrate` end to end on 40-grain compressions (a few seconds a run).

One calibration runs to convergence (E_M and the peak within 10 %, free E and sigma_r,
two replicates: the first step meets them); its calibrated.yaml compresses to the
numbers of its own run, and its figure draws. A second, identical calibration is killed
(SIGKILL to its process group: the driver and its Dask workers) once its first round is
recorded, then resumed: its calibration.csv has the same rows as the one never killed.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

# Twenty 40-grain compressions and a killed run: about 2.5 minutes, in the slow suite (CI runs
# it); the calibration's logic is also in tests/unit/test_calibrate.py.
pytestmark = pytest.mark.slow

BASE = {"name": "tinycal", "seed": 1, "packing": {"n_particles": 40, "phi": 0.75},
        "cohesion": {}, "compression": {"velocity": 2.5e-4, "eps_max": 0.015,
                                        "stop_fraction": 0.3, "max_steps": 20000,
                                        "record_every": 20, "snapshot_every": 500,
                                        "checkpoint_every": 500}}
# The start (E 1, sigma_r 5e-3) gives E_M 1.29 and a peak of 4.9e-3 (means over seeds 1
# and 2): both keys must move.
ARGS = ["--target", "E_M=2.0", "--target", "peak_stress=0.007",
        "--free", "cohesion.E,cohesion.sigma_r", "--tol", "0.1", "--replicates", "2",
        "--workers", "2"]
TIMING = ("wall_time_s", "cpu_time_s", "run_wall_time_s", "steps_per_second", "timing_s.")


def cdem(*args, timeout=300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER_ADDRESS"}
    return subprocess.run([sys.executable, "-m", "cdem.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env)


def metric_rows(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path)
    return df[[c for c in df.columns if not c.startswith(TIMING)]]


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    root = tmp_path_factory.mktemp("calibrate")
    config = root / "tiny.yaml"
    config.write_text(yaml.safe_dump(BASE), encoding="utf-8")
    out = root / "whole"
    result = cdem("calibrate", config, *ARGS, "-o", out)
    return config, out, result


def test_a_calibration_converges_and_writes_its_outputs(whole, tmp_path):
    config, out, result = whole
    assert result.returncode == 0, result.stderr
    assert "converged" in result.stderr and "[1/20 runs]" in result.stderr
    for name in ("calibration.csv", "calibrated.yaml", "report.md", "calibration.png",
                 "calibration.json"):
        assert (out / name).is_file(), name
    df = pd.read_csv(out / "calibration.csv")
    assert list(df.columns[:10]) == ["run_id", "status", "round", "point", "kind",
                                     "cohesion.E", "cohesion.sigma_r", "seed", "E_M",
                                     "peak_stress"]
    assert {"nu_M", "peak_strain", "final_broken_fraction", "config_hash"} <= set(df.columns)
    assert (df.status == "ok").all() and (df.run_id == df.config_hash).all()
    assert all(sorted(g.seed) == [1, 2] for _, g in df.groupby("point"))
    state = json.loads((out / "calibration.json").read_text())
    best = df[df.point == state["outcome"]["best"]]
    assert abs(best.E_M.mean() / 2.0 - 1) <= 0.1
    assert abs(best.peak_stress.mean() / 0.007 - 1) <= 0.1
    # calibrated.yaml is the run of seed 1 at the best point: the same spec, the same numbers
    run = cdem("compress", out / "calibrated.yaml", "-o", tmp_path / "again", "-q")
    assert run.returncode == 0, run.stderr
    summary = json.loads((tmp_path / "again" / "summary.json").read_text())
    row = best[best.seed == 1].iloc[0]
    assert summary["config_hash"] == row.run_id
    assert summary["E_M"] == row.E_M and summary["peak_stress"] == row.peak_stress
    figure = cdem("plot", out, "--kind", "calibration", "-o", tmp_path / "c.png")
    assert figure.returncode == 0 and (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"


def test_every_target_metric_is_a_number_of_a_real_summary(whole):
    from cdem.calibrate import BOOKKEEPING, TARGET_METRICS

    _, out, _ = whole
    summary = json.loads(next((out / "runs").glob("*/summary.json")).read_text())
    numbers = {k for k, v in summary.items() if isinstance(v, (int, float))
               and not isinstance(v, bool)}
    assert set(TARGET_METRICS) <= numbers | {"nu_M", "nu_M_r2"}  # null at 40 grains
    assert numbers <= set(TARGET_METRICS) | set(BOOKKEEPING)


def test_a_killed_calibration_resumes_to_the_same_rows(whole, tmp_path):
    config, done, result = whole
    assert result.returncode == 0, result.stderr
    out = tmp_path / "killed"
    out.mkdir()
    shutil.copytree(done / "samples", out / "samples")  # the packings: no need to pack again
    env = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER_ADDRESS"}
    proc = subprocess.Popen([sys.executable, "-m", "cdem.cli", "calibrate", str(config),
                             *ARGS, "-o", str(out), "-q"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True, env=env)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            table = out / "calibration.csv"
            if table.is_file() and len(pd.read_csv(table)) >= 2:  # the first round is in
                break
            time.sleep(0.1)
        assert proc.poll() is None, "finished before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers, mid-round
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    killed_rows = len(pd.read_csv(out / "calibration.csv"))
    assert killed_rows < len(pd.read_csv(done / "calibration.csv"))
    refused = cdem("calibrate", config, *ARGS, "-o", out)  # without --resume
    assert refused.returncode == 2 and "holds a calibration already" in refused.stderr
    resumed = cdem("calibrate", config, *ARGS, "-o", out, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(metric_rows(out / "calibration.csv"),
                                  metric_rows(done / "calibration.csv"), check_exact=True)
