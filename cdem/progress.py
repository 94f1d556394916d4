"""Progress reporting of long phases: a ``rich`` bar on a terminal, one line per phase in
a log (or when the output is not a terminal), nothing when quiet.

The time left is estimated from measured steps only: the first update of a phase (which
may include compiling the kernels) is its baseline, and the rate is taken over the steps
after it. The first phase of a process that must compile the kernels says so before it
starts and says how long the compilation took once it is done (numba then caches them:
later runs load them in about a second).
"""

from __future__ import annotations

import sys
import time

from rich.console import Console
from rich.progress import BarColumn, ProgressColumn, TaskProgressColumn, TextColumn
from rich.progress import Progress as RichProgress
from rich.table import Column
from rich.text import Text

from cdem.engine.step import kernels_state


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class _TimesColumn(ProgressColumn):
    """``elapsed, ~left`` from the task's ``elapsed`` and ``left`` fields."""

    def render(self, task) -> Text:
        left = task.fields.get("left")
        rest = "estimating" if left is None else f"~{_clock(left)} left"
        return Text(f"{_clock(task.fields.get('elapsed', 0.0))}, {rest}", no_wrap=True)


class Progress:
    """``start(phase, total)``, ``update(done, text, total=None)``, ``done()``,
    ``message(text)``.

    On a terminal (``stream.isatty()``) a ``rich`` bar is drawn and refreshed a few
    times a second; it is replaced by the phase's one-line summary when the phase ends.
    Otherwise only the summary lines are printed. ``quiet`` prints nothing. ``update``
    may move the expected end (``total``): a compression's bar runs to the step where
    it is expected to stop.
    """

    refresh_per_second = 5

    def __init__(self, quiet: bool = False, stream=None):
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.phase, self.total, self.count, self.text = "", 1, 0, ""
        self.t0 = time.perf_counter()
        self._bar = self._task = None
        self._base = None  # (time, done) of the phase's first update
        self._compiling = None  # start of a phase that may compile; False once settled

    # -- phases --------------------------------------------------------------------------

    def start(self, phase: str, total: int) -> None:
        self.phase, self.total, self.text, self.count = phase, max(int(total), 1), "", 0
        self.t0 = time.perf_counter()
        self._base = None
        state = kernels_state()
        if state in ("compile", "cached") and self._compiling is None:
            if state == "compile":
                self.message("compiling the kernels (the first run only: numba caches "
                             "them; one to three minutes) ...")
            self._compiling = self.t0
        if self.quiet or not self.tty:
            return
        text = TextColumn("{task.fields[text]}",  # last, cut to the terminal's width
                          table_column=Column(no_wrap=True, overflow="ellipsis"))
        self._bar = RichProgress(TextColumn("{task.description:>9}"), BarColumn(20),
                                 TaskProgressColumn(),
                                 _TimesColumn(table_column=Column(no_wrap=True, min_width=22)),
                                 text,
                                 console=Console(file=self.stream), transient=True,
                                 refresh_per_second=self.refresh_per_second)
        self._bar.start()
        self._task = self._bar.add_task(phase, total=self.total, text="", elapsed=0.0,
                                        left=None)

    def update(self, done: int, text: str = "", total: int | None = None) -> None:
        """``done`` steps of the phase so far, ``text`` the current state in a few
        words, ``total`` the expected end in steps when it has moved."""
        now = time.perf_counter()
        self.count, self.text = int(done), text
        if total is not None:
            self.total = max(int(total), 1)
        self._report_compiled(now)
        if self._base is None:
            self._base = (now, self.count)
        if self._bar is not None:
            self._bar.update(self._task, completed=min(self.count, self.total),
                             total=self.total, text=text, elapsed=now - self.t0,
                             left=self.left(now))

    def left(self, now: float | None = None) -> float | None:
        """Seconds left to the expected end at the rate measured since the phase's first
        update; None before two updates."""
        now = time.perf_counter() if now is None else now
        if self._base is None or self.count <= self._base[1] or now <= self._base[0]:
            return None
        rate = (self.count - self._base[1]) / (now - self._base[0])
        return max(self.total - self.count, 0) / rate

    def done(self) -> None:
        now = time.perf_counter()
        self._report_compiled(now)
        if self._bar is not None:
            self._bar.stop()
            self._bar = self._task = None
        if not self.quiet:
            self.stream.write(f"{self.phase:>9}: done in {now - self.t0:.1f} s, "
                              f"{self.count} steps {self.text}".rstrip() + "\n")
            self.stream.flush()

    def message(self, text: str) -> None:
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.console.print(text, markup=False, highlight=False, soft_wrap=True)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def _report_compiled(self, now: float) -> None:
        """Once the kernels are ready: how long compiling them took, if they were
        compiled (not loaded from the cache)."""
        if not self._compiling:
            return
        state = kernels_state()
        if state == "compiled":
            self.message(f"kernels compiled in {now - self._compiling:.0f} s")
        if state in ("compiled", "loaded"):
            self._compiling = False  # settled: never again for this Progress
