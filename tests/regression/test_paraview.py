"""ParaView opens a run: ``scripts/paraview_check.py`` under ParaView's own Python
(Debian's ``python3-paraview``) on a virtual display, with each of its three XDMF
readers, on a small 2D and a small 3D run, and draws the picture; skipped where
ParaView or Xvfb is not installed (``.ci/run`` installs them where it can)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

CONFIGS = {
    2: """name: pv2
seed: 3
packing: {n_particles: 40, phi: 0.8}
cohesion: {z: 6.0}
compression: {velocity: 2.5e-4, eps_max: 0.05, stop_fraction: 0.0, record_every: 20,
              snapshot_every: 300, checkpoint_every: 600, max_steps: 1200}
""",
    3: """name: pv3
dimension: 3
seed: 1
packing: {n_particles: 60, shape: sphere, phi: 0.5, aspect_ratio: 1.5}
cohesion: {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, section: diameter}
compression: {velocity: 2.0e-4, eps_max: 0.02, stop_fraction: 0.0, record_every: 50,
              snapshot_every: 300, max_steps: 900}
""",
}


@pytest.fixture(scope="module")
def display():
    if not (shutil.which("pvpython") and shutil.which("Xvfb")):
        pytest.skip("ParaView (pvpython) or Xvfb is not installed")
    number = 60 + os.getpid() % 30
    server = subprocess.Popen(["Xvfb", f":{number}", "-screen", "0", "1600x1600x24", "+iglx"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(2.0)
    yield {**os.environ, "DISPLAY": f":{number}", "MESA_GL_VERSION_OVERRIDE": "3.3",
           "LIBGL_ALWAYS_SOFTWARE": "1"}
    server.terminate()


@pytest.mark.parametrize("dim", [2, 3])
def test_paraview_opens_the_run_with_every_reader_and_draws_it(dim, display, tmp_path):
    """Every reader gives every time step and the blocks with their cell counts (the
    script's checks); the picture is written and is not blank (a rendered sample has
    several hundred distinct colours; an empty view has one or two). Debian's ParaView
    fails to get a GLX context now and then under Xvfb (SIGABRT before any output): one
    retry."""
    from cdem import api
    from cdem.spec import load_spec

    config = tmp_path / "c.yaml"
    config.write_text(CONFIGS[dim], encoding="utf-8")
    out = api.compress(load_spec(config), out=tmp_path / "run", quiet=True)
    picture = tmp_path / "pv.png"
    for _ in range(2):
        done = subprocess.run(["pvpython", str(ROOT / "scripts" / "paraview_check.py"),
                               str(out), "--screenshot", str(picture)], env=display,
                              capture_output=True, text=True, timeout=600)
        if done.returncode == 0 or "ok" in done.stdout:
            break
    lines = done.stdout.strip().splitlines()
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert json.loads(lines[-1]) == {"Xdmf3ReaderS": True, "Xdmf3ReaderT": True,
                                     "XDMFReader": True}
    from matplotlib.image import imread

    image = imread(picture)
    colours = {tuple(p) for p in (image[::4, ::4, :3] * 255).astype(int).reshape(-1, 3)}
    assert len(colours) > 100
