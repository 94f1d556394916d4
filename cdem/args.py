"""Checks of the arguments of the Python API: ``ValueError`` naming the argument and the
value, as ``name: must be ... (got value)``."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

_UNSET = object()


def finite_vector(name, value, size):
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (size,):
        raise ValueError(f"{name}: expected {size} numbers (got {value!r})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite (got {value!r})")
    return arr


def finite_scalar(name, value):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number (got {value!r})") from None
    if not math.isfinite(x):
        raise ValueError(f"{name}: must be finite (got {value!r})")
    return x


def positive(name, value):
    x = finite_scalar(name, value)
    if x <= 0.0:
        raise ValueError(f"{name}: must be > 0 (got {value!r})")
    return x


def nonnegative(name, value):
    x = finite_scalar(name, value)
    if x < 0.0:
        raise ValueError(f"{name}: must be >= 0 (got {value!r})")
    return x


def check_fields(params, declared) -> None:
    """Check every field of the frozen dataclass ``params`` against its :class:`Bound` in
    ``declared`` (name -> Bound), in field order, and store the checked value."""
    for f in fields(params):
        object.__setattr__(params, f.name, declared[f.name].check(f.name, getattr(params, f.name)))


@dataclass(frozen=True)
class Bound:
    """A parameter's allowed values, declared once (issue 25): the Python API checks an
    argument with :meth:`check` (``name: must be ... (got value)``), and the YAML's
    pydantic field is made by :meth:`field`, with the same limits.

    ``gt``, ``ge``, ``lt``, ``le``: the limits (None: none); ``integer``: a whole
    number; ``optional``: None is allowed (and means what the description says);
    ``what``: a word the API's message puts before "must" (``mu: friction must be >=
    0``); ``rule``: the API's message instead of the limits' own (``1 or 2 in 2D``).
    ``default`` and ``description`` are the API's and the YAML's unless a field is
    given others.
    """

    default: Any
    description: str
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    integer: bool = False
    optional: bool = False
    what: str = ""
    rule: str | None = None

    def text(self) -> str:
        """The limits as the API's messages say them: ``>= 0``, ``in (-1, 0.5)``."""
        if self.rule is not None:
            return self.rule
        low = (f"({self.gt:g}" if self.gt is not None
               else f"[{self.ge:g}" if self.ge is not None else None)
        high = (f"{self.lt:g})" if self.lt is not None
                else f"{self.le:g}]" if self.le is not None else None)
        if low is not None and high is not None:
            return f"in {low}, {high}"
        if low is not None:
            return (">" if low[0] == "(" else ">=") + " " + low[1:]
        if high is not None:
            return ("<" if high[-1] == ")" else "<=") + " " + high[:-1]
        return "finite"

    def allows(self, x) -> bool:
        return ((self.gt is None or x > self.gt) and (self.ge is None or x >= self.ge)
                and (self.lt is None or x < self.lt) and (self.le is None or x <= self.le))

    def check(self, name, value):
        """``value`` as a float (an int when ``integer``), or ``ValueError`` naming
        ``name``."""
        if value is None and self.optional:
            return None
        what = f"{self.what} " if self.what else ""
        if self.integer:
            ok = (not isinstance(value, (bool, np.bool_))
                  and isinstance(value, (int, np.integer, float, np.floating))
                  and float(value).is_integer() and self.allows(value))
            if not ok:
                raise ValueError(f"{name}: {what}must be {self.text()} (got {value!r})")
            return int(value)
        x = finite_scalar(name, value)
        if not self.allows(x):
            raise ValueError(f"{name}: {what}must be {self.text()} (got {value!r})")
        return x

    def field(self, default=_UNSET, description=None, **extra):
        """The pydantic ``Field`` of a YAML key holding this parameter."""
        from pydantic import Field

        limits = {k: getattr(self, k) for k in ("gt", "ge", "lt", "le")
                  if getattr(self, k) is not None}
        if not self.integer:
            limits["allow_inf_nan"] = False
        return Field(self.default if default is _UNSET else default,
                     description=self.description if description is None else description,
                     **limits, **extra)
