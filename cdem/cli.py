"""The ``cdem`` command line: parse options, call :mod:`cdem.api`, report errors.

Exit status: 0 success, 2 bad input (one ``path.to.key: message (got value)``
line per problem on stderr, no traceback), 1 a run that failed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, NoReturn

import typer

from cdem import __version__, api
from cdem.errors import RunError, SpecError
from cdem.spec import ExperimentSpec, load_spec

EXIT_FAILED = 1
EXIT_BAD_INPUT = 2

app = typer.Typer(
    name="cdem",
    help="Cohesive granular materials by non-smooth contact dynamics (2D).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
    rich_markup_mode=None,  # plain help: flags without a type, "[default: ...]" kept
)

OutOption = Annotated[
    Path | None, typer.Option("-o", "--out", help="Output directory [default: runs/<name>].")
]
SetOption = Annotated[
    list[str] | None,
    typer.Option("--set", metavar="KEY=VALUE", help="Override a spec value, e.g. solver.dt=0.05."),
]
QuietOption = Annotated[bool, typer.Option(
    "--quiet", "-q", help="No progress bar and no phase lines (errors still print).")]
ConfigArgument = Annotated[Path, typer.Argument(
    metavar="CONFIG", help="Experiment spec (YAML); its keys: docs/config.md.")]
# Every command's help ends by naming where the config keys are documented.
KEYS = ("Config keys, their defaults, allowed values and units: docs/config.md (written "
        "from cdem/spec.py); examples in configs/.")


def _bad_input(error: SpecError) -> NoReturn:
    for line in error.lines:
        typer.echo(line, err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


def _load(config: Path, overrides: list[str] | None) -> ExperimentSpec:
    try:
        return load_spec(config, overrides or ())
    except SpecError as error:
        _bad_input(error)


def _failed(error: Exception) -> NoReturn:
    typer.echo(f"error: {error}", err=True)
    raise typer.Exit(EXIT_FAILED)


def _not_implemented(command: str) -> NoReturn:
    typer.echo(f"cdem {command}: not implemented yet (see issue tracker)", err=True)
    raise typer.Exit(EXIT_FAILED)


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"cdem {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_show_version, is_eager=True, help="Show the version."),
    ] = False,
) -> None:
    """Cohesive granular materials by non-smooth contact dynamics (2D)."""


@app.command(epilog=KEYS)
def pack(
    config: ConfigArgument,
    out: OutOption = None,
    overrides: SetOption = None,
    quiet: QuietOption = False,
) -> None:
    """Build a sample (sections packing and cohesion) into OUT/sample.h5."""
    spec = _load(config, overrides)
    try:
        api.pack(spec, out=out, quiet=quiet)
    except SpecError as error:
        _bad_input(error)
    except RunError as error:
        _failed(error)


@app.command(epilog=KEYS)
def compress(
    config: ConfigArgument,
    sample: Annotated[
        Path | None, typer.Option("--sample", help="Packed sample.h5 [default: pack first].")
    ] = None,
    out: OutOption = None,
    overrides: SetOption = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue from the last checkpoint.")
    ] = False,
    restart: Annotated[
        bool, typer.Option("--restart", help="Start a run that holds outputs again from its "
                           "beginning (its outputs are removed, its sample kept).")
    ] = False,
    quiet: QuietOption = False,
) -> None:
    """Uniaxial compression; packs first when no --sample is given."""
    spec = _load(config, overrides)
    try:
        api.compress(spec, out=out, sample=sample, resume=resume, quiet=quiet,
                     restart=restart)
    except SpecError as error:
        _bad_input(error)
    except RunError as error:
        _failed(error)


@app.command(epilog="A sweep spec: name, base (a config), grid (dotted keys to lists of "
             "values; keys joined by a comma take lists of values together, one axis), "
             "replicates; examples in configs/sweeps/ and configs/paper/. " + KEYS)
def sweep(
    sweep_file: Annotated[Path, typer.Argument(
        metavar="SWEEP", help="Sweep spec (YAML): a base config and a grid of its keys.")],
    out: OutOption = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDRESS",
            envvar="DASK_SCHEDULER_ADDRESS",
            help="Dask scheduler address [default: run locally].",
        ),
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="Local worker processes.")
    ] = None,
    reuse: Annotated[
        list[Path] | None,
        typer.Option("--reuse", metavar="DIR", help="Another sweep directory whose finished "
                     "runs and samples of the same specs are taken over, not run again "
                     "(repeatable)."),
    ] = None,
    quiet: QuietOption = False,
) -> None:
    """Run a parameter grid, resumable; locally or on a Dask cluster.

    Runs already ok in OUT/results.csv are skipped; failed ones run again.
    """
    try:
        api.sweep(sweep_file, out=out, scheduler=scheduler, workers=workers, quiet=quiet,
                  reuse=reuse)
    except SpecError as error:
        _bad_input(error)
    except RunError as error:
        _failed(error)


@app.command(epilog="Targets are means over the replicates' packings (the seeds seed, seed + 1 "
             "and on); stress targets are in the config's units (E_mu, or a units section's "
             "unit; 69GPa converts). Exit status 0 when every target is met, 1 when the "
             "budget is spent or a target is out of reach (one line naming it and the range "
             "reached), 2 for bad input. The search: docs/calibration.md. " + KEYS)
def calibrate(
    config: ConfigArgument,
    target: Annotated[list[str], typer.Option(
        "--target", metavar="METRIC=VALUE", help="A summary.json metric and its value, e.g. "
        "E_M=1.1, nu_M=0.18, peak_stress=4.5e-3 (repeatable).")],
    free: Annotated[list[str] | None, typer.Option(
        "--free", metavar="KEY,KEY,...", help="Keys to search, each optionally KEY=LO:HI "
        "[default: cohesion.E,cohesion.sigma_r,cohesion.nu].")] = None,
    tol: Annotated[list[str] | None, typer.Option(
        "--tol", metavar="TOL | METRIC=TOL", help="Relative tolerance of every target "
        "[default: 0.02], or of one target (absolute for nu_M, default 0.01); "
        "repeatable.")] = None,
    replicates: Annotated[int, typer.Option(
        "--replicates", min=1, help="Packings per point: the seeds seed, seed + 1 and so on.")] = 3,
    max_runs: Annotated[int | None, typer.Option(
        "--max-runs", min=1, metavar="N", help="Budget of compressions "
        "[default: 10 x replicates].")] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="Local worker processes.")
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", metavar="ADDRESS", envvar="DASK_SCHEDULER_ADDRESS",
                     help="Dask scheduler address [default: run locally]."),
    ] = None,
    out: Annotated[Path | None, typer.Option(
        "-o", "--out", help="Output directory [default: runs/<name>-calibration].")] = None,
    overrides: SetOption = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="Continue a stopped calibration in OUT (same config and "
        "options; --max-runs may grow).")] = False,
    quiet: QuietOption = False,
) -> None:
    """Find the micro parameters whose compression gives the macro targets."""
    try:
        outcome = api.calibrate(config, target, free=free, tol=tol, replicates=replicates,
                                max_runs=max_runs, out=out, overrides=overrides,
                                scheduler=scheduler, workers=workers, quiet=quiet,
                                resume=resume)
    except SpecError as error:
        _bad_input(error)
    except RunError as error:
        _failed(error)
    if outcome.exit_code:
        _failed(outcome.message)


KIND_HELP = ("Figure kind. From a sample file: sample, orientations. From a run directory "
             "or run.h5: stress-strain (the default), sample, orientations, broken-map, "
             "movie. From a sweep directory: sweep (the default; --x, --y, --hue), curves, "
             "work-precision. From a calibration directory: calibration (the default).")


@app.command(epilog="Figures are written beside their input unless -o is given: "
             "RUN/<kind>.png (movie.gif), SWEEP/<kind>.png, sample-<kind>.png. " + KEYS)
def plot(
    input_path: Annotated[
        Path, typer.Argument(metavar="INPUT", help="Run directory, run file, sweep or "
                             "calibration directory.")
    ],
    kind: Annotated[str | None, typer.Option("--kind", metavar="KIND", help=KIND_HELP)] = None,
    out: Annotated[Path | None, typer.Option("-o", "--out", help="Figure file.")] = None,
    x: Annotated[str | None, typer.Option(
        "--x", metavar="KEY", help="--kind sweep: x axis, a grid key or a column.")] = None,
    y: Annotated[str | None, typer.Option(
        "--y", metavar="METRIC", help="--kind sweep: a results.csv column, e.g. E_M.")] = None,
    hue: Annotated[str | None, typer.Option(
        "--hue", metavar="KEY", help="--kind sweep: one line per value of this grid key.")] = None,
    normalise: Annotated[bool, typer.Option(
        "--normalise", help="--kind curves: stress and strain over their peak values.")] = False,
) -> None:
    """Figures from a run directory, a run file, a sweep or a calibration directory."""
    if not input_path.exists():
        _bad_input(SpecError([f"{input_path}: not found"]))
    try:
        figure = api.plot(input_path, kind=kind, out=out, x=x, y=y, hue=hue,
                          normalise=normalise)
    except SpecError as error:
        _bad_input(error)
    typer.echo(str(figure))


def run() -> None:
    """The ``cdem`` entry point: the Typer app, with its own usage errors (an unknown
    option, ``--workers 0``) on one line, exit status 2, as every other bad input."""
    import sys

    try:  # Typer >= 0.24 bundles its own copy of click
        from typer._click import exceptions as clicks
    except ImportError:  # pragma: no cover - older Typer on click
        from click import exceptions as clicks

    try:
        code = app(standalone_mode=False, prog_name="cdem")
    except clicks.NoArgsIsHelpError as err:
        err.show()  # `cdem` alone: the help, as before
        sys.exit(0)
    except clicks.UsageError as err:
        where = err.ctx.command_path if err.ctx is not None else "cdem"
        message = " ".join(err.format_message().split())
        typer.echo(f"{where}: {message} (see {where} --help)", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except clicks.ClickException as err:
        typer.echo(f"cdem: {' '.join(err.format_message().split())}", err=True)
        sys.exit(err.exit_code)
    except (getattr(clicks, "Abort", KeyboardInterrupt), KeyboardInterrupt):
        typer.echo("aborted", err=True)
        sys.exit(EXIT_FAILED)
    except typer.Exit as err:
        sys.exit(err.exit_code)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    run()
