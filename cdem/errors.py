"""The errors cdem raises, in one place.

- :class:`SpecError`: bad input (a config, an option, a file); ``lines`` holds one
  ``path.to.key: message (got value)`` each. The command line exits with status 2.
- :class:`RunError`: a run that failed (a packing target that cannot be reached, an
  instability). Exit status 1.
- :class:`InstabilityError`: a compression that blew up (the message says when and
  where); the recorded rows and snapshots stay.
- :class:`PackingError`: the packing's target cannot be reached; ``phi`` is what was.
"""

from __future__ import annotations

from collections.abc import Iterable


class SpecError(ValueError):
    """Invalid experiment spec: ``lines`` has one ``path.to.key: message (got value)`` each."""

    def __init__(self, lines: Iterable[str]):
        self.lines: list[str] = list(lines)
        super().__init__("\n".join(self.lines))


class RunError(RuntimeError):
    """A run that failed (the target was not reached, an instability...)."""


class InstabilityError(RuntimeError):
    """The run blew up; the message says when and where."""


class PackingError(RuntimeError):
    """The target cannot be reached; ``phi`` is the solid fraction reached."""

    def __init__(self, message: str, phi: float):
        super().__init__(message)
        self.phi = phi
