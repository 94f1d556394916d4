"""``cdem pack`` and ``cdem compress`` of a spec with ``dimension: 3`` (docs/model.md
section 11.2): :func:`pack3d` packs grains (:func:`cdem.prep.packing3d.pack_grains`)
into ``sample.h5`` (:mod:`cdem.io.sample3d`); :func:`compress3d_run` bonds and
compresses one (:func:`cdem.experiments.uniaxial3d.compress3d`) into
``stress_strain.csv`` (a row appended and flushed every ``compression.record_every``
steps), ``run.h5`` (2D's H5MD layout in 3D, :mod:`cdem.io.run_file`: the rows as
observables, a snapshot once bonded, every ``compression.snapshot_every`` steps and at
the end, the breakages), ``run.xdmf`` (:mod:`cdem.io.xdmf`: the grains' surfaces, their
centroids, the bonds and the platens for ParaView) and ``summary.json`` (written
atomically at the end), and draws the stress-strain figure.

Every ``compression.checkpoint_every`` steps the run's whole state goes to
``checkpoint.pkl`` (atomically); ``--resume`` continues from it, after keeping the rows and
the snapshots up to it, and gives the files the run would have given uninterrupted.

What 3D runs do not have yet, and refuse in one line rather than ignore: ``solver.dt:
auto`` and ``solver.error_budget`` (2D's step chooser).
"""

from __future__ import annotations

import csv
import json
import os
import time
from pathlib import Path

import numpy as np
import yaml

from cdem import __version__
from cdem.errors import RunError, SpecError
from cdem.run_state import atomic_bytes
from cdem.spec import (
    ExperimentSpec,
    config_hash,
    load_spec,
    packing_dt,
    packing_key,
    resolved_yaml,
)
from cdem.summary import finite_or_null, platen_mismatch, summary_line

# The files a 3D compression writes into its directory (besides sample.h5).
RUN_FILES_3D = ("stress_strain.csv", "summary.json", "stress-strain.png", "run.h5",
                "run.xdmf", "checkpoint.pkl")
CHECKPOINT = "checkpoint.pkl"


def refusals3d(spec: ExperimentSpec) -> None:
    """The 3D run's refusals of what it cannot do yet (before anything is written)."""
    problems = []
    if spec.solver.dt == "auto":
        problems.append("solver.dt: auto chooses 2D steps only; give a number in 3D "
                        "(got 'auto')")
    if spec.solver.error_budget is not None:
        problems.append(f"solver.error_budget: 2D only (got {spec.solver.error_budget!r})")
    if problems:
        raise SpecError(problems)


def pack3d(spec: ExperimentSpec, out: Path, quiet: bool = False) -> Path:
    """Pack ``spec``'s grains into ``out/sample.h5``; returns its path. A target the
    press cannot reach is a :class:`RunError` (nothing written)."""
    from cdem.errors import PackingError
    from cdem.io.sample3d import write_sample3d
    from cdem.prep.packing3d import pack_grains
    from cdem.progress import Progress

    p = spec.packing
    progress = Progress(quiet)
    phase = {"name": None}

    def report(name, done, total):
        if name != phase["name"]:
            if phase["name"] is not None:
                progress.done()
            progress.start(name, total)
            phase["name"] = name
        progress.update(done, name, total=total)

    kwargs = {"dt": packing_dt(spec)}   # packing.dt, else solver.dt (as 2D)
    try:
        packed = pack_grains(p.n_particles, p.phi, p.shape, n_vertices=p.n_vertices,
                             aspect_ratio=p.aspect_ratio,
                             size_range=tuple(p.size_range), seed=spec.seed,
                             deposit_mu=p.deposit_mu_pp, wall_speed=p.wall_speed,
                             mix_every=p.mix_every, final_mix_travel=p.final_mix_travel,
                             progress=report, **kwargs)
    except PackingError as err:
        if phase["name"] is not None:
            progress.done()
        raise RunError(f"{err} (no sample written)") from None
    except ValueError as err:
        raise SpecError([str(err)]) from None
    if phase["name"] is not None:
        progress.done()
    out.mkdir(parents=True, exist_ok=True)
    attrs = {"shape": p.shape, "phi": packed.phi, "aspect_ratio": packed.stats["aspect_ratio"],
             "n_particles": int(p.n_particles), "seed": spec.seed,
             "cdem_version": __version__, "config_hash": config_hash(spec)}
    path = write_sample3d(out / "sample.h5", packed=packed, attrs=attrs,
                          spec_yaml=resolved_yaml(spec))
    progress.message(f"sample: {path}: {p.n_particles} {p.shape} grains, phi {packed.phi:.4f}, "
                     f"H/W {packed.stats['aspect_ratio']:.4f}, W {packed.box[3]:.3f} d, "
                     f"final overlap {packed.stats['final_overlap']:.2g} d")
    return path


