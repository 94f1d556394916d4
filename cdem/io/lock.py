"""A run directory belongs to one process at a time.

:class:`DirectoryLock` takes an exclusive OS lock (``fcntl.flock``) on ``DIR/.lock``
for the whole life of a run (pack, compress, a sweep's driver, each run of a sweep)
and writes the holder's PID and command into it. A second process asking for the
same directory is refused at once (:class:`SpecError`, exit status 2, one line naming
the holder). The lock belongs to the open file: when the holder dies, however it
dies, the OS releases it, so a lock file left by a dead process is taken over as if
it were not there (its PID line is only a message). Only the holder may clear
``run.h5``'s open-for-writing flags or truncate the run's files.

The lock is advisory and local: processes on two machines sharing a file system that
does not support ``flock`` (some NFS setups) are not kept apart.
"""

from __future__ import annotations

import fcntl
import os
import sys
from pathlib import Path

from cdem.errors import SpecError

LOCK_NAME = ".lock"


class DirectoryLock:
    """Exclusive ownership of ``directory`` (created if missing) for ``what`` (a few
    words: "cdem compress"); a context manager. Raises :class:`SpecError` naming the
    holder when another process owns it."""

    def __init__(self, directory: Path, what: str = "cdem"):
        self.directory = Path(directory)
        self.what = what
        self._fd: int | None = None
        self._created = False

    def acquire(self) -> DirectoryLock:
        self._created = not self.directory.exists()
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / LOCK_NAME
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_holder(fd)
            os.close(fd)
            raise SpecError([f"out: {str(self.directory)!r} is in use by {holder}; wait for "
                             "it to finish, or choose another -o"]) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {self.what} {' '.join(sys.argv[1:])[:200]}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        """Give the directory up; one this lock created and nothing else was written
        into goes again (a refused or failed command leaves nothing behind)."""
        if self._fd is None:
            return
        lock = self.directory / LOCK_NAME
        if self._created and [p.name for p in self.directory.iterdir()] == [LOCK_NAME]:
            lock.unlink(missing_ok=True)
            os.close(self._fd)
            self._fd = None
            try:
                self.directory.rmdir()
            except OSError:
                pass  # someone wrote into it meanwhile
            return
        os.close(self._fd)  # closing the file releases the lock
        self._fd = None

    def __enter__(self) -> DirectoryLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read_holder(fd: int) -> str:
    """``process PID (command)`` from the lock file's line, as far as it can be read."""
    try:
        line = os.pread(fd, 512, 0).decode(errors="replace").strip()
    except OSError:
        line = ""
    pid, _, command = line.partition(" ")
    if not pid.isdigit():
        return "another process"
    return f"process {pid}" + (f" ({command.strip()[:120]})" if command.strip() else "")
