"""Runs into their directories: a packed sample (:func:`pack`), a compression
(:func:`compress`), and what a run directory holds (the summary, the XDMF sidecar).

:mod:`cdem.api` and :mod:`cdem.sweep` call these; output directories default to
``runs/<spec.name>``. Errors: :class:`SpecError` for bad input (exit 2 on the command
line), :class:`RunError` for a run that failed (exit 1).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from cdem import __version__
from cdem.errors import RunError, SpecError
from cdem.run_state import compress_state, finished, same_file_content
from cdem.spec import ExperimentSpec, config_hash, load_spec, packing_key, resolved_yaml
from cdem.summary import finite_or_null, platen_mismatch, summary_line

__all__ = ["RunError", "SpecError", "check_writable", "compress", "default_out", "pack"]

RUNS_DIR = Path("runs")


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


# What a compression run writes into its directory (besides sample.h5 and the lock):
# removed by --restart.
RUN_FILES = ("run.h5", "run.xdmf", "stress_strain.csv", "summary.json", "checkpoint.pkl",
             "stress-strain.png")


def pack(spec: ExperimentSpec, out: Path | None = None, quiet: bool = False) -> Path:
    """Build a sample (sections ``packing`` and ``cohesion``) into ``out/sample.h5``.

    Returns the sample's path. Raises :class:`RunError` when the target cannot be
    reached (nothing is written), :class:`SpecError` for a spec without a
    ``packing`` section, an output directory that cannot be written, holds a
    compression run, or belongs to another process (:mod:`cdem.io.lock`).
    """
    from cdem.io.lock import DirectoryLock

    if spec.packing is None:
        raise SpecError(["packing: the section is required to pack a sample (got none)"])
    out = check_writable(default_out(spec) if out is None else out)
    _refuse_run_directory(out)
    with DirectoryLock(out, "cdem pack"):
        _refuse_run_directory(out)  # again, now that it is ours
        return _pack_into(spec, out, quiet)


def _refuse_run_directory(out: Path) -> None:
    if (out / "run.h5").exists() or (out / "summary.json").exists():  # (3D: no run.h5)
        raise SpecError([f"out: {str(out)!r} holds a compression run (run.h5): its sample "
                         "stays with it; pack into another directory"])


def _pack_into(spec: ExperimentSpec, out: Path, quiet: bool) -> Path:
    """:func:`pack`'s work, in a directory the caller owns."""
    from cdem.io.sample import phi_label, write_sample
    from cdem.prep.packing import PackingError, pack_sample, platen_warning
    from cdem.prep.sample import sample_contents
    from cdem.progress import Progress

    if spec.dimension == 3:
        from cdem.runs3d import pack3d

        return pack3d(spec, out, quiet)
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
    bottom, top = packed.info["n_bottom_platen"], packed.info["n_top_platen"]
    progress.message(f"sample: {path}: {a['n_particles']} grains, phi {phi_label(a)}, "
                     f"H/W {a['aspect_ratio']:.4f}, z {a['z']:.3f} (bulk {a['z_bulk']:.3f}), "
                     f"{a['n_pairs']} bonded pairs, grains on the platens {bottom} (bottom) "
                     f"and {top} (top)")
    warning = platen_warning(bottom, top, a["width"])
    if warning is not None:  # shown even when quiet
        print(warning, file=sys.stderr)
    return path


def _read(path: Path, spec: ExperimentSpec):
    """A sample checked whole and against ``spec`` (:func:`cdem.io.sample.read_sample`);
    bad ones are :class:`SpecError`."""
    from cdem.io.sample import SampleFileError, read_sample, sample_problem

    try:
        sample = read_sample(path)
    except SampleFileError as err:
        raise SpecError([str(err)]) from None
    problem = sample_problem(sample, with_cohesion=spec.cohesion is not None)
    if problem is not None:
        raise SpecError([f"sample: {problem} (got {str(path)!r})"])
    return sample


