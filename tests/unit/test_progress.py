"""Progress: the time left from measured steps only, the compile message once, and the
bar as a terminal shows it (a run driven in a pseudo-terminal)."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import time

import pytest

import cdem.progress as progress_module
from cdem.progress import Progress

CONFIG = """name: pty
seed: 3
packing: {n_particles: 60, phi: 0.8}
cohesion: {z: 6.0}
compression: {velocity: 2.5e-4, eps_max: 0.01, stop_fraction: 0.0, record_every: 20,
              snapshot_every: 2000, checkpoint_every: 4000, max_steps: 100000}
"""


class _Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_time_left_comes_from_the_steps_after_the_first_update(monkeypatch):
    clock = _Clock()
    monkeypatch.setattr(progress_module.time, "perf_counter", clock)
    monkeypatch.setattr(progress_module, "kernels_state", lambda: "loaded")
    p = Progress(stream=io.StringIO())
    p.start("compress", 1000)
    clock.now += 90.0  # the first chunk, compiling included
    p.update(10)
    assert p.left() is None  # one update: nothing measured yet
    clock.now += 1.0
    p.update(110)
    assert p.left() == pytest.approx((1000 - 110) / 100.0)  # 100 steps/s since update 1
    p.update(110, total=510)  # the expected end moved
    assert p.left() == pytest.approx(4.0)


def test_the_compile_message_is_printed_once_with_its_duration(monkeypatch):
    clock = _Clock()
    states = iter(["compile", "compile", "compiled", "compiled", "compiled"])
    monkeypatch.setattr(progress_module.time, "perf_counter", clock)
    monkeypatch.setattr(progress_module, "kernels_state", lambda: next(states))
    out = io.StringIO()
    p = Progress(stream=out)
    p.start("deposit", 100)  # compile: announced
    clock.now += 42.0
    p.update(5)  # still compiling ... then compiled
    p.update(6)
    p.done()
    p.start("compress", 100)  # compiled already: nothing more
    p.done()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("compiling the kernels")
    assert lines[1] == "kernels compiled in 42 s"
    assert sum("compil" in line for line in lines) == 2


def test_a_log_gets_one_line_per_phase(monkeypatch):
    monkeypatch.setattr(progress_module, "kernels_state", lambda: "loaded")
    out = io.StringIO()
    p = Progress(stream=out)
    p.start("compress", 100)
    for k in range(1, 101):
        p.update(k, "strain 1e-3")
    p.done()
    assert out.getvalue().count("\n") == 1
    assert out.getvalue().startswith(" compress: done in ")


def _terminal_frames(raw: bytes) -> list[str]:
    """What a terminal shows, frame by frame: the output split at carriage returns and
    newlines, ANSI escapes removed, blank frames dropped."""
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", raw.decode("utf-8", "replace"))
    return [f.strip() for f in re.split(r"[\r\n]+", text) if f.strip()]


def test_a_run_in_a_terminal_ends_its_bar_at_the_expected_end(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text(CONFIG, encoding="utf-8")
    master, slave = os.openpty()
    env = {**os.environ, "COLUMNS": "150", "LINES": "40", "TERM": "xterm-256color"}
    env.pop("NO_COLOR", None)
    proc = subprocess.Popen([sys.executable, "-m", "cdem.cli", "compress", str(config),
                             "-o", str(tmp_path / "run")], stdin=slave, stdout=slave,
                            stderr=slave, env=env, close_fds=True)
    os.close(slave)
    raw = bytearray()
    deadline = time.time() + 600
    while time.time() < deadline:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # EIO: the child closed the terminal
            break
        if not chunk:
            break
        raw += chunk
    os.close(master)
    assert proc.wait(timeout=60) == 0, bytes(raw[-2000:])
    frames = _terminal_frames(bytes(raw))
    bars = [f for f in frames if f.startswith("compress") and "%" in f]
    assert bars, frames[-10:]
    # the bar's last line: complete, at the stop the run was heading for, with its times
    assert re.search(r"\b100%", bars[-1]) and "(to eps_max)" in bars[-1], bars[-1]
    assert re.search(r"\d+:\d\d, (~\d+:\d\d left|estimating)", bars[-1]), bars[-1]
    done = [f for f in frames if f.startswith("compress: done in")]
    assert len(done) == 1 and frames.index(done[0]) > frames.index(bars[-1])
    assert any(f.startswith("run: ") for f in frames[frames.index(done[0]):])
