"""Parameter sweeps: a grid of experiment specs run on Dask, resumably.

A sweep file (YAML)::

    name: phi-study
    base: uniaxial.yaml          # relative to the sweep file, or an inline spec mapping
    grid:                        # dotted keys -> lists; the cartesian product is run
      packing.phi: [0.60, 0.70]
      contact.mu_pp: [0.0, 0.3]
      cohesion.sigma_r, compression.velocity:   # linked keys: one axis of value pairs
        [[2.0e-4, 8.0e-7], [5.0e-3, 2.0e-5]]
    replicates: 1                # seeds base seed, base seed + 1, ...

:func:`load_sweep` checks everything before any run starts (:class:`SpecError`, one
line per problem) and plans the runs: one per grid point and replicate, named by
``run_id = config_hash(run spec)``. :func:`run_sweep` packs each distinct packing
(:func:`cdem.spec.packing_key`) once into ``OUT/samples/<packing id>/sample.h5``,
compresses every run into ``OUT/runs/<run_id>/`` from its packing's sample, and appends
one row per finished run to ``OUT/results.csv``. Rows with status ``ok`` are not run
again, so an interrupted sweep finishes what is missing when started again.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import itertools
import json
import logging
import os
import shutil
import time
import typing
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from cdem.spec import (  # error_line, show_value: the spec's own one-line error format
    ExperimentSpec,
    SpecError,
    config_hash,
    error_line,
    load_spec,
    read_yaml_mapping,
    show_value,
)

__all__ = ["Run", "Sweep", "SweepSpec", "dask_client", "finished_summary", "load_sweep",
           "run_sweep", "submit_runs"]

RESULTS = "results.csv"
FIXED_COLUMNS = ("run_id", "status")


class SweepSpec(BaseModel):
    """The sweep file: ``name``, ``base``, ``grid``, ``replicates``."""

    model_config = ConfigDict(extra="forbid", strict=True)

    name: str | None = Field(None, pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$",
                             description="sweep name; default OUT is runs/<name> "
                             "[default: the file's stem]")
    base: Any = Field(description="experiment spec file (relative to the sweep file) "
                      "or an inline spec mapping")
    grid: dict[str, list[Any]] = Field(default_factory=dict,
                                       description="dotted spec keys -> values; "
                                       "'a.b, c.d' -> [[b, d], ...], one axis")
    replicates: int = Field(1, ge=1, description="seeds per grid point")

    @field_validator("base")
    @classmethod
    def _file_or_mapping(cls, value: Any) -> Any:
        if not isinstance(value, (str, dict)):
            raise ValueError("must be a spec file name or an inline spec mapping")
        return value


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its grid point, seed and resolved spec."""

    run_id: str
    params: dict[str, Any]      # grid key -> value
    seed: int
    spec: dict[str, Any]        # resolved spec, model_dump(mode="json")
    packing_id: str


@dataclass
class Sweep:
    name: str
    keys: list[str]
    runs: list[Run] = field(default_factory=list)


# -- loading and planning ---------------------------------------------------------------

def section_model(annotation) -> type[BaseModel] | None:
    """The model of a section field (``Model`` or ``Model | None``), else None."""
    for candidate in (annotation, *typing.get_args(annotation)):
        if isinstance(candidate, type) and issubclass(candidate, BaseModel):
            return candidate
    return None


def key_problem(key: str) -> str | None:
    model: type[BaseModel] | None = ExperimentSpec
    for part in key.split("."):
        if model is None or part not in model.model_fields:
            return "unknown key"
        model = section_model(model.model_fields[part].annotation)
    return None if model is None else "a section, not a key; give its keys"


def _linked(key: str) -> list[str]:
    """The keys of a grid axis: ``"a.b"``, or linked keys ``"a.b, c.d"`` whose values
    are given together, one list per point."""
    return [part.strip() for part in str(key).split(",")]


def _grid_problem(key: str, values: list) -> str | None:
    keys = _linked(key)
    problem = next((p for p in map(key_problem, keys) if p), None)
    if problem is None and len(set(keys)) < len(keys):
        problem = "a key linked to itself"
    problem = problem or ("empty list" if not values else None)
    if problem is None and len(keys) > 1 and not all(
            isinstance(v, list) and len(v) == len(keys) for v in values):
        problem = f"each value of {len(keys)} linked keys must be a list of {len(keys)} values"
    if problem is None and len({_canonical(v) for v in values}) < len(values):
        problem = "repeated value"
    return f"grid.{key}: {problem} (got {show_value(values)})" if problem else None