def compress(
    spec: ExperimentSpec,
    out: Path | None = None,
    sample: Path | None = None,
    resume: bool = False,
    quiet: bool = False,
    restart: bool = False,
) -> Path:
    """Uniaxial compression into ``out``; packs first when no ``sample`` is given.

    Writes ``sample.h5`` (a copy of ``sample``, or the packed one), ``run.h5``,
    ``run.xdmf``, ``stress_strain.csv``, ``summary.json`` and the stress-strain
    figure; ``resume`` continues from ``out/checkpoint.pkl`` (with ``sample`` only if
    it is the run's own, the same content); ``restart`` starts a run that holds
    outputs again from its beginning (its outputs are removed, its sample kept). The
    directory belongs to this call while it runs (:mod:`cdem.io.lock`). Returns
    ``out``. Raises :class:`SpecError` for bad input (nothing written) and
    :class:`RunError` for a run that failed (what was recorded is kept).
    """
    import time

    from cdem.errors import InstabilityError
    from cdem.experiments.uniaxial import CHECKPOINT, Compression
    from cdem.io.lock import DirectoryLock
    from cdem.progress import Progress

    if spec.compression is None:
        raise SpecError(["compression: the section is required to compress (got none)"])
    out = check_writable(default_out(spec) if out is None else out)
    if resume and restart:
        raise SpecError(["--resume, --restart: continue the run or start it again, not both"])
    if sample is not None:
        from cdem.runs3d import check_sample_dimension

        check_sample_dimension(Path(sample), spec)
    if spec.dimension == 3:
        from cdem.runs3d import compress3d_command

        return compress3d_command(spec, out, sample, resume, quiet, restart)
    source = None
    if sample is not None:
        source = _read(sample, spec)
        _check_voronoi_sections(source, spec)
    if resume and sample is not None and not same_file_content(Path(sample),
                                                               out / "sample.h5"):
        raise SpecError([f"--resume, --sample: {str(sample)!r} is not the sample the run in "
                         f"{str(out)!r} was started with; resume without --sample"])
    compress_state(out, resume, restart, spec, CHECKPOINT)  # refusals before any write
    lock = DirectoryLock(out, "cdem compress").acquire()
    try:
        compress_state(out, resume, restart, spec, CHECKPOINT)  # now that it is ours
        _remove_stale_temporaries(out)
        if resume and finished(out, spec):  # nothing to run: complete what a kill left
            if not (out / "run.xdmf").exists():
                _finish_files(out)
            if not (out / "stress-strain.png").exists():
                from cdem.plot import make_figure

                make_figure(out, kind="stress-strain")
            summary = json.loads((out / "summary.json").read_text())
            Progress(quiet).message(f"run: {out}: finished already ({summary['steps']} steps, "
                                    f"{summary['stop_reason']}); nothing to resume")
            return out
        if restart:
            for name in RUN_FILES:
                (out / name).unlink(missing_ok=True)
        if resume:
            source = _read(out / "sample.h5", spec)
        if source is None and (out / "sample.h5").exists():
            try:  # a sample packed into this directory from the same packing spec is reused
                existing = _read(out / "sample.h5", spec)
                if packing_key(load_spec(None, data=_yaml(existing.spec_yaml))) == packing_key(
                        spec):
                    source = existing
            except SpecError:
                pass
        if source is None and spec.packing is None:
            raise SpecError(["packing: needed to pack a sample first, or give --sample "
                             "(got none)"])
        progress = Progress(quiet)
        t_start = time.perf_counter()
        cpu_start = time.process_time()
        if source is None:
            source = _read(_pack_into(spec, out, quiet), spec)
        elif sample is not None and not resume:
            if Path(sample).resolve() != (out / "sample.h5").resolve():
                _copy_atomic(Path(sample), out / "sample.h5")
        _warn_other_packing(source, spec, sample)
        if sample is None or resume:  # a sample found or packed in out/ (--sample: above)
            _check_voronoi_sections(source, spec)
        run = Compression(spec, source, out, progress)
        h = config_hash(spec)
        try:
            result = run.run(resume, h, resolved_yaml(spec), __version__)
        except InstabilityError as err:
            raise RunError(f"{err}; rows and snapshots so far are in {str(out)!r}") from None
        finally:
            _finish_files(out)
        summary = _summary(out, spec, source, run, result, time.perf_counter() - t_start, h,
                           time.process_time() - cpu_start)
        progress.message(summary_line(out, summary))
        try:
            from cdem.plot import make_figure

            make_figure(out, kind="stress-strain")
        except ImportError:
            pass
    finally:
        lock.release()
    return out


def _remove_stale_temporaries(out: Path) -> None:
    """Temporary files of a write that was killed (``.<name>.<pid>.tmp``): the directory
    is this process's, so no other writer has them open."""
    for tmp in out.glob(".*.tmp"):
        tmp.unlink(missing_ok=True)


