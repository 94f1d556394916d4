"""What a run directory holds, for ``cdem compress`` in 2D and 3D (:mod:`cdem.runs`,
:mod:`cdem.runs3d`): the refusals before a run or a resume, whether a run is finished,
the config hash a run file was written with."""

from __future__ import annotations

import json
import os
from pathlib import Path

from cdem.errors import SpecError
from cdem.spec import config_hash


def same_file_content(a: Path, b: Path) -> bool:
    import filecmp

    return a.exists() and b.exists() and filecmp.cmp(a, b, shallow=False)


def compress_state(out: Path, resume: bool, restart: bool, spec, checkpoint: str) -> None:
    """The refusals that depend on what ``out`` holds: nothing to resume, a run
    already there, a checkpoint of another spec."""
    has_run = (out / "run.h5").exists()
    if resume and finished(out, spec):
        return   # nothing to resume: the caller says so (and draws what a kill left)
    if resume and not (out / checkpoint).exists():
        why = ("it stopped before its first checkpoint" if has_run
               else "it holds no run")
        raise SpecError([f"--resume: no checkpoint to resume from in {str(out)!r} ({why}); "
                         "start it again with --restart"])
    if not resume and not restart and has_run:
        raise SpecError([f"out: {str(out)!r} holds a run already; continue it with --resume, "
                         "start it again with --restart, or choose another -o"])
    if resume:
        theirs = run_config_hash(out / "run.h5")
        ours = config_hash(spec)
        if theirs is not None and theirs != ours:
            raise SpecError([f"--resume: the run in {str(out)!r} was started with another spec "
                             f"(config hash {theirs}, this one {ours}): resume it with the same "
                             "config and --set options, or start it again with --restart"])


def finished(out: Path, spec) -> bool:
    """``out`` holds a finished run of ``spec``: its summary.json (written last) with
    this spec's config hash."""
    try:
        summary = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return summary.get("config_hash") == config_hash(spec)


def run_config_hash(path: Path) -> str | None:
    """The config hash ``run.h5`` was written with (None if it cannot be read)."""
    import h5py

    try:
        with h5py.File(path, "r", libver="latest", swmr=True) as f:
            value = f["parameters"].attrs["config_hash"]
    except (OSError, KeyError):
        return None
    return value.decode() if isinstance(value, bytes) else str(value)


def atomic_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all (a temporary file beside it,
    flushed to disk, then renamed over it): a checkpoint a kill cannot leave half
    written."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
