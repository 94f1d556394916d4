"""Serial and parallel twins of one kernel, each with its own entry in Numba's cache.

A factory ``_make_x(parallel)`` returns ``njit(parallel=parallel)(x)``. Numba names a
cached kernel by its module, qualified name and line and keys it by its code and closure
cells, not by its options: when ``parallel`` appears only in the decorator, the twins
share one entry, and a process loads whichever compiled first (a threaded run could step
with the serial code, or the reverse). :func:`njit_twin` gives the parallel twin its own
name, so each loads its own code.
"""

from __future__ import annotations

from numba import njit


def njit_twin(parallel: bool, **options):
    """``njit(cache=True, parallel=parallel, **options)`` under a name of its own for the
    parallel twin (``<qualname>_parallel``)."""

    def wrap(fn):
        if parallel:
            fn.__qualname__ += "_parallel"
        return njit(cache=True, parallel=parallel, **options)(fn)

    return wrap