def _copy_atomic(source: Path, target: Path) -> None:
    import shutil

    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    shutil.copyfile(source, tmp)
    os.replace(tmp, target)


def _check_voronoi_sections(sample, spec) -> None:
    """``section: voronoi`` reads the sample's stored sections, which are Voronoi ones
    only when the sample was packed with ``voronoi`` (``radius`` and ``diameter``
    rebuild theirs from the radii); ``edge`` reads a voronoi rock's stored edges."""
    if spec.cohesion is not None and spec.cohesion.section == "edge":
        if sample.edge is None:
            raise SpecError(["cohesion.section: edge needs a voronoi rock, whose cells' "
                             "shared edges it stores (got a sample without them)"])
        return
    if spec.cohesion is None or spec.cohesion.section != "voronoi":
        return
    try:
        theirs = load_spec(None, data=_yaml(sample.spec_yaml)).cohesion
    except SpecError:
        return
    if theirs is not None and theirs.section != "voronoi":
        raise SpecError([f"cohesion.section: voronoi needs a sample packed with section "
                         f"voronoi, whose Voronoi sections it stores (got a sample packed "
                         f"with {theirs.section!r})"])


def _warn_other_packing(sample, spec, given) -> None:
    """One line when a given sample was packed from other packing settings than the
    spec's (its own are used)."""
    if given is None or spec.packing is None:
        return
    try:
        theirs = load_spec(None, data=_yaml(sample.spec_yaml)).packing
    except SpecError:
        return
    if theirs is None:
        return
    differ = [k for k, v in spec.packing.model_dump().items()
              if getattr(theirs, k, v) != v]
    if differ:
        shown = ", ".join(f"packing.{k} {getattr(theirs, k)!r} (spec: "
                          f"{getattr(spec.packing, k)!r})" for k in differ[:3])
        more = f" and {len(differ) - 3} more" if len(differ) > 3 else ""
        print(f"warning: {str(given)!r} was packed with {shown}{more}; the sample's grains "
              "are used", file=sys.stderr)


def _yaml(text: str) -> dict:
    import yaml

    return yaml.safe_load(text)


def _finish_files(out: Path) -> None:
    """The XDMF sidecar of whatever ``run.h5`` holds."""
    from cdem.io.xdmf import write_xdmf

    if (out / "run.h5").exists():
        write_xdmf(out / "run.h5", out / "run.xdmf")


def _summary(out, spec, sample, run, result, wall_time, h, cpu_time) -> dict:
    import math

    import pandas as pd

    from cdem.analysis.stress_strain import macroscopic
    from cdem.io.sample import phi_label, sample_phi

    table = pd.read_csv(out / "stress_strain.csv")
    summary = macroscopic(table)
    a = sample.attrs
    phi = sample_phi(sample)
    summary.update({
        # phi: the grains' fraction (as sample.h5's phi); both bases and the one the
        # packing's phi names beside it (docs/model.md section 7.1)
        "phi": float(a["phi"]), **phi, "phi_label": phi_label(phi),
        "z": float(a["z"]), "z_bulk": float(a["z_bulk"]),
        "n_particles": int(a["n_particles"]), "n_pairs": int(a["n_pairs"]),
        "n_interactions": int(run.n_inter), "n_debris": int(len(run.debris)),
        # the step and tolerance run; what solver.dt: auto chose and why (else null)
        "dt": float(run.scene.dt), "tol": float(run.scene.tol), "solver_auto": run.auto_step,
        # broken counts are of interactions (two a bonded pair); pairs beside them
        "final_n_broken": int(table["n_broken"].iloc[-1]),
        "final_broken_pairs": run.broken_pairs(),
        "steps": result["steps"],
        "stop_reason": result["stop_reason"], "wall_time_s": wall_time,
        # CPU seconds of this process (the run's threads): on a shared machine the
        # cost measure that other processes do not inflate. A resumed run counts
        # only its last session in both.
        "cpu_time_s": cpu_time,
        "run_wall_time_s": run.wall_time, "timing_s": run.timing,
        "steps_per_second": (result["steps"] / run.timing["steps"]
                             if run.timing["steps"] > 0 else math.nan),
        **platen_mismatch(table, summary),
        "seed": spec.seed, "cdem_version": __version__, "config_hash": h,
    })
    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(finite_or_null(summary), indent=2) + "\n")
    os.replace(tmp, out / "summary.json")
    return summary
