"""Figures of samples and runs; with :mod:`cdem.plot3d` (the 3D figures, drawn through
:func:`make_figure` too) the only modules of cdem that import matplotlib.

:func:`make_figure` draws one figure kind from a sample file (``sample.h5``), a run
directory or a run file (``run.h5``, whose directory is the run directory):

- ``sample``: grains, cohesive network, platens (``sample.h5``; broken bonds at the
  last snapshot of ``run.h5`` in red when there is one);
- ``orientations``: rose diagrams of contact and cohesive normals at the start, the
  peak and the end of a run (``run.h5``, ``summary.json`` or ``stress_strain.csv``),
  or of a sample (``sample.h5``);
- ``stress-strain``: platen stresses and broken fraction against strain
  (``stress_strain.csv``, ``summary.json`` if present);
- ``broken-map``: interactions broken up to four strains around the peak
  (``sample.h5``, ``run.h5`` ``/breakages``, ``stress_strain.csv``);
- ``movie``: one frame per snapshot of ``run.h5`` (at most :data:`MOVIE_FRAMES`), with
  the stress-strain curve beside (GIF, or MP4 with ffmpeg).

Broken counts are of cohesive interactions (two per bonded pair of grains), the
pairs beside where the figure draws pairs.

Figures are written to a temporary file beside the target and renamed.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib

if "matplotlib.pyplot" not in sys.modules:  # headless; never switch an interactive session
    matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.animation import FFMpegWriter, PillowWriter  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import FuncFormatter, MaxNLocator  # noqa: E402
from PIL import Image  # noqa: E402

KINDS = ("sample", "orientations", "stress-strain", "broken-map", "movie")
RUN_KINDS = ("stress-strain", "broken-map", "movie")
DPI = 150
# Movie: pixels per inch, frames per second, long side (px), frames at most.
MOVIE_DPI, MOVIE_FPS, MOVIE_LONG_SIDE, MOVIE_FRAMES = 100, 5, 1080, 40
MOVIE_SIDE = 4.0  # in: the column of the stress-strain inset
X_LABEL, Y_LABEL = "x (d)", "y (d)"
STRAIN_LABEL, STRESS_LABEL = "strain", "stress (E_mu)"
GRAIN = {"facecolor": "0.85", "edgecolor": "0.4", "linewidths": 0.3}
BOND, BROKEN, CONTACT, FRAME_MARK = "tab:blue", "tab:red", "tab:orange", "tab:purple"
PHASES = ("start", "peak", "end")  # the snapshots of a run's roses
RADIAL_LABELS_AT = 67.5  # degrees: the ray of a rose's radial tick labels
MODE_COLOURS = {0: ("tension", "tab:red"), 1: ("shear", "tab:blue")}
CSV_COLUMNS = ("step", "strain", "stress_top", "stress_bottom", "broken_fraction",
               "broken_tension", "broken_shear")


class PlotInputError(ValueError):
    """Bad input; str(err) is one line 'key: message (got value)'."""


@dataclass
class _Source:
    """What ``path`` points at: a sample file and/or a run directory."""

    sample: Path | None   # sample file (may not exist in a run directory)
    run_dir: Path | None
    run_file: Path | None  # run.h5 (may not exist)
    default_kind: str


def _h5_format(path: Path) -> str:
    """'sample', 'run' or '' for an HDF5 file; PlotInputError if not HDF5."""
    import h5py

    try:
        f = _open_h5(path)
    except OSError:
        raise PlotInputError(f"path: not an HDF5 file (got {str(path)!r})") from None
    with f:
        if f.attrs.get("format") == "cdem-sample":
            return "sample"
        return "run" if isinstance(f.get("h5md"), h5py.Group) else ""


def _open_h5(path: Path):
    import h5py

    try:
        return h5py.File(path, "r")
    except OSError:  # being written by a SWMR writer
        return h5py.File(path, "r", libver="latest", swmr=True)


def _resolve(path) -> _Source:
    path = Path(path)
    if path.is_dir():
        sample, run_file = path / "sample.h5", path / "run.h5"
        has_run = run_file.exists() or (path / "stress_strain.csv").exists()
        if not has_run and not sample.exists():
            raise PlotInputError("path: not a run directory, no sample.h5, run.h5 or "
                                 f"stress_strain.csv in it (got {str(path)!r})")
        return _Source(sample, path, run_file, "stress-strain" if has_run else "sample")
    if not path.is_file():
        raise PlotInputError(f"path: no such file or directory (got {str(path)!r})")
    fmt = _h5_format(path)
    if fmt == "sample":
        return _Source(path, None, None, "sample")
    if fmt == "run":
        return _Source(path.parent / "sample.h5", path.parent, path, "stress-strain")
    raise PlotInputError(f"path: not a cdem sample file or run file (got {str(path)!r})")


def _writable(path: Path) -> Path:
    """``path`` if its directory can be written, else :class:`PlotInputError`."""
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise PlotInputError(f"out: directory cannot be written (got {str(path.parent)!r}); "
                             "give -o a writable place")
    return path


def _out_path(src: _Source, kind: str, out) -> Path:
    name = "movie.gif" if kind == "movie" else f"{kind}.png"
    if src.run_dir is None:
        default = src.sample.with_name(f"{src.sample.stem}-{name}")
    else:
        default = src.run_dir / name
    if out is None:
        return _writable(default)
    out = Path(out)
    if out.is_dir():
        return _writable(out / default.name)
    if not out.parent.is_dir():
        raise PlotInputError(f"out: directory does not exist (got {str(out)!r})")
    suffix = out.suffix.lower().lstrip(".")
    if kind == "movie":
        if suffix not in ("gif", "mp4"):
            raise PlotInputError(f"out: a movie is written as .gif or .mp4 (got {str(out)!r})")
        if suffix == "mp4" and shutil.which("ffmpeg") is None:
            raise PlotInputError(f"out: writing an MP4 needs ffmpeg, which is not installed; "
                                 f"write a .gif instead (got {str(out)!r})")
    elif suffix not in Figure().canvas.get_supported_filetypes():
        raise PlotInputError(f"out: unsupported image format {out.suffix!r} (got {str(out)!r})")
    return _writable(out)


def make_figure(path, kind: str | None = None, out=None, *, x: str | None = None,
                y: str | None = None, hue: str | None = None, normalise: bool = False) -> Path:
    """Draw figure ``kind`` of ``path`` (sample file, run directory or run file).

    A directory holding ``results.csv`` is a sweep directory: :func:`sweep_figure`
    draws it (kinds ``sweep``, the default, and ``curves``; ``x, y, hue, normalise``);
    one holding ``calibration.csv`` a calibration: :func:`calibration_figure`.

    ``kind`` defaults to ``sample`` for a sample file or a directory holding only a
    sample, ``stress-strain`` otherwise. ``out`` defaults to ``<run dir>/<kind>.png``
    (``movie.gif`` for a movie) or, for a sample file, ``<stem>-<kind>.png`` beside it;
    an existing directory as ``out`` gets that default name. Returns the path written.
    Raises :class:`PlotInputError` on an unknown kind or missing or wrong inputs.
    """
    if Path(path).is_dir() and (Path(path) / "calibration.csv").is_file() and kind in (
            None, *CALIBRATION_KINDS):
        return calibration_figure(path, out=out)
    if kind in CALIBRATION_KINDS:
        raise PlotInputError(f"kind: {kind} needs a calibration directory holding "
                             f"calibration.csv (got {str(path)!r})")
    if Path(path).is_dir() and (Path(path) / "results.csv").is_file():
        return sweep_figure(path, "sweep" if kind is None else kind, x=x, y=y, hue=hue,
                            normalise=normalise, out=out)
    if kind in SWEEP_KINDS:
        raise PlotInputError(f"kind: {kind} needs a sweep directory holding results.csv "
                             f"(got {str(path)!r})")
    src = _resolve(path)
    kind = src.default_kind if kind is None else kind
    if kind not in KINDS:
        raise PlotInputError(f"kind: unknown figure kind (got {kind!r}); one of "
                             f"{', '.join(KINDS)}")
    if kind in RUN_KINDS and src.run_dir is None:
        raise PlotInputError(f"kind: {kind} needs a run directory or run.h5, not a sample "
                             f"file (got {str(path)!r})")
    if _dimension(src) == 3 and kind != "stress-strain":
        if kind == "movie":
            raise PlotInputError(f"kind: movie draws 2D runs only; a 3D run opens in "
                                 f"ParaView (run.xdmf) (got {str(path)!r})")
        out = _out_path(src, kind, out)
        fig = {"sample": _sample3d, "orientations": _orientations3d,
               "broken-map": _broken_map3d}[kind](src)
        return _write_atomic(out, lambda tmp: fig.savefig(tmp, dpi=DPI))
    out = _out_path(src, kind, out)
    if kind == "movie":
        return _write_atomic(out, lambda tmp: _movie(src, tmp))
    fig = {"sample": _sample_figure, "orientations": _orientations_figure,
           "stress-strain": _stress_strain_figure, "broken-map": _broken_map_figure}[kind](src)
    return _write_atomic(out, lambda tmp: fig.savefig(tmp, dpi=DPI))


def _dimension(src: _Source) -> int:
    """3 for a 3D sample or run (the sample's ``dimension`` attribute, else the run file's
    box), else 2."""
    from cdem.io.sample3d import sample_dimension

    if src.sample is not None and src.sample.is_file():
        return sample_dimension(src.sample) or 2
    if _has_run_file(src):
        with _run_file(src) as f:
            return int(np.ravel(f["particles/grains/box"].attrs.get("dimension", 2))[0])
    return 2


def _read_sample3d(src: _Source):
    from cdem.io.sample import SampleFileError
    from cdem.io.sample3d import read_sample3d

    if src.sample is None or not src.sample.is_file():
        raise PlotInputError(f"sample.h5: no such file (got {str(src.sample)!r})")
    try:
        return read_sample3d(src.sample)
    except SampleFileError as err:
        raise PlotInputError(str(err)) from None


def _sample3d(src: _Source) -> Figure:
    from cdem.plot3d import sample_figure

    s = _read_sample3d(src)
    return sample_figure(s.packed(), s.attrs)


def _broken_map3d(src: _Source) -> Figure:
    from cdem.plot3d import broken_map_figure

    with _run_file(src) as f:
        b = f["breakages"]
        k = len(b["step"])
        brk = {name: b[name][:k] for name in ("step", "x", "y", "z", "mode")}
    keep = brk["step"] >= 0
    brk = {name: col[keep] for name, col in brk.items()}
    box = _read_sample3d(src).packed().box
    peak = _peak_step(src)
    return broken_map_figure(brk, box, peak, f"breakages of {src.run_dir} (peak at step "
                             f"{peak:.0f})")


def _orientations3d(src: _Source) -> Figure:
    from cdem.plot3d import orientations_figure

    if not _has_run_file(src):
        from scipy.spatial import cKDTree

        p = _read_sample3d(src).packed()
        pos, r = p.positions, p.radii
        pairs = np.array(sorted(cKDTree(pos).query_pairs(3.0 * r.max())), dtype=np.int64)
        pairs = pairs.reshape(-1, 2)
        near = (np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
                <= 1.5 * (r[pairs[:, 0]] + r[pairs[:, 1]]))
        pairs = pairs[near]
        return orientations_figure([("sample", np.zeros((0, 3)),
                                     pos[pairs[:, 1]] - pos[pairs[:, 0]])])
    peak = _peak_step(src)
    panels = []
    with _run_file(src) as f:
        step = _snapshot_steps(f, src)
        offset = f["contacts/offset"][()]
        bonds = f["connectivity/bonds"][()]
        n = f["particles/grains/id"].shape[0]
        picks = _rose_snapshots(step, offset, peak)
        for phase, t in zip(PHASES, picks, strict=True):
            if t in picks[:PHASES.index(phase)]:   # one snapshot for two stages: once
                continue
            rows = f["contacts/rows"][offset[t]:offset[t + 1]]
            grain = (rows[:, 0] < n) & (rows[:, 1] < n)
            pos = f["particles/grains/position/value"][t]
            alive = f["connectivity/bond_alive/value"][t].astype(bool)
            pairs = np.unique(np.sort(bonds[alive], axis=1), axis=0) if len(bonds) else \
                np.zeros((0, 2), np.int64)
            panels.append((f"{phase}, step {int(step[t])}", rows[grain][:, 5:8],
                           pos[pairs[:, 1]] - pos[pairs[:, 0]]))
    return orientations_figure(panels)


def _write_atomic(out: Path, write) -> Path:
    """``write(tmp)`` to a temporary file beside ``out``, then rename it to ``out``;
    nothing is left behind if ``write`` fails."""
    tmp = out.with_name(f".{out.stem}.{os.getpid()}.tmp{out.suffix}")
    try:
        write(tmp)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


# -- reading ---------------------------------------------------------------------------

def _read_sample(src: _Source):
    from cdem.io.sample import SampleFileError, read_sample

    try:
        return read_sample(src.sample)
    except SampleFileError as err:
        raise PlotInputError(str(err)) from None


def _read_csv(src: _Source):
    import pandas as pd

    path = src.run_dir / "stress_strain.csv"
    if not path.is_file():
        raise PlotInputError(f"stress_strain.csv: no such file in the run directory "
                             f"(got {str(src.run_dir)!r})")
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError):
        raise PlotInputError(f"stress_strain.csv: not a CSV table (got {str(path)!r})") from None
    missing = [c for c in CSV_COLUMNS if c not in df.columns]
    if missing:
        raise PlotInputError(f"stress_strain.csv: missing columns {', '.join(missing)} "
                             f"(got {str(path)!r})")
    if len(df) == 0:
        raise PlotInputError(f"stress_strain.csv: no rows (got {str(path)!r})")
    try:
        return df.astype({c: float for c in CSV_COLUMNS})
    except ValueError:
        raise PlotInputError(f"stress_strain.csv: non-numeric values (got {str(path)!r})") \
            from None


def _read_summary(src: _Source) -> dict:
    """summary.json as floats (nan for null); {} when there is none yet."""
    path = src.run_dir / "summary.json"
    if not path.is_file():
        return {}
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError):
        raw = None
    if not isinstance(raw, dict):
        raise PlotInputError(f"summary.json: not a JSON object (got {str(path)!r})")
    out = {}
    for key in ("E_M", "E_M_r2", "E_M_intercept", "nu_M", "peak_stress", "peak_strain",
                "peak_step", "max_stress_mismatch_pre_peak",
                "max_stress_mismatch_mean_pre_peak"):
        value = raw.get(key)
        out[key] = float(value) if isinstance(value, (int, float)) else math.nan
    rng = raw.get("fit_strain_range")
    ok = isinstance(rng, list) and len(rng) == 2 and all(isinstance(v, (int, float))
                                                         for v in rng)
    out["fit_strain_range"] = [float(v) for v in rng] if ok else None
    return out


def _run_file(src: _Source):
    path = src.run_file
    if path is None or not path.is_file():
        raise PlotInputError(f"run.h5: no such file in the run directory "
                             f"(got {str(src.run_dir)!r})")
    try:
        f = _open_h5(path)
    except OSError:
        raise PlotInputError(f"run.h5: not an HDF5 file (got {str(path)!r})") from None
    if "particles/grains/position" not in f or "breakages" not in f:
        f.close()
        raise PlotInputError(f"run.h5: not a cdem run file (got {str(path)!r})")
    return f


def _has_run_file(src: _Source) -> bool:
    return src.run_file is not None and src.run_file.is_file()


def _broken_last(src: _Source) -> tuple[int, np.ndarray] | None:
    """Interactions broken at the last snapshot of run.h5, and their grain pairs (k, 2)."""
    if not _has_run_file(src):
        return None
    with _run_file(src) as f:
        t = len(f["particles/grains/position/step"])
        if t == 0:
            return None
        alive = f["connectivity/bond_alive/value"][t - 1].astype(bool)
        return int((~alive).sum()), np.unique(f["connectivity/bonds"][()][~alive], axis=0)


def _snapshot_steps(f, src: _Source) -> np.ndarray:
    """Steps of the snapshots of the open run file; PlotInputError if there is none."""
    step = f["particles/grains/position/step"][()]
    if len(step) == 0:
        raise PlotInputError(f"run.h5: no snapshot written yet (got {str(src.run_file)!r})")
    return step


def _strains(src: _Source, step, height) -> np.ndarray:
    """Strain at ``step``: interpolated in stress_strain.csv, else from the box
    ``height`` against the first snapshot's."""
    if (src.run_dir / "stress_strain.csv").is_file():
        df = _read_csv(src)
        return np.interp(step, df["step"].to_numpy(), df["strain"].to_numpy())
    return 1.0 - np.asarray(height) / height[0]