def read3d(path: Path):
    """A 3D sample checked whole; bad ones are :class:`SpecError`."""
    from cdem.io.sample import SampleFileError
    from cdem.io.sample3d import read_sample3d, sample3d_problem

    try:
        sample = read_sample3d(path)
    except SampleFileError as err:
        raise SpecError([str(err)]) from None
    problem = sample3d_problem(sample)
    if problem is not None:
        raise SpecError([f"sample: {problem} (got {str(path)!r})"])
    return sample


def compress3d_run(spec: ExperimentSpec, out: Path, source_path: Path | None,
                   quiet: bool = False, resume: bool = False) -> Path:
    """Bond and compress the 3D sample at ``source_path`` (None: pack one into ``out``)
    into ``out``, or (``resume``) continue the run in ``out`` from its checkpoint. The
    caller holds ``out``'s lock and made the refusals."""
    import pickle

    from cdem.experiments.uniaxial3d import compress3d
    from cdem.progress import Progress

    c, k = spec.cohesion, spec.compression
    if c is None:
        raise SpecError(["cohesion: a 3D compression bonds its sample: the section is "
                         "required (got none)"])
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    if source_path is None:
        source_path = pack3d(spec, out, quiet)
    sample = read3d(source_path)
    if Path(source_path).resolve() != (out / "sample.h5").resolve():
        import shutil

        tmp = out / ".sample.h5.tmp"
        shutil.copyfile(source_path, tmp)
        os.replace(tmp, out / "sample.h5")
    progress = Progress(quiet)
    csv_path = out / "stress_strain.csv"
    state = {"file": None, "writer": None, "rows": 0, "run": None}
    h = config_hash(spec)
    resumed = None
    if resume:
        with open(out / CHECKPOINT, "rb") as fh:
            saved = pickle.load(fh)
        if saved.get("config_hash") != h:
            raise SpecError([f"--resume: the checkpoint in {str(out)!r} belongs to another "
                             f"spec (config hash {saved.get('config_hash')}, this one {h})"])
        resumed = saved["state"]
        problem = resumed["scene"].layout_problem()
        if problem is not None:
            raise SpecError([f"--resume: the checkpoint in {str(out)!r} was written by "
                             f"another cdem engine ({problem}); rerun without --resume"])
        at = resumed["steps"]
        # run.h5 first (a missing or damaged one refuses the resume before the table is
        # touched), then the table's rows up to the checkpoint
        state["run"] = _run_writer(out / "run.h5", resumed["scene"], spec, h, sample,
                                   resume_step=at)
        with open(csv_path, newline="") as fh:   # the rows up to the checkpoint, kept
            kept = [r for r in csv.DictReader(fh) if int(r["step"]) <= at]
        tmp = out / ".stress_strain.csv.tmp"
        with open(tmp, "w", newline="") as fh:
            table = csv.DictWriter(fh, fieldnames=list(resumed["rows"][0]) if kept else [])
            if kept:
                table.writeheader()
                table.writerows(kept)
        os.replace(tmp, csv_path)
        state["file"] = open(csv_path, "a", newline="")
        if kept:
            state["writer"] = csv.DictWriter(state["file"], fieldnames=list(kept[0]))
        state["rows"] = len(kept)
        for name in ("summary.json", "stress-strain.png", "run.xdmf"):
            (out / name).unlink(missing_ok=True)
    else:
        for name in RUN_FILES_3D:
            (out / name).unlink(missing_ok=True)

    def snapshot(scene, step):
        if state["run"] is None:
            state["run"] = _run_writer(out / "run.h5", scene, spec, h, sample)
        _snapshot3(state["run"], scene, step, sample)

    def checkpoint(st):
        if state["run"] is not None:
            state["run"].flush()
        atomic_bytes(out / CHECKPOINT, pickle.dumps(
            {"state": st, "config_hash": h, "version": __version__},
            protocol=pickle.HIGHEST_PROTOCOL))

    def record(row):
        if state["writer"] is None:
            if state["file"] is None:
                state["file"] = open(csv_path, "w", newline="")
            state["writer"] = csv.DictWriter(state["file"], fieldnames=list(row))
            state["writer"].writeheader()
        if not state.get("started"):
            state["started"] = True
            height = float(sample.box[5] - sample.box[2])   # rows to eps_max, about
            progress.start("compress", int((k.eps_max * height / (k.velocity * spec.solver.dt)
                                            + 0.5 * k.ramp_time / spec.solver.dt)
                                           / k.record_every) + 1)
        state["writer"].writerow(row)
        state["file"].flush()
        if state["run"] is not None:
            state["run"].write_observables(row["step"], row["step"] * spec.solver.dt,
                                           {k: float(v) for k, v in row.items()
                                            if k != "step"})
        state["rows"] += 1
        progress.update(state["rows"], f"strain {row['strain']:.2e}, stress "
                        f"{row['stress_top']:.3g}, broken {row['broken_fraction']:.3f}")

    try:
        rows, summary = compress3d(
            sample.packed(), c.params, mu_pp=spec.contact.mu_pp, mu_pw=spec.contact.mu_pw,
            dt=spec.solver.dt, velocity=k.velocity, eps_max=k.eps_max,
            stop_fraction=k.stop_fraction, record_every=k.record_every, section=c.section,
            z=c.z, seed=spec.solver.seed, displacement=c.displacement,
            damping=c.damping_treatment, tol=spec.solver.tol, max_iter=spec.solver.max_iter,
            progress=record, max_steps=k.max_steps, snapshot_every=k.snapshot_every,
            on_snapshot=snapshot, checkpoint_every=k.checkpoint_every,
            on_checkpoint=checkpoint, resume=resumed, ramp_time=k.ramp_time)
    finally:
        if state["file"] is not None:
            state["file"].close()
            progress.done()
        if state["run"] is not None:
            state["run"].close()
    from cdem.io.xdmf import write_xdmf

    write_xdmf(out / "run.h5", out / "run.xdmf")
    summary.update({"dimension": 3, "phi": float(sample.attrs["phi"]),
                    "dt": float(spec.solver.dt), "tol": float(spec.solver.tol),
                    "wall_time_s": time.perf_counter() - t_start,
                    "cpu_time_s": time.process_time() - cpu_start,
                    "seed": spec.seed, "cdem_version": __version__, "config_hash": h,
                    "spec_yaml": resolved_yaml(spec)})
    summary.update(platen_mismatch(rows, summary))

    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(finite_or_null(summary), indent=2, default=float) + "\n")
    os.replace(tmp, out / "summary.json")
    progress.message(summary_line(out, summary))
    try:
        from cdem.plot import make_figure

        make_figure(out, kind="stress-strain")
    except ImportError:
        pass
    return out


