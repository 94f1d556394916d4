"""Runs into their directories: a packed sample (:func:`pack`), a compression
(:func:`compress`), and what a run directory holds (the summary, the XDMF sidecar).

:mod:`cdem.api` and :mod:`cdem.sweep` call these; output directories default to
``runs/<spec.name>``. Errors: :class:`SpecError` for bad input (exit 2 on the command
line), :class:`RunError` for a run that failed (exit 1).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from cdem import __version__
from cdem.errors import RunError, SpecError
from cdem.spec import ExperimentSpec, config_hash, load_spec, packing_key, resolved_yaml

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


def pack(spec: ExperimentSpec, out: Path | None = None, quiet: bool = False) -> Path:
    """Build a sample (sections ``packing`` and ``cohesion``) into ``out/sample.h5``.

    Returns the sample's path. Raises :class:`RunError` when the target cannot be
    reached (nothing is written), :class:`SpecError` for a spec without a
    ``packing`` section or an output directory that cannot be written.
    """
    from cdem.io.sample import write_sample
    from cdem.prep.packing import PackingError, pack_sample, platen_warning
    from cdem.prep.sample import sample_contents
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
    bottom, top = packed.info["n_bottom_platen"], packed.info["n_top_platen"]
    progress.message(f"sample: {path}: {a['n_particles']} grains, phi {a['phi']:.4f}, "
                     f"H/W {a['aspect_ratio']:.4f}, z {a['z']:.3f} (bulk {a['z_bulk']:.3f}), "
                     f"{a['n_pairs']} bonded pairs, grains on the platens {bottom} (bottom) "
                     f"and {top} (top)")
    warning = platen_warning(bottom, top, a["width"])
    if warning is not None:  # shown even when quiet
        print(warning, file=sys.stderr)
    return path


def compress(
    spec: ExperimentSpec,
    out: Path | None = None,
    sample: Path | None = None,
    resume: bool = False,
    quiet: bool = False,
) -> Path:
    """Uniaxial compression into ``out``; packs first when no ``sample`` is given.

    Writes ``sample.h5`` (a copy of ``sample``, or the packed one), ``run.h5``,
    ``run.xdmf``, ``stress_strain.csv``, ``summary.json`` and the stress-strain
    figure; ``resume`` continues from ``out/checkpoint.pkl``. Returns ``out``.
    Raises :class:`SpecError` for bad input (nothing written) and :class:`RunError`
    for a run that failed (what was recorded is kept).
    """
    import shutil
    import time

    from cdem.errors import InstabilityError
    from cdem.experiments.uniaxial import CHECKPOINT, Compression
    from cdem.io.sample import SampleFileError, read_sample
    from cdem.progress import Progress

    if spec.compression is None:
        raise SpecError(["compression: the section is required to compress (got none)"])
    out = check_writable(default_out(spec) if out is None else out)
    if resume and sample is not None:
        raise SpecError([f"--resume, --sample: a resumed run uses the sample in its own "
                         f"directory; give one of them (got both, sample {str(sample)!r})"])
    if resume and not (out / CHECKPOINT).exists():
        raise SpecError([f"--resume: no checkpoint to resume from in {str(out)!r}"])
    if not resume and (out / "run.h5").exists():
        raise SpecError([f"out: {str(out)!r} holds a run already; continue it with --resume "
                         "or choose another -o"])
    source = None
    if sample is not None:
        try:
            source = read_sample(sample)
        except SampleFileError as err:
            raise SpecError([str(err)]) from None
    if resume:
        try:
            source = read_sample(out / "sample.h5")
        except SampleFileError as err:
            raise SpecError([str(err)]) from None
    if source is None and (out / "sample.h5").exists():
        try:  # a sample packed into this directory from the same packing spec is reused
            existing = read_sample(out / "sample.h5")
            if packing_key(load_spec(None, data=_yaml(existing.spec_yaml))) == packing_key(spec):
                source = existing
        except (SampleFileError, SpecError):
            pass
    if source is None and spec.packing is None:
        raise SpecError(["packing: needed to pack a sample first, or give --sample (got none)"])
    progress = Progress(quiet)
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    if source is None:
        source = read_sample(pack(spec, out=out, quiet=quiet))
    elif sample is not None and not resume:
        out.mkdir(parents=True, exist_ok=True)
        if Path(sample).resolve() != (out / "sample.h5").resolve():
            shutil.copyfile(sample, out / "sample.h5")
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
    progress.message(f"run: {out}: {summary['steps']} steps ({summary['stop_reason']}), "
                     f"E_M {summary['E_M']:.4g} (R^2 {summary['E_M_r2']:.4f}), nu_M "
                     f"{summary['nu_M']:.3f}, peak {summary['peak_stress']:.4g} at strain "
                     f"{summary['peak_strain']:.4g}, {summary['wall_time_s']:.1f} s "
                     "(nan: too few rows or grains to fit)")
    try:
        from cdem.plot import make_figure

        make_figure(out, kind="stress-strain")
    except ImportError:
        pass
    return out


def _finite_or_null(value):
    """JSON-safe copy: NaN and infinities become null (strict JSON has neither)."""
    import math

    if isinstance(value, dict):
        return {k: _finite_or_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_null(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _yaml(text: str) -> dict:
    import yaml

    return yaml.safe_load(text)


def _finish_files(out: Path) -> None:
    """The XDMF sidecar of whatever ``run.h5`` holds."""
    from cdem.io.xdmf import write_xdmf

    if (out / "run.h5").exists():
        write_xdmf(out / "run.h5", out / "run.xdmf")


def _summary(out, spec, sample, run, result, wall_time, h, cpu_time) -> dict:
    import json
    import math

    import pandas as pd

    from cdem.analysis.stress_strain import macroscopic

    table = pd.read_csv(out / "stress_strain.csv")
    summary = macroscopic(table)
    a = sample.attrs
    summary.update({
        "phi": float(a["phi"]), "z": float(a["z"]), "z_bulk": float(a["z_bulk"]),
        "n_particles": int(a["n_particles"]), "n_pairs": int(a["n_pairs"]),
        "n_interactions": int(run.n_inter), "n_debris": int(len(run.debris)),
        "steps": result["steps"],
        "stop_reason": result["stop_reason"], "wall_time_s": wall_time,
        # CPU seconds of this process (the run's threads): on a shared machine the
        # cost measure that other processes do not inflate. A resumed run counts
        # only its last session in both.
        "cpu_time_s": cpu_time,
        "run_wall_time_s": run.wall_time, "timing_s": run.timing,
        "steps_per_second": (result["steps"] / run.timing["steps"]
                             if run.timing["steps"] > 0 else math.nan),
        "max_stress_mismatch_pre_peak": float(
            (table.stress_top - table.stress_bottom).abs()[table.step <= summary["peak_step"]]
            .max() / summary["peak_stress"]) if summary["peak_stress"] > 0 else math.nan,
        "max_stress_mismatch_mean_pre_peak": float(
            table.stress_mismatch_mean.abs()[table.step <= summary["peak_step"]].max()
            / summary["peak_stress"]) if summary["peak_stress"] > 0 else math.nan,
        "seed": spec.seed, "cdem_version": __version__, "config_hash": h,
    })
    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(_finite_or_null(summary), indent=2) + "\n")
    os.replace(tmp, out / "summary.json")
    return summary