def _peak_step(src: _Source) -> float:
    """The peak's step: summary.json's ``peak_step``, else the step of the peak row of
    stress_strain.csv."""
    summary = _read_summary(src)
    if np.isfinite(summary.get("peak_step", math.nan)):
        return summary["peak_step"]
    df = _read_csv(src)
    return float(df["step"].iloc[_curve(df, summary)[1]])


def _plural(n: int, noun: str) -> str:
    """'1 contact', '2 contacts'."""
    return f"{n} {noun}{'s' * (n != 1)}"


def _count_label(interactions: int, pairs: int, of: tuple[int, int] | None = None) -> str:
    """'120 interactions (70 pairs)', or with ``of`` totals '120 of 500 interactions
    (70 of 250 pairs)'."""
    if of is None:
        return f"{_plural(interactions, 'interaction')} ({_plural(pairs, 'pair')})"
    return f"{interactions} of {of[0]} interactions ({pairs} of {of[1]} pairs)"


def _breakages(src: _Source) -> dict:
    with _run_file(src) as f:
        b = f["breakages"]
        k = len(b["step"])
        cols = {name: b[name][:k] for name in ("step", "body_i", "body_j", "x", "y", "mode")}
    keep = cols["step"] >= 0
    return {name: col[keep] for name, col in cols.items()}