def _run_writer(path: Path, scene, spec: ExperimentSpec, h: str, sample, resume_step=None):
    """The 3D :class:`~cdem.io.run_file.RunWriter` of ``scene``'s grains (bodies
    ``0..n-1``; each polyhedron's principal-frame vertices and its faces as triangles, a
    sphere's radius) and bonds."""
    from cdem.experiments.uniaxial3d import ROW_UNITS
    from cdem.io.run_file import RunWriter, fan_triangles

    n = len(sample.packed().radii)
    verts, vstart, vcount, radius, tris = [], [], [], [], []
    row = 0
    for b in range(n):
        shape = scene.shape(b)
        vstart.append(row)
        if np.isscalar(shape):
            vcount.append(0)
            radius.append(float(shape))
            continue
        verts.append(shape.vertices)
        tris.append(fan_triangles(shape.faces) + row)
        vcount.append(len(shape.vertices))
        radius.append(float(shape.radius))
        row += len(shape.vertices)
    bonds = scene.bonds()
    box = np.asarray(sample.box, dtype=np.float64).reshape(2, 3)
    return RunWriter(path, spec_yaml=resolved_yaml(spec), seed=spec.seed, version=__version__,
                     config_hash=h, vertices=np.concatenate(verts) if verts else
                     np.zeros((0, 3)), vstart=vstart, vcount=vcount, radius=radius,
                     bond_ij=bonds[["body_i", "body_j"]].to_numpy(), box=box,
                     observables=list(ROW_UNITS), units=ROW_UNITS,
                     triangles=np.concatenate(tris) if tris else np.zeros((0, 3), np.int64),
                     resume_step=resume_step)