def _axes(grid: dict[str, list]) -> tuple[list[str], list[list[tuple]]]:
    """The grid's keys, flattened, and each axis's points as tuples of its keys' values."""
    keys, axes = [], []
    for key, values in grid.items():
        linked = _linked(key)
        keys += linked
        axes.append([tuple(v) if len(linked) > 1 else (v,) for v in values])
    return keys, axes


def _set(data: dict, key: str, value: Any) -> None:
    """``data[a][b][c] = value`` for ``key = "a.b.c"``, making missing mappings."""
    *parents, last = key.split(".")
    for part in parents:
        if not isinstance(data.get(part), dict):
            data[part] = {}
        data = data[part]
    data[last] = copy.deepcopy(value)


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def packing_id(spec: ExperimentSpec) -> str:
    """16 hex digits naming the packed sample a spec uses."""
    from cdem.spec import packing_key

    return hashlib.sha256(_canonical(packing_key(spec)).encode()).hexdigest()[:16]


def _base(model: SweepSpec, path: Path) -> dict:
    if isinstance(model.base, dict):
        return model.base
    file = path.parent / model.base
    if not file.is_file():
        raise SpecError([f"base: file not found (got {model.base!r})"])
    try:
        return read_yaml_mapping(file)
    except SpecError as err:
        raise SpecError([f"base: {line}" for line in err.lines]) from None


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file and plan its runs; :class:`SpecError` lists every problem."""
    path = Path(path)
    raw = read_yaml_mapping(path)
    grid = raw.get("grid") if isinstance(raw.get("grid"), dict) else {}
    problems = [_grid_problem(key, values) for key, values in grid.items()
                if isinstance(values, list)]
    problems = [p for p in problems if p]
    try:
        model = SweepSpec.model_validate(raw)
    except ValidationError as err:
        problems += [error_line(e) for e in err.errors()]
    if problems:
        raise SpecError(problems)
    base = _base(model, path)
    try:
        load_spec(data=base)
    except SpecError as err:
        raise SpecError([f"base.{line}" for line in err.lines]) from None

    keys, axes = _axes(model.grid)
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise SpecError([f"grid: {k} is given on more than one axis (got {list(model.grid)})"
                         for k in repeated])
    sweep = Sweep(name=model.name or path.stem, keys=keys)
    problems, seen = [], {}
    for cell in itertools.product(*axes):
        values = [v for axis in cell for v in axis]
        params = dict(zip(sweep.keys, values, strict=True))
        data = copy.deepcopy(base)
        for key, value in params.items():
            _set(data, key, value)
        try:
            point = load_spec(data=data)
        except SpecError as err:
            problems += [f"grid.{line}" for line in err.lines if f"grid.{line}" not in problems]
            continue
        for k in range(model.replicates):
            spec = point.model_copy(update={"seed": point.seed + k})
            run = Run(config_hash(spec), params, spec.seed, spec.model_dump(mode="json"),
                      packing_id(spec))
            if run.run_id in seen:
                problems.append(f"grid: {_label(params, run.seed)} and "
                                f"{_label(*seen[run.run_id])} are the same run "
                                f"(got replicates {model.replicates})")
                continue
            seen[run.run_id] = (params, run.seed)
            sweep.runs.append(run)
    for section in ("packing", "compression"):
        if sweep.runs and sweep.runs[0].spec.get(section) is None:
            problems.append(f"base.{section}: the section is required to run a sweep "
                            "(got none)")
    if problems:
        raise SpecError(problems)
    return sweep


def _label(params: dict, seed: int) -> str:
    seed_item = [] if "seed" in params else [f"seed={seed}"]  # a grid over seeds names it
    return ", ".join([f"{k}={show_value(v)}" for k, v in params.items()] + seed_item)


# -- the results table ------------------------------------------------------------------

def flatten_summary(summary: dict, prefix: str = "") -> dict[str, Any]:
    """Scalars of ``summary``; nested mappings and lists as ``key.sub`` / ``key.0``."""
    flat: dict[str, Any] = {}
    items = summary.items() if isinstance(summary, dict) else enumerate(summary)
    for key, value in items:
        name = f"{prefix}{key}"
        if isinstance(value, (dict, list)):
            flat.update(flatten_summary(value, name + "."))
        else:
            flat[name] = value
    return flat


def csv_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return str(value)


class Results:
    """``OUT/results.csv``: one row per finished run, appended and flushed.

    A row with a column the header does not have yet rewrites the file (atomically)
    with the column added before ``error``; otherwise rows are appended.
    """

    def __init__(self, path: Path):
        self.path = path
        self.columns: list[str] = []
        self.rows: list[dict[str, str]] = []
        self._dirty = False  # a torn row to drop: rewrite before appending
        if path.is_file():
            text = path.read_text(encoding="utf-8")
            reader = csv.DictReader(io.StringIO(text, newline=""))
            self.columns = list(reader.fieldnames or [])
            rows = list(reader)
            # a torn last line (killed mid-write) has too few or too many fields
            self.rows = [r for r in rows if None not in r and None not in r.values()]
            self._dirty = len(self.rows) < len(rows) or not text.endswith("\n")

    def ok_ids(self) -> set[str]:
        return {r["run_id"] for r in self.rows if r.get("status") == "ok"}

    def forget(self, run_ids: set[str]) -> None:
        """Drop the rows of runs about to run again (failed before), keeping the rest."""
        kept = [r for r in self.rows if r.get("run_id") not in run_ids]
        if len(kept) != len(self.rows) or self._dirty:
            self.rows = kept
            self._rewrite()

    def append(self, row: dict[str, Any]) -> None:
        row = {k: csv_cell(v) for k, v in row.items()}
        new = [c for c in row if c not in self.columns]
        self.rows.append(row)
        if new or self._dirty or not self.path.is_file():
            at = self.columns.index("error") if "error" in self.columns else len(self.columns)
            self.columns[at:at] = [c for c in new if c != "error"]
            if "error" in new:
                self.columns.append("error")
            self._rewrite()
            return
        with self.path.open("a", newline="", encoding="utf-8") as f:
            csv.DictWriter(f, self.columns, restval="").writerow(row)
            f.flush()

    def _rewrite(self) -> None:
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        with tmp.open("w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, self.columns, restval="")
            writer.writeheader()
            writer.writerows(self.rows)
        os.replace(tmp, self.path)
        self._dirty = False


def result_row(run: Run, keys: list[str], result: dict) -> dict[str, Any]:
    """``run_id, status, <grid keys>, seed, <summary scalars>, error``."""
    row: dict[str, Any] = {"run_id": run.run_id, "status": result["status"]}
    row.update({k: run.params[k] for k in keys})
    row["seed"] = run.seed
    for key, value in flatten_summary(result.get("summary") or {}).items():
        row.setdefault(key, value)
    row["error"] = result.get("error", "")
    return row


# -- tasks (run on the workers) ---------------------------------------------------------

def one_line_message(err: BaseException) -> str:
    """The message of a cdem error, ``Type: message`` of any other, on one line."""
    from cdem.errors import RunError

    if isinstance(err, SpecError):
        return "; ".join(err.lines)
    text = " ".join(str(err).split())
    if isinstance(err, RunError) and text:
        return text
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def pack_task(spec: dict, sample: str) -> dict:
    """Pack ``spec`` into ``sample`` (skipped when it exists); ``{"ok", "sample"|"error"}``."""
    from cdem.engine import use_configured_threads
    from cdem.errors import RunError
    from cdem.runs import pack

    use_configured_threads()  # a Dask worker thread: CDEM_THREADS, not Numba's default
    target = Path(sample)
    if target.is_file():
        return {"ok": True, "sample": sample}
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.parent / f".tmp-{uuid.uuid4().hex}"
    try:
        pack(load_spec(data=spec), out=tmp, quiet=True)
        os.replace(tmp / "sample.h5", target)
    except (RunError, SpecError) as err:
        return {"ok": False, "error": f"packing: {one_line_message(err)}"}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"ok": True, "sample": sample}


def run_task(spec: dict, run_dir: str, packed: dict) -> dict:
    """Compress ``spec`` into ``run_dir``; ``{"status", "summary"|"error"}``.

    A finished run in ``run_dir`` is read back; a half-finished one is resumed from
    its checkpoint, or started again when it has none.
    """
    from cdem.engine import use_configured_threads
    from cdem.errors import RunError
    from cdem.experiments.uniaxial import CHECKPOINT
    from cdem.runs import compress

    use_configured_threads()  # a Dask worker thread: CDEM_THREADS, not Numba's default
    if not packed["ok"]:
        return {"status": "failed", "error": packed["error"]}
    out = Path(run_dir)
    summary = finished_summary(out)
    if summary is not None:
        return {"status": "ok", "summary": summary}
    resume = (out / "run.h5").exists() and (out / CHECKPOINT).exists()
    if out.exists() and not resume:
        shutil.rmtree(out)
    try:
        compress(load_spec(data=spec), out=out, sample=None if resume else
                 Path(packed["sample"]), resume=resume, quiet=True)
    except (RunError, SpecError) as err:
        return {"status": "failed", "error": one_line_message(err)}
    return {"status": "ok", "summary": _read_summary(out)}


def finished_summary(run_dir: Path) -> dict | None:
    """The summary of the finished run in ``run_dir`` (named by its run id, the config
    hash its summary records), or None."""
    summary = _read_summary(run_dir)
    if summary is not None and summary.get("config_hash") == run_dir.name:
        return summary
    return None


def _read_summary(out: Path) -> dict | None:
    try:
        return json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


# -- the runner -------------------------------------------------------------------------

@contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[tuple[Any, str]]:
    """A Dask client: on ``scheduler`` (address or scheduler file), else a LocalCluster."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            if Path(scheduler).is_file():
                client = Client(scheduler_file=scheduler, timeout="20s")
            else:
                client = Client(scheduler, timeout="20s")
        except (OSError, ValueError, TypeError) as err:
            raise SpecError([f"--scheduler: cannot connect ({one_line_message(err)}) "
                             f"(got {scheduler!r})"]) from None
        with client:
            yield client, f"the scheduler at {client.scheduler.address}"
        return
    import warnings

    n = workers or max(1, min(2, os.cpu_count() or 1))
    with warnings.catch_warnings():
        # the scheduler's HTTP server (no dashboard) moves off a taken port 8787 with a
        # four-line warning: noise in a command's one-line output
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        yield client, f"a local cluster of {n} worker{'s' * (n > 1)}"