# -- drawing helpers -------------------------------------------------------------------

def _grains(ax, sample):
    polys = [sample.world_vertices(k) for k in range(sample.n_particles)]
    ax.add_collection(PolyCollection(polys, **GRAIN))


def _platens(ax, box, **kw):
    x0, y0, x1, y1 = box
    return [ax.plot([x0, x1], [y, y], color="k", linewidth=2, **kw)[0] for y in (y0, y1)]


def _segments(position, pairs, n):
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    pairs = pairs[(pairs < n).all(axis=1)]
    return position[pairs]


def _frame(ax, box):
    """Limits of ``box`` with a margin, equal aspect, axes labelled in d."""
    x0, y0, x1, y1 = box
    pad = 0.03 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)


def _figsize(box, panels=1, max_width=10.0, max_height=7.0):
    """Figure size (in) for ``panels`` side by side of ``box``'s aspect, plus titles."""
    x0, y0, x1, y1 = box
    aspect = (x1 - x0) / max(y1 - y0, 1e-12)
    height = min(max_height, max_width / (panels * aspect))
    return (max(3.0, panels * height * aspect + 0.8), height + 1.2)


def _fmt(value, spec=".4g"):
    return "n/a" if value is None or not np.isfinite(value) else format(value, spec)


# -- kinds -----------------------------------------------------------------------------

def _sample_figure(src: _Source) -> Figure:
    from cdem.io.sample import phi_label, sample_phi

    s = _read_sample(src)
    broken = _broken_last(src)
    fig = Figure(figsize=_figsize(s.box), layout="constrained")
    ax = fig.add_subplot()
    _grains(ax, s)
    ax.add_collection(LineCollection(_segments(s.position, s.pairs, s.n_particles),
                                     colors=BOND, linewidths=0.6))
    label = f"cohesive: {_count_label(len(s.interactions), len(s.pairs))}"
    handles = [Line2D([], [], color=BOND, lw=0.6, label=label)]
    if broken is not None:
        n_broken, pairs = broken
        ax.add_collection(LineCollection(_segments(s.position, pairs, s.n_particles),
                                         colors=BROKEN, linewidths=1.2))
        label = f"broken at the last snapshot: {_count_label(n_broken, len(pairs))}"
        handles.append(Line2D([], [], color=BROKEN, lw=1.2, label=label))
    _platens(ax, s.box)
    _frame(ax, s.box)
    a = s.attrs
    phi = phi_label(sample_phi(s), digits=3) if "phi" in a else "n/a"
    ax.set_title(f"N = {s.n_particles}{_shape_label(s)}, phi = {phi}, "
                 f"z = {_fmt(float(a.get('z', np.nan)), '.2f')}")
    fig.legend(handles=handles, loc="outside lower center", ncols=1, fontsize="small")
    return fig


def _shape_label(sample) -> str:
    """`` pentagon``, `` random_convex (7)``, `` voronoi (gap 0.026 d)``: the grains'
    shape from the sample's ``/shape`` group (empty for a sample written before it)."""
    info = sample.shape_info
    if not info:
        return ""
    shape = str(info.get("shape", ""))
    nv = info.get("n_vertices")
    if shape in ("polygon", "random_convex") and not isinstance(nv, (str, bytes)):
        shape += f" ({int(nv)})"
    if "cell_gap" in info:
        shape += f" (gap {float(info['cell_gap']):.3g} d)"
    return f" {shape}"


@dataclass
class _Rose:
    """One rose diagram: ``counts`` of ``unit`` (e.g. 'contacts') over the bins
    ``edges`` of [0, pi); its radius is the fraction of them in each bin."""

    counts: np.ndarray
    edges: np.ndarray
    unit: str
    colour: str
    title: str


def _orientations_figure(src: _Source) -> Figure:
    """Roses at the start, peak and end of the run when there is a run file, else of
    the sample."""
    if _has_run_file(src):
        return _roses_figure(_run_roses(src), ncols=len(PHASES),
                             title="contact normals (top) and intact cohesive "
                                   "interactions (bottom)")
    return _roses_figure(_sample_roses(src), ncols=2)


def _sample_roses(src: _Source) -> list[_Rose]:
    s = _read_sample(src)
    st, roses = s.statistics, []
    for key, fabric, unit, colour in (("contact_histogram", "fabric_contacts", "contacts",
                                       CONTACT),
                                      ("bond_histogram", "fabric_bonds", "pairs", BOND)):
        counts = np.asarray(st.get(key, []), dtype=float).ravel()
        edges = np.asarray(st.get("orientation_edges", []), dtype=float).ravel()
        if len(edges) != len(counts) + 1:
            edges = np.linspace(0.0, np.pi, len(counts) + 1)
        n = int(counts.sum())
        what = (f"contact normals: {_plural(n, 'contact')}" if unit == "contacts" else
                f"cohesive normals: {_count_label(len(s.interactions), n)}")
        a = _fmt(float(s.attrs.get(fabric, np.nan)), ".3f")
        roses.append(_Rose(counts, edges, unit, colour, f"{what}\nfabric anisotropy a = {a}"))
    return roses