def _snapshot3(writer, scene, step: int, sample) -> None:
    """One snapshot of ``scene``'s grains (bodies ``0..n-1``) at compression step
    ``step``; the box: the sample's lateral sides and the platens' faces (bodies ``n``,
    ``n + 1``)."""
    from cdem.engine import layout as L
    from cdem.prep.packing3d import WALL_THICKNESS

    n = writer.n
    pos = scene.positions
    c = scene.contacts()
    contacts = (np.column_stack((c.body_i, c.body_j, c.x, c.y, c.z, c.nx, c.ny, c.nz, c.rn,
                                 c.rt)) if len(c) else np.zeros((0, 10)))
    x0, y0, _, x1, y1, _ = (float(v) for v in sample.box)
    box = np.array([[x0, y0, pos[n][2] + 0.5 * WALL_THICKNESS],
                    [x1, y1, pos[n + 1][2] - 0.5 * WALL_THICKNESS]])
    state = scene.bond_states()
    writer.write_snapshot(step, step * scene.dt, pos[:n], scene.principal_orientations[:n],
                          scene.velocities[:n], scene.omegas[:n], state == L.ALIVE, box,
                          contacts)
    if (state != L.ALIVE).any():   # on the compression's clock, as the snapshots
        brk = scene.breakages()
        offset = scene.n_steps - step   # the scene's steps before the loading (seating)
        brk["step"] = brk["step"] - offset
        brk["time"] = brk["step"] * scene.dt
        writer.write_breakages(brk)


def check_sample_dimension(path: Path, spec: ExperimentSpec) -> None:
    """A sample given to a spec of the other dimension is refused in one line."""
    from cdem.io.sample3d import sample_dimension

    dim = sample_dimension(path)
    if dim is not None and dim != spec.dimension:
        raise SpecError([f"sample: a {dim}D sample, and the spec's dimension is "
                         f"{spec.dimension} (got {str(path)!r})"])


def compress3d_command(spec, out: Path, sample: Path | None, resume: bool, quiet: bool,
                       restart: bool) -> Path:
    """``cdem compress`` of a ``dimension: 3`` spec (:func:`cdem.runs.compress` hands it
    over): the refusals, the directory lock, the sample found, given or packed; with
    ``resume`` the run in ``out`` continued from its checkpoint (2D's refusals: no
    checkpoint, another spec, another sample)."""
    from cdem.io.lock import DirectoryLock
    from cdem.run_state import compress_state, finished, same_file_content

    refusals3d(spec)
    if sample is not None:
        read3d(Path(sample))
    if resume and sample is not None and not same_file_content(Path(sample),
                                                                out / "sample.h5"):
        raise SpecError([f"--resume, --sample: {str(sample)!r} is not the sample the run in "
                         f"{str(out)!r} was started with; resume without --sample"])

    def refuse_a_run():
        if resume:
            compress_state(out, resume, restart, spec, CHECKPOINT)
        elif not restart and any((out / name).exists() for name in RUN_FILES_3D[:2]):
            raise SpecError([f"out: {str(out)!r} holds a run already; continue it with "
                             "--resume, start it again with --restart, or choose another -o"])

    refuse_a_run()
    with DirectoryLock(out, "cdem compress"):
        refuse_a_run()  # again, now that it is ours
        if resume and finished(out, spec):  # nothing to run: complete what a kill left
            from cdem.progress import Progress

            if not (out / "stress-strain.png").exists():   # (drawn after summary.json)
                from cdem.plot import make_figure

                make_figure(out, kind="stress-strain")
            summary = json.loads((out / "summary.json").read_text())
            Progress(quiet).message(f"run: {out}: finished already ({summary['steps']} "
                                    f"steps, {summary['stop_reason']}); nothing to resume")
            return out
        if resume:
            return compress3d_run(spec, out, out / "sample.h5", quiet, resume=True)
        source = Path(sample) if sample is not None else None
        if source is None and (out / "sample.h5").exists():
            from cdem.io.sample3d import sample_dimension

            existing = out / "sample.h5"
            if sample_dimension(existing) == 3:  # packed here from the same packing spec
                try:
                    theirs = load_spec(None, data=yaml.safe_load(read3d(existing).spec_yaml))
                    if packing_key(theirs) == packing_key(spec):
                        source = existing
                except SpecError:
                    pass  # damaged or of an older spec: packed again, as in 2D
        if source is None and spec.packing is None:
            raise SpecError(["packing: needed to pack a sample first, or give --sample "
                             "(got none)"])
        return compress3d_run(spec, out, source, quiet)
