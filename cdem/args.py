"""Checks of the arguments of the Python API: ``ValueError`` naming the argument and the
value, as ``name: must be ... (got value)``."""

from __future__ import annotations

import math

import numpy as np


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