def _rose_snapshots(step, offset, peak_step) -> list[int]:
    """Snapshots of the start (the first with contact rows: none are recorded before
    the first step; the first snapshot if none has any), the peak (nearest
    ``peak_step``) and the end."""
    with_contacts = np.flatnonzero(np.diff(offset[:len(step) + 1]) > 0)
    start = int(with_contacts[0]) if len(with_contacts) else 0
    return [start, int(np.argmin(np.abs(step - peak_step))), len(step) - 1]


def _run_roses(src: _Source) -> list[_Rose]:
    from cdem.analysis.orientations import snapshot_orientations

    peak = _peak_step(src)
    with _run_file(src) as f:
        step = _snapshot_steps(f, src)
        height = f["particles/grains/box/edges/value"][:len(step), 1]
        picks = _rose_snapshots(step, f["contacts/offset"][()], peak)
        stats = [snapshot_orientations(f, t) for t in picks]
    strain = _strains(src, step, height)[picks]
    contacts, bonds = [], []
    for phase, o, eps in zip(PHASES, stats, strain, strict=True):
        when = f"{phase}: step {o['step']}, strain {_fmt(eps, '.3g')}"
        n = _plural(int(o["contact_histogram"].sum()), "contact")
        contacts.append(_Rose(o["contact_histogram"], o["edges"], "contacts", CONTACT,
                              f"{when}\n{n}, a = {_fmt(o['fabric_contacts'], '.3f')}"))
        n = _count_label(int(o["bond_histogram"].sum()), o["n_bond_pairs"])
        bonds.append(_Rose(o["bond_histogram"], o["edges"], "intact interactions", BOND,
                           f"{when}\nintact: {n}, a = {_fmt(o['fabric_bonds'], '.3f')}"))
    return contacts + bonds