def run_sweep(sweep: Sweep, out: Path, scheduler: str | None = None,
              workers: int | None = None, quiet: bool = False,
              reuse: list[Path] = ()) -> dict[str, int]:
    """Run the runs of ``sweep`` not yet ``ok`` in ``out/results.csv``; counts by status.
    The directory belongs to this driver while it runs (:mod:`cdem.io.lock`); each run's
    own directory to the worker running it. Finished runs and packed samples of the same
    specs in the sweep directories ``reuse`` are taken over (:func:`take_over`)."""
    from cdem.io.lock import DirectoryLock
    from cdem.progress import Progress

    out = Path(out).resolve()
    with DirectoryLock(out, "cdem sweep"):  # one driver a sweep directory
        say = Progress(quiet).message
        for line in take_over(sweep, out, [Path(d) for d in reuse]):
            say(line)
        return _run_sweep(sweep, out, scheduler, workers, say)


def reuse_problem(dirs: list[Path]) -> str | None:
    """The ``--reuse`` refusal line, or None: each must be a sweep directory."""
    for d in dirs:
        if not (Path(d) / RESULTS).is_file():
            return f"--reuse: not a sweep directory, no {RESULTS} in it (got {str(d)!r})"
    return None


def take_over(sweep: Sweep, out: Path, dirs: list[Path]) -> list[str]:
    """Copy into ``out`` (hard links where the file system allows) each finished run of
    ``dirs`` that is one of ``sweep``'s runs (same resolved spec: same run id, checked
    against its summary's config hash) and each packed sample one of its runs uses (same
    packing id), so that studies sharing a grid point run it once. The sweep then reads
    the finished runs back as if it had run them. Returns one line per directory."""
    lines = []
    for d in dirs:
        runs = samples = 0
        for run in sweep.runs:
            src, dst = d / "runs" / run.run_id, out / "runs" / run.run_id
            if finished_summary(src) is not None and finished_summary(dst) is None:
                shutil.rmtree(dst, ignore_errors=True)
                _copy_tree(src, dst)
                runs += 1
            s_src = d / "samples" / run.packing_id / "sample.h5"
            s_dst = out / "samples" / run.packing_id / "sample.h5"
            if s_src.is_file() and not s_dst.exists():
                s_dst.parent.mkdir(parents=True, exist_ok=True)
                tmp = s_dst.parent / f".tmp-{uuid.uuid4().hex}"
                _link_or_copy(s_src, tmp)
                os.replace(tmp, s_dst)
                samples += 1
        lines.append(f"--reuse {d}: {runs} finished run{'s' * (runs != 1)} and {samples} "
                     f"sample{'s' * (samples != 1)} taken over")
    return lines


