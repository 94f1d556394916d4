"""The compiled engine: every ``@njit`` kernel of cdem, nothing else.

- :mod:`.layout`: the named state groups, their columns, parameter and counter indices;
- :mod:`.arrays`: the state's allocation;
- :mod:`.step`: the time loop (predict, cohesion, detect, solve, update) in chunks;
- :mod:`.detect`: broad phase, narrow phase, pair bookkeeping, the contact rows;
- :mod:`.laws`: the contact law (row target, local solve) and the cohesion law (force,
  breakage, damping, and the interaction constants);
- :mod:`.solve`: Delassus blocks, Gauss-Seidel sweeps, the Coulomb residual, the watch;
- :mod:`.order`: the seeded Gauss-Seidel block order.

Numba's on-disk cache (``cache=True``) checks only the source file of each cached
function, not the modules whose constants and callees were compiled into it: after a
change to ``layout.py`` alone, a cached ``step.run_chunk`` would keep the old column
layout. So the first import of this package hashes every engine source file and, when
the hash differs from the one stored beside the cache, drops the cached kernels of the
package before anything compiles.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_ENGINE = Path(__file__).resolve().parent
_PACKAGE = _ENGINE.parent  # the cdem/ folder
_STAMP = _PACKAGE / "__pycache__" / "numba-kernels.sha256"


def _sources_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(_ENGINE.rglob("*.py")):
        digest.update(str(path.relative_to(_ENGINE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _drop_stale_cache() -> None:
    try:
        current = _sources_hash()
        if _STAMP.exists() and _STAMP.read_text() == current:
            return
        for cached in list(_PACKAGE.rglob("*.nbi")) + list(_PACKAGE.rglob("*.nbc")):
            try:
                cached.unlink()
            except FileNotFoundError:
                pass  # another process dropped it first
        _STAMP.parent.mkdir(exist_ok=True)
        tmp = _STAMP.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(current)
        tmp.replace(_STAMP)
    except OSError:
        pass  # read-only install: Numba then falls back to compiling in memory


_drop_stale_cache()

# Threads of the parallel (prange) kernels: 1 unless CDEM_THREADS says otherwise. On a
# machine whose cores are busy with other processes (a sweep's workers, a benchmark),
# Numba's parallel regions wait for descheduled threads: measured 14.5 ms instead of
# 1.8 ms per step on a 200-grain compression with one of 2 cores taken.
THREADS_ENV = "CDEM_THREADS"


# Numba picks the first threading layer it can load, TBB before OpenMP. A Debian machine
# that has libtbb12 (pulled in by ParaView or YADE) then gets TBB, whose parallel
# region cost 185 us a call here against 3.7 us for OpenMP and 39 us for Numba's own
# workqueue (a 1000-element prange sum on 2 threads, 2026-12-24): the narrow-phase test
# on two threads went from 0.1 s to 34 s per 50 steps. So OpenMP comes first, then the
# workqueue; a user's NUMBA_THREADING_LAYER or NUMBA_THREADING_LAYER_PRIORITY wins.
LAYER_PRIORITY = ["omp", "workqueue", "tbb"]


def configured_threads() -> int:
    """The threads CDEM_THREADS asks for (1 when unset or not an integer), at most
    Numba's pool (NUMBA_NUM_THREADS, by default the cores)."""
    import numba

    try:
        n = int(os.environ.get(THREADS_ENV, "1"))
    except ValueError:
        n = 1
    return max(1, min(n, numba.config.NUMBA_NUM_THREADS))


def use_configured_threads() -> None:
    """Give the calling thread the CDEM_THREADS count. Numba's count is per thread: a
    thread other than the one that imported cdem starts at NUMBA_NUM_THREADS whatever
    CDEM_THREADS says, and ``Scene.step`` steps with the calling thread's count. A sweep's
    and a calibration's tasks run in Dask's worker threads, so each task calls this
    first: without it every run of a two-worker sweep stepped on two threads, four
    threads on two cores (found 2026-12-24: 65 instead of about 480 steps a second per
    worker on the benchmark)."""
    import numba

    n = configured_threads()
    if numba.get_num_threads() != n:
        numba.set_num_threads(n)


def _set_threads() -> None:
    import numba

    if not ({"NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY"} & set(os.environ)):
        # through the environment: Numba re-reads its config from it when it compiles
        os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = " ".join(LAYER_PRIORITY)
        numba.config.THREADING_LAYER_PRIORITY = list(LAYER_PRIORITY)
    use_configured_threads()


_set_threads()
