"""Plain functions behind the command line, for notebooks and scripts.

Each ``cdem`` command is a thin wrapper over one function here. Specs come from
:func:`cdem.spec.load_spec`; output directories default to ``runs/<spec.name>``.
Errors: :class:`SpecError` for bad input (exit 2 on the command line),
:class:`RunError` for a run that failed (exit 1). Functions not implemented yet
raise ``NotImplementedError``.
"""

from __future__ import annotations

import os
from pathlib import Path

from cdem import __version__
from cdem.spec import ExperimentSpec, SpecError, config_hash, load_spec, resolved_yaml

__all__ = ["RunError", "SpecError", "compress", "default_out", "load_spec", "pack", "plot",
           "sweep"]

RUNS_DIR = Path("runs")


class RunError(RuntimeError):
    """A run that failed (the target was not reached, an instability...)."""


def check_writable(out: Path) -> Path:
    """``out`` is, or can be created as, a writable directory; ``SpecError`` if not."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SpecError([f"out: not a directory (got {str(out)!r})"])
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise SpecError([f"out: directory cannot be written (got {str(out)!r})"])
    return out


def default_out(spec: ExperimentSpec) -> Path:
    """Default run directory of a spec: ``runs/<name>``."""
    return RUNS_DIR / spec.name


def pack(spec: ExperimentSpec, out: Path | None = None, quiet: bool = False) -> Path:
    """Build a sample (sections ``packing`` and ``cohesion``) into ``out/sample.h5``.

    Returns the sample's path. Raises :class:`RunError` when the target cannot be
    reached (nothing is written), :class:`SpecError` for a spec without a
    ``packing`` section or an output directory that cannot be written.
    """
    from cdem.build.packing import PackingError, pack_sample
    from cdem.build.sample import sample_contents
    from cdem.io.sample import write_sample
    from cdem.progress import Progress

    if spec.packing is None:
        raise SpecError(["packing: the section is required to pack a sample (got none)"])
    out = check_writable(default_out(spec) if out is None else out)
    progress = Progress(quiet)
    try:
        packed = pack_sample(spec, progress=progress)
    except PackingError as err:
        raise RunError(f"{err} (no sample written)") from None
    contents = sample_contents(packed, spec)
    contents["attrs"].update({"seed": spec.seed, "cdem_version": __version__,
                              "config_hash": config_hash(spec)})
    out.mkdir(parents=True, exist_ok=True)
    path = write_sample(out / "sample.h5", spec_yaml=resolved_yaml(spec), **contents)
    a = contents["attrs"]
    progress.message(f"sample: {path}: {a['n_particles']} grains, phi {a['phi']:.4f}, "
                     f"H/W {a['aspect_ratio']:.4f}, z {a['z']:.3f} (bulk {a['z_bulk']:.3f}), "
                     f"{a['n_pairs']} bonded pairs")
    return path


def compress(
    spec: ExperimentSpec,
    out: Path | None = None,
    sample: Path | None = None,
    resume: bool = False,
    quiet: bool = False,
) -> Path:
    """Uniaxial compression into ``out``; packs first when no ``sample`` is given."""
    raise NotImplementedError("compress")


def sweep(
    path: Path,
    out: Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
) -> Path:
    """Run the parameter grid of the sweep file ``path`` into ``out``, resumably."""
    raise NotImplementedError("sweep")


def plot(path: Path, kind: str | None = None, out: Path | None = None) -> Path:
    """Figures from a run directory, a run file or a sweep directory."""
    raise NotImplementedError("plot")
