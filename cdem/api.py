"""Plain functions behind the command line, for notebooks and scripts.

Each ``cdem`` command is a thin wrapper over one function here. Specs come from
:func:`cdem.spec.load_spec`; output directories default to ``runs/<spec.name>``.
The experiments are not implemented yet: each function raises
``NotImplementedError`` until its issue lands.
"""

from __future__ import annotations

from pathlib import Path

from cdem.spec import ExperimentSpec, SpecError, load_spec

__all__ = ["SpecError", "compress", "default_out", "load_spec", "pack", "plot", "sweep"]

RUNS_DIR = Path("runs")


def default_out(spec: ExperimentSpec) -> Path:
    """Default run directory of a spec: ``runs/<name>``."""
    return RUNS_DIR / spec.name


def pack(spec: ExperimentSpec, out: Path | None = None, quiet: bool = False) -> Path:
    """Build a sample (sections ``packing`` and ``cohesion``) into ``out/sample.h5``."""
    raise NotImplementedError("pack")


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
