"""A wall clock readable inside compiled code, for the benchmarks' phase timings."""

import time

from numba import njit, objmode


@njit
def clock():
    """``time.perf_counter()`` through objmode (about a microsecond per read)."""
    with objmode(t="f8"):
        t = time.perf_counter()
    return t