def _link_or_copy(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _copy_tree(src: Path, dst: Path) -> None:
    """``src`` into ``dst`` (hard-linked files), atomically: a temporary, then a rename."""
    tmp = dst.parent / f".tmp-{uuid.uuid4().hex}"
    tmp.parent.mkdir(parents=True, exist_ok=True)
    try:
        shutil.copytree(src, tmp, copy_function=_link_or_copy,
                        ignore=shutil.ignore_patterns(".lock", ".*.tmp"))
        os.replace(tmp, dst)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _complete_outputs(sweep: Sweep, out: Path, done: set[str]) -> None:
    """A finished run killed between its summary and its figure gets the figure."""
    from cdem.plot import make_figure

    for run in sweep.runs:
        run_dir = out / "runs" / run.run_id
        if (run.run_id in done and (run_dir / "summary.json").is_file()
                and not (run_dir / "stress-strain.png").exists()):
            try:
                make_figure(run_dir, kind="stress-strain")
            except (OSError, ValueError):
                pass  # the figure is an extra: a run's results stand without it


def submit_runs(client, runs: list[Run], out: Path) -> dict:
    """Submit to ``client`` the packing of each distinct sample of ``runs`` (into
    ``out/samples/<packing id>/sample.h5``, once) and the compression of each run (into
    ``out/runs/<run_id>/``, from its packing's sample); returns future -> run."""
    packs = {}
    for run in runs:
        if run.packing_id not in packs:
            sample = out / "samples" / run.packing_id / "sample.h5"
            packs[run.packing_id] = client.submit(
                pack_task, run.spec, str(sample), key=f"pack-{run.packing_id}", retries=1)
    return {client.submit(run_task, run.spec, str(out / "runs" / run.run_id),
                          packs[run.packing_id], key=f"run-{run.run_id}", retries=1): run
            for run in runs}


def _run_sweep(sweep: Sweep, out: Path, scheduler, workers, say) -> dict[str, int]:
    from distributed import as_completed

    results = Results(out / RESULTS)
    done = results.ok_ids()
    _complete_outputs(sweep, out, done)
    pending = [r for r in sweep.runs if r.run_id not in done]
    counts = {"ok": len(sweep.runs) - len(pending), "failed": 0}
    if not pending:
        say(f"sweep {sweep.name}: all {len(sweep.runs)} runs done already ({out / RESULTS})")
        return counts
    with dask_client(scheduler, workers) as (client, where):
        out.mkdir(parents=True, exist_ok=True)
        results.forget({r.run_id for r in pending})
        say(f"sweep {sweep.name}: {len(sweep.runs)} runs, {counts['ok']} done already, "
            f"{len(pending)} to run on {where}")
        if not client.scheduler_info().get("workers"):
            say("no worker on the scheduler yet: the runs wait for one")
        futures = submit_runs(client, pending, out)
        t0, finished = time.perf_counter(), 0
        for future in as_completed(futures):
            run = futures[future]
            try:
                result = future.result()
            except Exception as err:  # noqa: BLE001 - a worker died twice, an unexpected error
                result = {"status": "failed", "error": one_line_message(err)}
            results.append(result_row(run, sweep.keys, result))
            future.release()
            finished += 1
            counts[result["status"]] += 1
            left = len(pending) - finished
            running = min(sum(client.nthreads().values()), sum(  # assigned, not queued
                k.startswith("run-") for keys in client.processing().values() for k in keys))
            eta = (time.perf_counter() - t0) / finished * left
            say(f"[{counts['ok'] + counts['failed']}/{len(sweep.runs)}] {run.run_id} "
                f"{_label(run.params, run.seed)}: {_outcome(result)} | done {counts['ok']}, "
                f"failed {counts['failed']}, running {running}, ~{eta:.0f} s left")
    say(f"sweep {sweep.name}: {counts['ok']} ok, {counts['failed']} failed; "
        f"{out / RESULTS}")
    return counts


def _outcome(result: dict) -> str:
    if result["status"] != "ok":
        return f"failed: {result['error']}"
    s = result.get("summary") or {}

    def fmt(v):
        return "n/a" if not isinstance(v, (int, float)) else f"{v:.4g}"

    return (f"ok, E_M {fmt(s.get('E_M'))}, peak {fmt(s.get('peak_stress'))} at "
            f"{fmt(s.get('peak_strain'))}, {fmt(s.get('wall_time_s'))} s")