def _roses_figure(roses: list[_Rose], ncols: int, title: str | None = None) -> Figure:
    """``roses`` on a grid of ``ncols`` columns; roses of one unit share their radial
    scale."""
    nrows = -(-len(roses) // ncols)
    fig = Figure(figsize=(4.4 * ncols, 4.9 * nrows), layout="constrained")
    axes = [fig.add_subplot(nrows, ncols, k + 1, projection="polar")
            for k in range(len(roses))]
    top = {}
    for ax, rose in zip(axes, roses, strict=True):
        top[rose.unit] = max(top.get(rose.unit, 0.0), _rose(ax, rose))
    for ax, rose in zip(axes, roses, strict=True):
        if rose.counts.sum() > 0:
            _radial_scale(ax, top[rose.unit])
    if title:
        fig.suptitle(title)
    return fig


def _rose(ax, rose: _Rose) -> float:
    """Draw ``rose`` (mirrored onto [pi, 2 pi)) with its radial scale; its largest
    fraction, 0 if it counts nothing."""
    ax.set_title(rose.title, fontsize="medium")
    total = rose.counts.sum()
    if total == 0:
        ax.set_yticklabels([])
        ax.text(0.5, 0.5, "none", transform=ax.transAxes, ha="center", va="center")
        return 0.0
    frac, left = rose.counts / total, rose.edges[:-1]
    ax.bar(np.concatenate((left, left + np.pi)), np.tile(frac, 2),
           width=np.tile(np.diff(rose.edges), 2), align="edge", color=rose.colour,
           edgecolor="k", linewidth=0.3)
    width = np.degrees(np.diff(rose.edges).mean())
    ax.set_xlabel(f"radius: share of the {rose.unit} in each {width:.3g}° bin")
    return float(frac.max())


def _radial_scale(ax, top: float) -> None:
    """Radius from 0 to a little over ``top``; three or so rings labelled in %, on a
    white ground over the bars."""
    ticks = MaxNLocator(3).tick_values(0.0, top)
    ax.set_rlim(0.0, 1.1 * top)
    ax.set_rticks(ticks[(ticks > 0) & (ticks <= 1.1 * top)])
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{100 * v:.3g} %"))
    ax.set_rlabel_position(RADIAL_LABELS_AT)
    for tick in ax.yaxis.get_major_ticks():
        tick.label1.set_fontsize("small")
        tick.label1.set_bbox({"facecolor": "white", "alpha": 0.8, "edgecolor": "none",
                              "pad": 1.0})


def _curve(df, summary):
    """Mean platen stress with its peak positive, and the peak's row."""
    stress = 0.5 * (df["stress_top"].to_numpy() + df["stress_bottom"].to_numpy())
    stress = np.nan_to_num(stress)
    if abs(stress.min()) > abs(stress.max()):
        stress = -stress
    eps = df["strain"].to_numpy()
    peak_strain = summary.get("peak_strain", math.nan)
    ipk = (int(np.argmin(np.abs(eps - peak_strain))) if np.isfinite(peak_strain)
           else int(np.argmax(stress)))
    return stress, ipk


def _stress_strain_figure(src: _Source) -> Figure:
    df, summary = _read_csv(src), _read_summary(src)
    eps = df["strain"].to_numpy()
    fig = Figure(figsize=(10, 5), layout="constrained")
    ax, side = fig.subplots(1, 2, width_ratios=(3, 1))
    ax.plot(eps, df["stress_top"], "-", color="k", lw=1.2, label="top platen")
    ax.plot(eps, df["stress_bottom"], "--", color="k", lw=1.0, label="bottom platen")
    E, b, rng = summary.get("E_M", math.nan), summary.get("E_M_intercept", 0.0), \
        summary.get("fit_strain_range")
    if np.isfinite(E) and rng is not None:
        x = np.array(rng)
        ax.plot(x, E * x + (b if np.isfinite(b) else 0.0), color="tab:green", lw=2.5,
                alpha=0.8, label="E_M fit")
    pk_eps, pk = summary.get("peak_strain", math.nan), summary.get("peak_stress", math.nan)
    if not (np.isfinite(pk_eps) and np.isfinite(pk)):
        ipk = _curve(df, summary)[1]
        pk_eps, pk = eps[ipk], float(df["stress_top"].iloc[ipk])
    ax.plot([pk_eps], [pk], "o", mfc="none", mec="tab:purple", ms=9, mew=1.5, label="peak")
    ax.set_xlabel(STRAIN_LABEL)
    ax.set_ylabel(STRESS_LABEL)
    ax2 = ax.twinx()
    ax2.plot(eps, df["broken_fraction"], color="tab:red", lw=1.2, label="broken (all)")
    ax2.plot(eps, df["broken_tension"], color="tab:red", lw=0.7, ls=":", label="tension")
    ax2.plot(eps, df["broken_shear"], color="tab:blue", lw=0.7, ls=":", label="shear")
    ax2.set_ylabel("broken fraction of interactions")
    ax2.set_ylim(bottom=0)
    _side_notes(side, [ax, ax2], _stress_strain_notes(summary, pk, pk_eps))
    return fig


def _side_notes(side, axes, text: str) -> None:
    """The legend of ``axes`` and ``text`` in the frameless axes ``side`` beside them,
    where they cover no curve."""
    handles, labels = [], []
    for ax in axes:
        h, lab = ax.get_legend_handles_labels()
        handles, labels = handles + h, labels + lab
    side.axis("off")
    side.legend(handles, labels, loc="upper left", fontsize="small", borderaxespad=0.0)
    side.text(0.0, 0.0, text, transform=side.transAxes, ha="left", va="bottom",
              fontsize="small", bbox={"boxstyle": "round", "facecolor": "white"})


def _stress_strain_notes(summary: dict, pk: float, pk_eps: float) -> str:
    """The summary's elastic fit, peak and platen mismatch, one per line."""
    def percent(key):
        value = summary.get(key)
        return _fmt(None if value is None else 100.0 * value, ".2f")

    return (f"E_M = {_fmt(summary.get('E_M'))} E_mu\n"
            f"R^2 = {_fmt(summary.get('E_M_r2'), '.4f')}\n"
            f"nu_M = {_fmt(summary.get('nu_M'), '.3f')}\n"
            f"peak: stress {_fmt(pk)} E_mu\n  at strain {_fmt(pk_eps)}\n"
            "platens differ up to the peak\n"
            f"  by {percent('max_stress_mismatch_pre_peak')} % of the peak\n"
            f"  (row means: {percent('max_stress_mismatch_mean_pre_peak')} %)")


def _panel_rows(df, summary):
    """Rows (index, label) of the four broken-map panels."""
    stress, ipk = _curve(df, summary)
    ref = stress[ipk] if stress[ipk] > 0 else 1.0
    frac = stress / ref
    before = int(np.argmax(frac[:ipk + 1] >= 0.8)) if (frac[:ipk + 1] >= 0.8).any() else ipk
    rows = [(before, "80 % of the peak, before"), (ipk, "peak")]
    for level in (0.7, 0.4):
        after = np.flatnonzero(frac[ipk + 1:] <= level)
        if len(after):
            rows.append((ipk + 1 + int(after[0]), f"{int(level * 100)} % of the peak, after"))
        else:
            rows.append((len(df) - 1, f"last recorded (not down to {int(level * 100)} %)"))
    return rows


def _broken_map_figure(src: _Source) -> Figure:
    df, summary = _read_csv(src), _read_summary(src)
    s = _read_sample(src)
    brk = _breakages(src)
    steps, eps = df["step"].to_numpy(), df["strain"].to_numpy()
    order = np.argsort(steps, kind="stable")
    b_eps = np.interp(brk["step"], steps[order], eps[order], right=np.inf)
    n = s.n_particles
    stress, _ = _curve(df, summary)
    fig = Figure(figsize=_figsize(s.box, panels=4, max_width=16.0, max_height=5.0),
                 layout="constrained")
    for k, (row, label) in enumerate(_panel_rows(df, summary)):
        ax = fig.add_subplot(1, 4, k + 1)
        _grains(ax, s)
        upto = b_eps <= eps[row] + 1e-12 * max(1.0, abs(eps[row]))
        counts = {}
        for mode, (name, colour) in MODE_COLOURS.items():
            m = upto & (brk["mode"] == mode)
            i, j = brk["body_i"][m], brk["body_j"][m]
            inside = (i < n) & (j < n)
            ax.add_collection(LineCollection(s.position[np.column_stack((i, j))[inside]],
                                             colors=colour, linewidths=1.5))
            ax.plot(brk["x"][m][~inside], brk["y"][m][~inside], ".", color=colour, ms=3)
            counts[name] = int(m.sum())
        _platens(ax, s.box)
        _frame(ax, s.box)
        modes = ", ".join(f"{c} {name}" for name, c in counts.items())
        ax.set_title(f"{label}\nstrain {_fmt(eps[row])}, stress {_fmt(stress[row], '.3g')} "
                     f"E_mu\nbroken: {_plural(sum(counts.values()), 'interaction')} ({modes})",
                     fontsize="small")
    fig.legend(handles=[Line2D([], [], color=c, lw=1.5, label=f"broken in {name}")
                        for name, c in MODE_COLOURS.values()],
               loc="outside lower center", ncols=2, fontsize="small")
    return fig


@dataclass
class _MovieData:
    """The snapshots drawn as movie frames (at most :data:`MOVIE_FRAMES`, evenly
    spread, the first and last among them) and the run's stress-strain curve."""

    step: np.ndarray        # (F,) steps of the frames
    strain: np.ndarray      # (F,)
    verts: np.ndarray       # (F, M, 2) grain outlines
    offset: np.ndarray      # (F, 2) box corner
    edges: np.ndarray       # (F, 2) box size
    wstart: np.ndarray      # (n,) first outline vertex of each grain
    wcount: np.ndarray      # (n,)
    pos: np.ndarray         # (F, n, 2)
    pairs: np.ndarray       # (p, 2) bonded grain pairs
    owner: np.ndarray       # (nb,) pair of each interaction between grains
    broken: np.ndarray      # (F, nb) interaction broken
    box: tuple              # the box holding every frame
    curve: tuple | None     # (step, strain, stress) of stress_strain.csv


def _movie_frames(t: int) -> np.ndarray:
    """Snapshot indices of the frames: all ``t`` up to :data:`MOVIE_FRAMES`, else that
    many evenly spread."""
    return np.unique(np.linspace(0, t - 1, min(t, MOVIE_FRAMES)).round().astype(np.int64))


def _read_movie(src: _Source) -> _MovieData:
    with _run_file(src) as f:
        g = f["particles/grains"]
        step = _snapshot_steps(f, src)
        frames = _movie_frames(len(step))
        height = g["box/edges/value"][:len(step), 1]
        cols = {name: g[f"{name}/value"][frames] for name in
                ("position", "vertices_world", "box/offset", "box/edges")}
        wstart, wcount = g["world_vertex_start"][()], g["world_vertex_count"][()]
        bonds = f["connectivity/bonds"][()]
        alive = f["connectivity/bond_alive/value"][frames].astype(bool)
    ok = (bonds < len(wstart)).all(axis=1)
    pairs, owner = np.unique(bonds[ok], axis=0, return_inverse=True)
    verts, offset, edges = cols["vertices_world"], cols["box/offset"], cols["box/edges"]
    lo = np.minimum(verts.min(axis=(0, 1)), offset.min(axis=0))
    hi = np.maximum(verts.max(axis=(0, 1)), (offset + edges).max(axis=0))
    curve = None
    if (src.run_dir / "stress_strain.csv").is_file():
        df = _read_csv(src)
        curve = (df["step"].to_numpy(), df["strain"].to_numpy(), _curve(df, {})[0])
    return _MovieData(step[frames], _strains(src, step, height)[frames], verts, offset, edges,
                      wstart, wcount, cols["position"], pairs.reshape(-1, 2), owner.ravel(),
                      ~alive[:, ok], (lo[0], lo[1], hi[0], hi[1]), curve)


def _movie_figsize(box) -> tuple[float, float]:
    """Figure size (in) of the grains beside the inset's column, its long side
    :data:`MOVIE_LONG_SIDE` px at :data:`MOVIE_DPI`."""
    w, h = _figsize(box, max_width=8.0, max_height=8.0)
    w += MOVIE_SIDE
    scale = MOVIE_LONG_SIDE / MOVIE_DPI / max(w, h)
    return (w * scale, h * scale)


class _MovieFrames:
    """The movie's figure: the grains, bonds and platens, with the stress-strain curve
    in a small axes beside them (:attr:`inset`); :meth:`draw` shows one frame."""

    def __init__(self, data: _MovieData):
        self.data = d = data
        self.fig = fig = Figure(figsize=_movie_figsize(d.box), layout="constrained")
        w, _ = fig.get_size_inches()
        gs = fig.add_gridspec(2, 2, width_ratios=(w - MOVIE_SIDE, MOVIE_SIDE),
                              height_ratios=(1, 1.5))
        self.ax = ax = fig.add_subplot(gs[:, 0])
        _frame(ax, d.box)
        self.polys = ax.add_collection(PolyCollection([], **GRAIN))
        self.lines = ax.add_collection(LineCollection([], linewidths=0.6))
        self.platens = _platens(ax, d.box)
        self.inset = _movie_inset(fig.add_subplot(gs[0, 1]), d)
        self.vline = self.inset.axvline(d.strain[0], color=FRAME_MARK, lw=0.8)
        self.dot = self.inset.plot([], [], "o", color=FRAME_MARK, ms=6, label="frame")[0]
        fig.legend(handles=[Line2D([], [], color=BOND, lw=0.6, label="intact pair"),
                            Line2D([], [], color=BROKEN, lw=1.2,
                                   label="pair with a broken interaction"),
                            Line2D([], [], color="k", lw=2, label="platens")],
                   loc="lower right", fontsize="small")
        self.draw(0)
        fig.draw_without_rendering()  # lay out once, then keep the layout for every frame
        fig.set_layout_engine("none")

    def __len__(self) -> int:
        return len(self.data.step)

    def draw(self, k: int) -> None:
        """Show frame ``k``."""
        d = self.data
        self.polys.set_verts([d.verts[k, s:s + c] for s, c in zip(d.wstart, d.wcount,
                                                                   strict=True)])
        pair_broken = np.zeros(len(d.pairs), bool)
        np.logical_or.at(pair_broken, d.owner, d.broken[k])
        self.lines.set_segments(d.pos[k][d.pairs])
        self.lines.set_colors([BROKEN if b else BOND for b in pair_broken])
        self.lines.set_linewidths(np.where(pair_broken, 1.2, 0.6))
        (x0, y0), (w, h) = d.offset[k], d.edges[k]
        for line, y in zip(self.platens, (y0, y0 + h), strict=True):
            line.set_data([x0, x0 + w], [y, y])
        counts = _count_label(int(d.broken[k].sum()), int(pair_broken.sum()),
                              of=(d.broken.shape[1], len(d.pairs)))
        self.ax.set_title(f"step {int(d.step[k])}, strain {_fmt(d.strain[k])}\n"
                          f"broken: {counts}")
        self.vline.set_xdata([d.strain[k], d.strain[k]])
        if d.curve is not None:
            steps, _, stress = d.curve
            self.dot.set_data([d.strain[k]], [np.interp(d.step[k], steps, stress)])


def _movie_inset(ax, d: _MovieData):
    """The small axes of the whole stress-strain curve (mean platen stress)."""
    if d.curve is not None:
        ax.plot(d.curve[1], d.curve[2], color="k", lw=1.0)
    else:
        ax.text(0.5, 0.5, "no stress_strain.csv", transform=ax.transAxes, ha="center")
        ax.set_xlim(min(d.strain.min(), 0.0), 1.05 * max(d.strain.max(), 1e-12))
        ax.set_yticks([])
    ax.set_xlabel(STRAIN_LABEL, fontsize="small")
    ax.set_ylabel(STRESS_LABEL, fontsize="small")
    ax.set_title("mean platen stress", fontsize="small")
    ax.tick_params(labelsize="x-small")
    return ax


def _movie_figure(src: _Source, frame: int = -1) -> Figure:
    """The movie's figure showing frame ``frame`` (index among its frames)."""
    frames = _MovieFrames(_read_movie(src))
    frames.draw(range(len(frames))[frame])
    return frames.fig


def _movie_palette() -> Image.Image:
    """A palette image of the movie's colours: the inks, the grounds (white, the grains'
    face) and their blends at the antialiased edges; 32 colours."""
    inks = [to_rgb(c) for c in ("k", GRAIN["edgecolor"], BOND, BROKEN, FRAME_MARK, "0.8")]
    grounds = [to_rgb(c) for c in ("white", GRAIN["facecolor"])]
    blends = [f * np.array(ink) + (1.0 - f) * np.array(ground)
              for ink in inks for ground in grounds for f in (1 / 3, 2 / 3)]
    rgb = np.round(255 * np.array(inks + grounds + blends)).astype(np.uint8)
    palette = Image.new("P", (1, 1))
    palette.putpalette(rgb.ravel().tolist())
    return palette


class _PaletteGifWriter(PillowWriter):
    """PillowWriter mapping every frame to :func:`_movie_palette` (no dithering): the
    broken bonds stay red, the GIF small, a frame in memory a byte a pixel."""

    def setup(self, fig, outfile, dpi=None):
        super().setup(fig, outfile, dpi=dpi)
        self._palette = _movie_palette()

    def grab_frame(self, **savefig_kwargs):
        super().grab_frame(**savefig_kwargs)
        self._frames[-1] = self._frames[-1].convert("RGB").quantize(
            palette=self._palette, dither=Image.Dither.NONE)


def _movie(src: _Source, tmp: Path) -> None:
    frames = _MovieFrames(_read_movie(src))
    writer = (FFMpegWriter if tmp.suffix.lower() == ".mp4" else _PaletteGifWriter)(
        fps=MOVIE_FPS)
    with writer.saving(frames.fig, str(tmp), dpi=MOVIE_DPI):
        for k in range(len(frames)):
            frames.draw(k)
            writer.grab_frame()


# -- sweep directories -----------------------------------------------------------------

SWEEP_KINDS = ("sweep", "curves", "work-precision")


# The units of the results.csv columns and grid keys that carry one (README, Units).
COLUMN_UNITS = {"E_M": "E_mu", "peak_stress": "E_mu", "cohesion.sigma_r": "E_mu",
                "cohesion.sigma_r_t": "E_mu", "cohesion.E": "E_mu", "solver.dt": "t0",
                "compression.velocity": "d/t0", "packing.wall_speed": "d/t0",
                "compression.ramp_time": "t0",
                "wall_time_s": "s", "cpu_time_s": "s", "run_wall_time_s": "s",
                "steps_per_second": "1/s"}


def column_label(name: str) -> str:
    """An axis label for a results.csv column: the name and its unit, ``(-)`` for a
    dimensionless one."""
    return f"{name} ({COLUMN_UNITS.get(name, '-')})"


def sweep_figure(path, kind: str = "sweep", x: str | None = None, y: str | None = None,
                 hue: str | None = None, normalise: bool = False, out=None) -> Path:
    """Draw a figure of the sweep directory ``path`` (``results.csv``, ``runs/<id>/``).

    - ``sweep``: metric ``y`` (a column of ``results.csv``; default ``E_M``) against
      ``x`` (a grid key or any column; default the first grid key), mean over the ok
      runs at each ``x`` with the standard deviation (over replicates) as error bars;
      one line per value of ``hue`` (default the second grid key, when ``x`` is the
      first). Default file
      ``sweep-<y>-vs-<x>[-by-<hue>].png``.
    - ``curves``: the stress-strain curves (mean platen stress) of every run with a
      ``runs/<id>/stress_strain.csv``, coloured by ``hue`` when given; ``normalise``
      divides stress and strain by their values at each curve's peak. Default file
      ``curves.png`` (``curves-normalised.png``).
    - ``work-precision``: the relative error of ``y`` (default ``E_M``) against the
      run of the smallest ``solver.dt`` / ``solver.tol`` over the cost ``x`` (default
      the CPU time); refused unless one of these is a grid key. Default file
      ``work-precision-<y>.png``.

    Returns the path written; :class:`PlotInputError` names the option at fault.
    """
    path = Path(path)
    table_path = path / "results.csv"
    if not table_path.is_file():
        raise PlotInputError(f"path: not a sweep directory, no results.csv in it "
                             f"(got {str(path)!r})")
    if kind not in SWEEP_KINDS:
        raise PlotInputError(f"kind: unknown sweep figure kind (got {kind!r}); one of "
                             f"{', '.join(SWEEP_KINDS)}")
    from pandas.api.types import is_numeric_dtype

    df = _read_results(table_path)
    if not (df.status == "ok").any():
        counts = df.status.value_counts()
        raise PlotInputError("results.csv: no run has finished ok yet, nothing to draw (got "
                             + ", ".join(f"{n} {s}" for s, n in counts.items()) + ")")
    keys = _grid_keys(df)
    metrics = [c for c in df.columns if c not in keys and c not in ("run_id", "status", "seed")
               and is_numeric_dtype(df[c]) and df[c].notna().any()]
    hint = {"--x": f"grid keys: {', '.join(keys) or 'none'}",
            "--hue": f"grid keys: {', '.join(keys) or 'none'}",
            "--y": f"metrics: {', '.join(metrics)}"}
    if kind == "sweep":  # defaults: E_M against the first grid key, by the second
        if x is None and not keys:
            raise PlotInputError(f"--x: the sweep has no grid key to default to; give --x "
                                 f"KEY, one of the columns (got none); {hint['--y']}")
        x = keys[0] if x is None else x
        y = "E_M" if y is None else y
        if hue is None and len(keys) > 1 and x == keys[0]:
            # the next key that varies at a fixed x: a key linked to x (one axis of the
            # grid, "a, b": [[a1, b1], ...]) would draw one point a line
            hue = next((k for k in keys[1:] if df.groupby(x)[k].nunique().max() > 1), None)
    for option, value in (("--x", x), ("--y", y), ("--hue", hue)):
        if value is not None and value not in df.columns:
            raise PlotInputError(f"{option}: no such column in results.csv (got {value!r}); "
                                 f"{hint[option]}")
    if kind == "sweep":
        name = f"sweep-{y}-vs-{x}" + (f"-by-{hue}" if hue else "") + ".png"
        fig = _sweep_metric_figure(df, x, y, hue)
    elif kind == "work-precision":
        name = f"work-precision-{y or 'E_M'}.png"
        # CPU time where the runs recorded it (other processes do not inflate it).
        cost = "cpu_time_s" if "cpu_time_s" in df.columns else "wall_time_s"
        fig = _work_precision_figure(df, keys, y or "E_M", x or cost)
    else:
        name = "curves-normalised.png" if normalise else "curves.png"
        fig = _sweep_curves_figure(path, df, keys, hue, normalise)
    out = path / name if out is None else Path(out)
    if out.is_dir():
        out = out / name
    elif out != path / name:
        out = _out_path(_Source(None, path, None, kind), kind, out)  # checks dir and format
    return _write_atomic(_writable(out), lambda tmp: fig.savefig(tmp, dpi=DPI))


def _read_results(path: Path):
    import pandas as pd

    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError):
        raise PlotInputError(f"results.csv: not a CSV table (got {str(path)!r})") from None
    missing = [c for c in ("run_id", "status", "seed") if c not in df.columns]
    if missing:
        raise PlotInputError(f"results.csv: missing columns {', '.join(missing)} "
                             f"(got {str(path)!r})")
    if len(df) == 0:
        raise PlotInputError(f"results.csv: no rows yet (got {str(path)!r})")
    return df


