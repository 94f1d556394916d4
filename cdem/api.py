"""Plain functions behind the command line, for notebooks and scripts.

Each ``cdem`` command is a thin wrapper over one function here: :func:`pack`,
:func:`compress` (from :mod:`cdem.runs`), :func:`sweep`, :func:`calibrate`, :func:`plot`.
Specs come from :func:`cdem.spec.load_spec`; output directories default to
``runs/<spec.name>``.
Errors: :class:`SpecError` for bad input (exit 2 on the command line),
:class:`RunError` for a run that failed (exit 1).
"""

from __future__ import annotations

import os
from pathlib import Path

from cdem.errors import RunError, SpecError
from cdem.runs import RUNS_DIR, check_writable, compress, default_out, pack
from cdem.spec import load_spec, packing_key

__all__ = ["RunError", "SpecError", "calibrate", "compress", "default_out", "load_spec",
           "pack", "packing_key", "plot", "sweep"]


def sweep(
    path: Path,
    out: Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
    reuse: list[Path] | None = None,
) -> Path:
    """Run the parameter grid of the sweep file ``path`` into ``out``, resumably.

    ``out`` defaults to ``runs/<sweep name>``. Runs go to a Dask cluster: the scheduler
    at ``scheduler`` (an address or a scheduler file; default ``DASK_SCHEDULER_ADDRESS``)
    or a LocalCluster of ``workers`` single-threaded processes (default 2, at most the
    CPU count). Runs already ``ok`` in ``out/results.csv`` are skipped, failed ones run
    again. Returns ``out``. Raises :class:`SpecError` for a bad sweep file (nothing
    written) and, once every run has finished and been recorded, :class:`RunError`
    when some failed.
    """
    from cdem.sweep import RESULTS, load_sweep, reuse_problem, run_sweep

    plan = load_sweep(path)
    reuse = [Path(d) for d in reuse or []]
    problem = reuse_problem(reuse)
    if problem:
        raise SpecError([problem])
    out = check_writable(RUNS_DIR / plan.name if out is None else Path(out))
    scheduler = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    counts = run_sweep(plan, out, scheduler=scheduler, workers=workers, quiet=quiet,
                       reuse=reuse)
    if counts["failed"]:
        raise RunError(f"{counts['failed']} of {len(plan.runs)} runs failed, their errors "
                       f"are in {str(out / RESULTS)!r}; run the sweep again to retry them")
    return out


def calibrate(
    config: Path,
    targets: list[str],
    free: list[str] | None = None,
    tol: list[str] | None = None,
    replicates: int = 3,
    max_runs: int | None = None,
    out: Path | None = None,
    overrides: list[str] | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
    resume: bool = False,
):
    """Calibrate the config ``config`` to ``targets`` (``"E_M=1.1"``, ``"E_M=69GPa"``
    with a units section) by its ``free`` keys (default ``cohesion.E``,
    ``cohesion.sigma_r``, ``cohesion.nu``; ``"KEY=LO:HI"`` sets a range), each target
    within ``tol`` (``["0.02"]``, ``["peak_stress=0.03"]``; absolute 0.01 for ``nu_M``)
    on the mean over ``replicates`` packings, in at most ``max_runs`` compressions
    (default 10 x replicates). Writes ``out`` (default ``runs/<name>-calibration``):
    ``calibration.csv``, ``calibrated.yaml``, ``report.md``, ``calibration.png``;
    ``resume`` continues a calibration that was stopped. Runs go to Dask as
    :func:`sweep`'s. Returns the :class:`cdem.calibrate.Outcome` (``status``,
    ``best`` point, ``message``; ``exit_code`` 0 when converged). Raises
    :class:`SpecError` for bad input, before anything is written."""
    from cdem.calibrate import calibrate as run_calibration
    from cdem.calibrate import make_plan

    plan = make_plan(config, targets, free=free, tol=tol, replicates=replicates,
                     max_runs=max_runs, overrides=overrides)
    out = check_writable(RUNS_DIR / f"{plan.name}-calibration" if out is None else Path(out))
    scheduler = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    return run_calibration(plan, out, quiet=quiet, resume=resume, scheduler=scheduler,
                           workers=workers)


def plot(path: Path, kind: str | None = None, out: Path | None = None, x: str | None = None,
         y: str | None = None, hue: str | None = None, normalise: bool = False) -> Path:
    """Figures from a run directory, a run file or a sweep directory; returns the figure.

    ``x``, ``y``, ``hue``: axes of ``kind="sweep"``; ``normalise``: ``kind="curves"``
    over each curve's peak."""
    from cdem.plot import PlotInputError, make_figure

    try:
        return make_figure(path, kind=kind, out=out, x=x, y=y, hue=hue, normalise=normalise)
    except PlotInputError as err:
        raise SpecError([str(err)]) from None
