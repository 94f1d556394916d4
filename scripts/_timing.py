"""A wall clock readable inside compiled code, for the benchmarks' phase timings.

``CDEM_CLOCK=cpu`` reads the thread's CPU time instead (for comparisons on a machine
other processes share: the time the thread ran, not the time it waited)."""

import os
import time

from numba import njit, objmode

CPU = os.environ.get("CDEM_CLOCK") == "cpu"


@njit
def clock():
    """``time.perf_counter()`` (or the thread's CPU time, ``CDEM_CLOCK=cpu``) through
    objmode (about a microsecond per read)."""
    with objmode(t="f8"):
        t = time.thread_time() if CPU else time.perf_counter()
    return t