def _grid_keys(df) -> list[str]:
    """The grid keys: the columns between ``status`` and ``seed``."""
    cols = list(df.columns)
    return cols[cols.index("status") + 1:cols.index("seed")]


def _hue_groups(df, hue):
    if hue is None:
        return [(None, df)]
    return list(df.groupby(hue, sort=True, dropna=False))


def _sweep_metric_figure(df, x, y, hue) -> Figure:
    import pandas as pd

    ok = df[df["status"] == "ok"].copy()
    if ok.empty:
        raise PlotInputError("results.csv: no run with status ok to plot (got "
                             f"{len(df)} failed)")
    ok[y] = pd.to_numeric(ok[y], errors="coerce")
    if ok[y].isna().all():
        raise PlotInputError(f"--y: no numeric values in that column (got {y!r})")
    xs = pd.to_numeric(ok[x], errors="coerce")
    categorical = xs.isna().any()
    if categorical:  # strings (e.g. section: voronoi / radius): evenly spaced, in order
        levels = list(dict.fromkeys(ok[x].astype(str)))
        ok["_x"] = ok[x].astype(str).map({v: k for k, v in enumerate(levels)})
    else:
        ok["_x"] = xs
    fig = Figure(figsize=(7, 5), layout="constrained")
    ax = fig.add_subplot()
    counts = []
    for value, group in _hue_groups(ok, hue):
        stats = group.groupby("_x")[y].agg(["mean", "std", "count"]).sort_index()
        counts += list(stats["count"])
        ax.errorbar(stats.index, stats["mean"], yerr=stats["std"].fillna(0.0), marker="o",
                    capsize=3, lw=1.2, label=None if hue is None else f"{hue} = {value}")
    if categorical:
        ax.set_xticks(range(len(levels)), levels)
    ax.set_xlabel(column_label(x))
    ax.set_ylabel(column_label(y))
    lo, hi = min(counts), max(counts)
    ax.set_title(f"{y}: mean and std over {lo if lo == hi else f'{lo}-{hi}'} run"
                 f"{'s' * (hi > 1)} per point", fontsize="medium")
    if hue is not None:
        ax.legend(fontsize="small")
    return fig


