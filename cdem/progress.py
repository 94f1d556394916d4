"""Progress reporting of long phases: a bar on a terminal, one line per phase in a log."""

from __future__ import annotations

import sys
import time


class Progress:
    """``start(phase, total)``, ``update(done, text)``, ``done()``.

    On a terminal (``stream.isatty()``) a bar is redrawn at most every
    :attr:`interval` seconds; otherwise only the end of each phase is printed.
    ``quiet`` prints nothing.
    """

    interval = 0.2

    def __init__(self, quiet: bool = False, stream=None):
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.phase, self.total, self.last, self.text = "", 1, 0.0, ""
        self.t0 = time.perf_counter()

    def start(self, phase: str, total: int) -> None:
        self.phase, self.total, self.text = phase, max(int(total), 1), ""
        self.t0 = self.last = time.perf_counter()
        self.count = 0

    def update(self, done: int, text: str = "") -> None:
        self.count, self.text = done, text
        if self.quiet or not self.tty:
            return
        now = time.perf_counter()
        if now - self.last < self.interval:
            return
        self.last = now
        frac = min(done / self.total, 1.0)
        bar = "#" * int(30 * frac)
        elapsed = now - self.t0
        eta = elapsed * (1.0 - frac) / frac if frac > 0 else float("nan")
        self.stream.write(f"\r{self.phase:>9} [{bar:<30}] {100 * frac:5.1f}% {text}  "
                          f"{elapsed:6.1f} s, ~{eta:5.0f} s left ")
        self.stream.flush()

    def done(self) -> None:
        if self.quiet:
            return
        elapsed = time.perf_counter() - self.t0
        end = "\r" if self.tty else ""
        self.stream.write(f"{end}{self.phase:>9}: done in {elapsed:.1f} s, {self.count} steps "
                          f"{self.text}".rstrip() + " " * 20 * self.tty + "\n")
        self.stream.flush()

    def message(self, text: str) -> None:
        if not self.quiet:
            self.stream.write(text + "\n")
            self.stream.flush()
