"""A sweep's tasks step with CDEM_THREADS's count in Dask's worker threads.

Numba's thread count is per thread: a thread other than the one that imported cdem
starts at NUMBA_NUM_THREADS (the cores), and ``Scene.step`` steps with the calling
thread's count. Before the fix every run of a two-worker sweep stepped on two threads
(four threads on two cores, 65 instead of about 480 benchmark steps a second per worker).
"""

import threading

import numba
import pytest

from cdem.engine import configured_threads, use_configured_threads
from cdem.sweep import pack_task, run_task


def _in_new_thread(fn):
    seen = {}

    def body():
        seen["before"] = numba.get_num_threads()
        fn()
        seen["after"] = numba.get_num_threads()

    t = threading.Thread(target=body)
    t.start()
    t.join()
    return seen


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS == configured_threads(),
                    reason="a new thread's default already is CDEM_THREADS's count")
@pytest.mark.parametrize("task", ["run", "pack", "direct"])
def test_task_threads(task, tmp_path):
    if task == "run":  # a failed packing: the task returns before any work
        seen = _in_new_thread(lambda: run_task({}, str(tmp_path / "r"),
                                               {"ok": False, "error": "x"}))
    elif task == "pack":  # a sample already there: the task returns before any work
        (tmp_path / "sample.h5").write_bytes(b"")
        seen = _in_new_thread(lambda: pack_task({}, str(tmp_path / "sample.h5")))
    else:
        seen = _in_new_thread(use_configured_threads)
    assert seen["before"] == numba.config.NUMBA_NUM_THREADS  # the bug's condition holds
    assert seen["after"] == configured_threads()