def _natural(value):
    """A sort key: numbers by value, before anything else by its text."""
    import numbers

    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return (0, float(value), "")
    return (1, 0.0, str(value))


def _sweep_curves_figure(path: Path, df, keys, hue, normalise) -> Figure:
    import pandas as pd

    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.add_subplot()
    hue_values = [] if hue is None else sorted(df[hue].dropna().unique().tolist(),
                                               key=_natural)
    if hue is not None:  # the legend in the hue's order
        df = df.sort_values(hue, key=lambda c: c.map(_natural), kind="stable")
    colours = matplotlib.colormaps["tab10"]
    labelled, drawn, failed = set(), 0, 0
    varying = [key for key in keys if df[key].nunique(dropna=False) > 1]  # label by these
    for k, row in enumerate(df.to_dict("records")):
        run = Path(row["run_dir"]) if "run_dir" in row else path / "runs" / str(row["run_id"])
        csv = run / "stress_strain.csv"
        if not csv.is_file():
            continue
        try:
            table = pd.read_csv(csv)
            stress, ipk = _curve(table, {})
            eps = table["strain"].to_numpy(dtype=float)
        except (KeyError, ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
            continue
        if len(eps) == 0:
            continue
        if normalise and stress[ipk] > 0 and eps[ipk] > 0:
            stress, eps = stress / stress[ipk], eps / eps[ipk]
        if hue is None:
            colour = colours(k % 10)
            label = ", ".join([f"{key}={row[key]}" for key in varying]
                              + [f"seed={row['seed']}"])
        else:
            value = row[hue]
            colour = colours(hue_values.index(value) % 10 if value in hue_values else 0)
            label = None if value in labelled else f"{hue} = {value}"
            labelled.add(value)
        ax.plot(eps, stress, color=colour, lw=1.0, label=label,
                ls="-" if row["status"] == "ok" else ":")
        drawn += 1
        failed += row["status"] != "ok"
    if drawn == 0:
        raise PlotInputError(f"runs: no stress_strain.csv under runs/<run_id>/ "
                             f"(got {str(path)!r})")
    ax.set_xlabel("axial strain / strain at the peak" if normalise else "axial strain")
    ax.set_ylabel("stress / peak stress" if normalise else f"mean platen {STRESS_LABEL}")
    ax.set_title(f"{drawn} run{'s' * (drawn > 1)}"
                 + (f" ({failed} failed, dotted)" if failed else ""), fontsize="medium")
    if drawn <= 12 or hue is not None:
        fig.legend(loc="outside lower center", fontsize="x-small")  # below: covers no curve
    return fig


def curves_figure(df, hue: str | None = None, normalise: bool = False) -> Figure:
    """The stress-strain curves of the runs of ``df`` (rows of results.csv with a
    ``run_dir`` column: runs of several sweep directories), as ``--kind curves``."""
    return _sweep_curves_figure(Path("."), df, _grid_keys(df), hue, normalise)


def metric_figure(df, x: str, y: str, hue: str | None = None) -> Figure:
    """``y`` against ``x`` over the rows of ``df``, as ``--kind sweep``."""
    return _sweep_metric_figure(df, x, y, hue)


# Settings whose smallest values make the reference of a work-precision figure.
REFERENCE_KEYS = ("solver.dt", "solver.tol")


def _work_precision_figure(df, keys, metric, cost) -> Figure:
    """Relative error of ``metric`` against the reference run (the ok run with the
    smallest ``solver.dt`` then ``solver.tol`` among the grid keys) against ``cost``
    (a column, default the wall time), log-log; one line per grid key, the other keys
    at their reference values. :class:`PlotInputError` if neither reference key is a
    grid key: errors against another setting would measure nothing."""
    order = [k for k in REFERENCE_KEYS if k in keys]
    if not order:
        raise PlotInputError(f"kind: work-precision needs {' or '.join(REFERENCE_KEYS)} "
                             f"among the sweep's grid keys (got grid keys: "
                             f"{', '.join(keys) or 'none'})")
    ok = df[df.status == "ok"]
    for option, column in (("--y", metric), ("--x", cost)):
        if column not in ok.columns:
            raise PlotInputError(f"{option}: no such column in results.csv (got {column!r})")
    if len(ok) < 2:
        raise PlotInputError(f"kind: work-precision needs two ok runs, a reference and one "
                             f"to compare with it (got {len(ok)})")
    ref = ok.sort_values(order).iloc[0]
    fig = Figure(figsize=(6.5, 4.8))
    ax = fig.subplots()
    for key in keys:
        others = [k for k in keys if k != key]
        line = ok
        for k in others:  # the one-at-a-time sweep of this key
            line = line[line[k] == ref[k]]
        line = line[line.run_id != ref.run_id].sort_values(cost)
        err = (line[metric] - ref[metric]).abs() / abs(ref[metric])
        if len(line):
            ax.loglog(line[cost], err.clip(lower=1e-16), "o-", label=key)
            for c, e, v in zip(line[cost], err.clip(lower=1e-16), line[key], strict=True):
                ax.annotate(f"{v:g}", (c, e), fontsize=7)
    ax.set_xlabel(column_label(cost))
    ax.set_ylabel(f"relative error of {metric} (-)")
    ax.set_title("reference: " + ", ".join(f"{k} = {ref[k]:g}" for k in order), fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


# -- calibrations -------------------------------------------------------------------------

CALIBRATION_KINDS = ("calibration",)
POINT_COLOURS = {"start": "black", "probe": "tab:gray", "step": "tab:blue"}


def calibration_figure(path, out=None) -> Path:
    """The search of the calibration directory ``path`` (``calibration.csv``,
    ``calibration.json``, written by ``cdem calibrate``): one panel per target (each
    point's replicates as dots, their mean with the standard deviation as an error bar,
    the target and its tolerance band, the best point circled) above one panel per free
    key (its value at each point, the range's bounds dashed: the path of the search).
    Default file ``calibration.png`` in ``path``."""
    import pandas as pd

    path = Path(path)
    table, state = path / "calibration.csv", path / "calibration.json"
    if not table.is_file() or not state.is_file():
        raise PlotInputError(f"path: not a calibration directory, no calibration.csv and "
                             f"calibration.json in it (got {str(path)!r})")
    try:
        df = pd.read_csv(table)
        info = json.loads(state.read_text(encoding="utf-8"))
        plan = info["description"]
    except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError, KeyError):
        raise PlotInputError(f"path: unreadable calibration files (got {str(path)!r})") from None
    if df.empty:
        raise PlotInputError(f"calibration.csv: no rows yet (got {str(table)!r})")
    targets, free = plan["targets"], plan["free"]
    outcome = info.get("outcome") or {}
    best = outcome.get("best")
    unit = (plan.get("units") or {}).get("stress", "E_mu")
    ok = df[df.status == "ok"]
    points = df.drop_duplicates("point").set_index("point").sort_index()
    ncol = max(len(targets), len(free))
    fig = Figure(figsize=(3.4 * ncol, 6.4), layout="constrained")
    axes = fig.subplots(2, ncol, squeeze=False)
    for ax in axes.ravel()[:]:
        ax.set_visible(False)
    for k, t in enumerate(targets):
        ax = axes[0, k]
        ax.set_visible(True)
        metric, value = t["metric"], t["value"]
        band = t["tol"] if t["absolute"] else t["tol"] * abs(value)
        ax.axhspan(value - band, value + band, color="tab:green", alpha=0.15, lw=0)
        ax.axhline(value, color="tab:green", lw=1)
        ax.plot(ok["point"], ok[metric], ".", color="0.6", ms=4)
        stats = ok.groupby("point")[metric].agg(["mean", "std"])
        for i, row in stats.iterrows():
            kind = points.loc[i, "kind"] if i in points.index else "step"
            ax.errorbar(i, row["mean"], yerr=0.0 if row["std"] != row["std"] else row["std"],
                        fmt="o", color=POINT_COLOURS.get(kind, "tab:blue"), capsize=3, ms=5)
        if best in stats.index:
            ax.plot(best, stats.loc[best, "mean"], "o", ms=13, mfc="none", mec="tab:red",
                    mew=1.5)
        u = f" ({unit})" if metric in ("E_M", "E_M_intercept", "peak_stress") else " (-)"
        ax.set_title(f"{metric} = {value:.4g} +- {band:.2g}", fontsize="medium")
        ax.set_ylabel(metric + u)
        ax.set_xlabel("point")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    for k, f in enumerate(free):
        ax = axes[1, k]
        ax.set_visible(True)
        key = f["key"]
        if key not in points.columns:
            continue
        ax.plot(points.index, points[key], "-", color="0.7", lw=1)
        for kind, colour in POINT_COLOURS.items():
            sel = points[points["kind"] == kind]
            ax.plot(sel.index, sel[key], "o", color=colour, ms=5, label=kind)
        if best in points.index:
            ax.plot(best, points.loc[best, key], "o", ms=13, mfc="none", mec="tab:red", mew=1.5,
                    label="best")
        for bound in (f["lo"], f["hi"]):
            if bound is not None:
                ax.axhline(bound, color="0.4", ls="--", lw=0.8)
        if f["kind"] == "log":
            ax.set_yscale("log")
            plain = FuncFormatter(lambda v, _: f"{v:.3g}")
            ax.yaxis.set_major_formatter(plain)
            ax.yaxis.set_minor_formatter(plain)
            ax.tick_params(axis="y", which="minor", labelsize="x-small")
        u = f" ({unit})" if key in ("cohesion.E", "cohesion.sigma_r", "cohesion.sigma_r_t") \
            else ""
        ax.set_ylabel(key + u)
        ax.set_xlabel("point")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        if k == 0:
            ax.legend(fontsize="x-small")
    status = outcome.get("status", "running")
    runs = df.run_id.nunique()
    fig.suptitle(f"calibration {plan.get('name', '')}: {status}, {runs} runs, "
                 f"{len(points)} points, {plan.get('replicates', '?')} replicates each",
                 fontsize="medium")
    target = path / "calibration.png" if out is None else Path(out)
    if target.is_dir():
        target = target / "calibration.png"
    elif target != path / "calibration.png":
        target = _out_path(_Source(None, path, None, "calibration"), "calibration", target)
    return _write_atomic(_writable(target), lambda tmp: fig.savefig(tmp, dpi=DPI))
