"""Figures of samples and runs; the only module of cdem that imports matplotlib.

:func:`make_figure` draws one figure kind from a sample file (``sample.h5``), a run
directory or a run file (``run.h5``, whose directory is the run directory):

- ``sample``: grains, cohesive network, platens (``sample.h5``; broken bonds at the
  last snapshot of ``run.h5`` in red when there is one);
- ``orientations``: rose diagrams of contact and cohesive normals (``sample.h5``);
- ``stress-strain``: platen stresses and broken fraction against strain
  (``stress_strain.csv``, ``summary.json`` if present);
- ``broken-map``: interactions broken up to four strains around the peak
  (``sample.h5``, ``run.h5`` ``/breakages``, ``stress_strain.csv``);
- ``movie``: one frame per snapshot of ``run.h5`` (GIF, or MP4 with ffmpeg).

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
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

KINDS = ("sample", "orientations", "stress-strain", "broken-map", "movie")
RUN_KINDS = ("stress-strain", "broken-map", "movie")
DPI, MOVIE_DPI, MOVIE_FPS = 150, 72, 5
GRAIN = {"facecolor": "0.85", "edgecolor": "0.4", "linewidths": 0.3}
BOND, BROKEN = "tab:blue", "tab:red"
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
    draws it (kinds ``sweep``, the default, and ``curves``; ``x, y, hue, normalise``).

    ``kind`` defaults to ``sample`` for a sample file or a directory holding only a
    sample, ``stress-strain`` otherwise. ``out`` defaults to ``<run dir>/<kind>.png``
    (``movie.gif`` for a movie) or, for a sample file, ``<stem>-<kind>.png`` beside it;
    an existing directory as ``out`` gets that default name. Returns the path written.
    Raises :class:`PlotInputError` on an unknown kind or missing or wrong inputs.
    """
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
    out = _out_path(src, kind, out)
    if kind == "movie":
        return _write_atomic(out, lambda tmp: _movie(src, tmp))
    fig = {"sample": _sample_figure, "orientations": _orientations_figure,
           "stress-strain": _stress_strain_figure, "broken-map": _broken_map_figure}[kind](src)
    return _write_atomic(out, lambda tmp: fig.savefig(tmp, dpi=DPI))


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
                "max_stress_mismatch_pre_peak", "max_stress_mismatch_mean_pre_peak"):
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


def _broken_pairs_last(src: _Source) -> np.ndarray | None:
    """Grain pairs (k, 2) with an interaction broken at the last snapshot of run.h5."""
    if src.run_file is None or not src.run_file.is_file():
        return None
    with _run_file(src) as f:
        t = len(f["particles/grains/position/step"])
        if t == 0:
            return None
        alive = f["connectivity/bond_alive/value"][t - 1].astype(bool)
        return np.unique(f["connectivity/bonds"][()][~alive], axis=0)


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
    x0, y0, x1, y1 = box
    pad = 0.03 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")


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
    s = _read_sample(src)
    broken = _broken_pairs_last(src)
    fig = Figure(figsize=_figsize(s.box), layout="constrained")
    ax = fig.add_subplot()
    _grains(ax, s)
    ax.add_collection(LineCollection(_segments(s.position, s.pairs, s.n_particles),
                                     colors=BOND, linewidths=0.6))
    handles = [Line2D([], [], color=BOND, lw=0.6, label=f"cohesive pairs ({len(s.pairs)})")]
    if broken is not None:
        ax.add_collection(LineCollection(_segments(s.position, broken, s.n_particles),
                                         colors=BROKEN, linewidths=1.2))
        handles.append(Line2D([], [], color=BROKEN, lw=1.2,
                              label=f"broken at the last snapshot ({len(broken)})"))
    _platens(ax, s.box)
    _frame(ax, s.box)
    a = s.attrs
    ax.set_title(f"N = {s.n_particles}, phi = {_fmt(float(a.get('phi', np.nan)), '.3f')}, "
                 f"z = {_fmt(float(a.get('z', np.nan)), '.2f')}")
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize="small")
    return fig


def _orientations_figure(src: _Source) -> Figure:
    s = _read_sample(src)
    st = s.statistics
    fig = Figure(figsize=(10, 5), layout="constrained")
    panels = (("contact_histogram", "fabric_contacts", "contact normals", "tab:orange"),
              ("bond_histogram", "fabric_bonds", "cohesive normals", BOND))
    for k, (key, fabric, label, colour) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1, projection="polar")
        counts = np.asarray(st.get(key, []), dtype=float).ravel()
        total = counts.sum()
        if total == 0:
            ax.set_title(f"{label}: none")
            continue
        edges = np.asarray(st.get("orientation_edges", []), dtype=float).ravel()
        if len(edges) != len(counts) + 1:
            edges = np.linspace(0.0, np.pi, len(counts) + 1)
        theta = np.concatenate((edges[:-1], edges[:-1] + np.pi))
        ax.bar(theta, np.tile(counts / total, 2), width=np.tile(np.diff(edges), 2),
               align="edge", color=colour, edgecolor="k", linewidth=0.3)
        ax.set_yticklabels([])
        ax.set_title(f"{label} ({int(total)})\nfabric anisotropy a = "
                     f"{_fmt(float(s.attrs.get(fabric, np.nan)), '.3f')}")
    return fig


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
    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.add_subplot()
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
    ax.set_xlabel("axial strain")
    ax.set_ylabel("platen stress")
    ax2 = ax.twinx()
    ax2.plot(eps, df["broken_fraction"], color="tab:red", lw=1.2, label="broken (all)")
    ax2.plot(eps, df["broken_tension"], color="tab:red", lw=0.7, ls=":", label="tension")
    ax2.plot(eps, df["broken_shear"], color="tab:blue", lw=0.7, ls=":", label="shear")
    ax2.set_ylabel("broken fraction of interactions")
    ax2.set_ylim(bottom=0)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize="small")
    def percent(key):
        value = summary.get(key)
        return _fmt(None if value is None else 100.0 * value, ".2f")

    text = (f"E_M = {_fmt(summary.get('E_M'))}\nR^2 = {_fmt(summary.get('E_M_r2'), '.4f')}\n"
            f"nu_M = {_fmt(summary.get('nu_M'), '.3f')}\n"
            f"peak = {_fmt(pk)} at {_fmt(pk_eps)}\n"
            f"platens differ up to the peak by {percent('max_stress_mismatch_pre_peak')} %\n"
            f"(row means: {percent('max_stress_mismatch_mean_pre_peak')} %) of the peak")
    ax.text(0.98, 0.03, text, transform=ax.transAxes, ha="right", va="bottom",
            fontsize="small", bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.9})
    return fig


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
        counts = []
        for mode, (name, colour) in MODE_COLOURS.items():
            m = upto & (brk["mode"] == mode)
            i, j = brk["body_i"][m], brk["body_j"][m]
            inside = (i < n) & (j < n)
            ax.add_collection(LineCollection(s.position[np.column_stack((i, j))[inside]],
                                             colors=colour, linewidths=1.5))
            ax.plot(brk["x"][m][~inside], brk["y"][m][~inside], ".", color=colour, ms=3)
            counts.append(f"{int(m.sum())} {name}")
        _platens(ax, s.box)
        _frame(ax, s.box)
        ax.set_title(f"{label}\nstrain {_fmt(eps[row])}, stress {_fmt(stress[row], '.3g')}\n"
                     f"broken: {', '.join(counts)}", fontsize="small")
    fig.legend(handles=[Line2D([], [], color=c, lw=1.5, label=f"broken in {name}")
                        for name, c in MODE_COLOURS.values()],
               loc="outside lower center", ncols=2, fontsize="small")
    return fig


def _movie(src: _Source, tmp: Path) -> None:
    from matplotlib.animation import FFMpegWriter, PillowWriter

    with _run_file(src) as f:
        g = f["particles/grains"]
        t = len(g["position/step"])
        if t == 0:
            raise PlotInputError(f"run.h5: no snapshot written yet (got {str(src.run_file)!r})")
        step = g["position/step"][:t]
        pos, verts = g["position/value"][:t], g["vertices_world/value"][:t]
        offset, edges = g["box/offset/value"][:t], g["box/edges/value"][:t]
        wstart, wcount = g["world_vertex_start"][()], g["world_vertex_count"][()]
        bonds = f["connectivity/bonds"][()]
        alive = f["connectivity/bond_alive/value"][:t].astype(bool)
    n = len(wstart)
    ok = (bonds < n).all(axis=1)
    pairs, owner = np.unique(bonds[ok], axis=0, return_inverse=True)
    owner = owner.ravel()
    csv = src.run_dir / "stress_strain.csv"
    if csv.is_file():
        df = _read_csv(src)
        strain = np.interp(step, df["step"].to_numpy(), df["strain"].to_numpy())
    else:  # from the box height
        strain = 1.0 - edges[:, 1] / edges[0, 1]
    lo = np.minimum(verts.min(axis=(0, 1)), offset.min(axis=0))
    hi = np.maximum(verts.max(axis=(0, 1)), (offset + edges).max(axis=0))
    box = (lo[0], lo[1], hi[0], hi[1])

    fig = Figure(figsize=_figsize(box, max_width=7.0, max_height=6.0), layout="constrained")
    ax = fig.add_subplot()
    _frame(ax, box)
    polys = PolyCollection([], **GRAIN)
    lines = LineCollection([], linewidths=0.6)
    ax.add_collection(polys)
    ax.add_collection(lines)
    platens = _platens(ax, box)
    ax.set_title("step 0, strain 0, broken pairs 0/0")
    fig.draw_without_rendering()  # lay out once, then keep the layout for every frame
    fig.set_layout_engine("none")
    writer = (FFMpegWriter if tmp.suffix.lower() == ".mp4" else PillowWriter)(fps=MOVIE_FPS)
    with writer.saving(fig, str(tmp), dpi=MOVIE_DPI):
        for k in range(t):
            polys.set_verts([verts[k, s:s + c] for s, c in zip(wstart, wcount, strict=True)])
            broken = np.zeros(len(pairs), bool)
            np.logical_or.at(broken, owner, ~alive[k][ok])
            lines.set_segments(pos[k][pairs])
            lines.set_colors([BROKEN if b else BOND for b in broken])
            lines.set_linewidths(np.where(broken, 1.2, 0.6))
            (x0, y0), (w, h) = offset[k], edges[k]
            for line, y in zip(platens, (y0, y0 + h), strict=True):
                line.set_data([x0, x0 + w], [y, y])
            ax.set_title(f"step {int(step[k])}, strain {_fmt(strain[k])}, "
                         f"broken pairs {int(broken.sum())}/{len(pairs)}")
            writer.grab_frame()


# -- sweep directories -----------------------------------------------------------------

SWEEP_KINDS = ("sweep", "curves", "work-precision")


def sweep_figure(path, kind: str = "sweep", x: str | None = None, y: str | None = None,
                 hue: str | None = None, normalise: bool = False, out=None) -> Path:
    """Draw a figure of the sweep directory ``path`` (``results.csv``, ``runs/<id>/``).

    - ``sweep``: metric ``y`` (a column of ``results.csv``) against ``x`` (a grid key or
      any column), mean over the ok runs at each ``x`` with the standard deviation
      (over replicates) as error bars; one line per value of ``hue``. Default file
      ``sweep-<y>-vs-<x>[-by-<hue>].png``.
    - ``curves``: the stress-strain curves (mean platen stress) of every run with a
      ``runs/<id>/stress_strain.csv``, coloured by ``hue`` when given; ``normalise``
      divides stress and strain by their values at each curve's peak. Default file
      ``curves.png`` (``curves-normalised.png``).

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
    df = _read_results(table_path)
    keys = _grid_keys(df)
    hint = f"grid keys: {', '.join(keys) or 'none'}"
    if kind == "sweep":
        for option, value in (("--x", x), ("--y", y)):
            if value is None:
                raise PlotInputError(f"{option}: the sweep figure needs --x KEY and --y "
                                     f"METRIC (got none); {hint}")
    for option, value in (("--x", x), ("--y", y), ("--hue", hue)):
        if value is not None and value not in df.columns:
            raise PlotInputError(f"{option}: no such column in results.csv (got {value!r}); "
                                 f"{hint}")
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
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    lo, hi = min(counts), max(counts)
    ax.set_title(f"{y}: mean and std over {lo if lo == hi else f'{lo}-{hi}'} run"
                 f"{'s' * (hi > 1)} per point", fontsize="medium")
    if hue is not None:
        ax.legend(fontsize="small")
    return fig


def _sweep_curves_figure(path: Path, df, keys, hue, normalise) -> Figure:
    import pandas as pd

    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.add_subplot()
    hue_values = [] if hue is None else sorted(df[hue].dropna().unique().tolist(), key=str)
    colours = matplotlib.colormaps["tab10"]
    labelled, drawn = set(), 0
    for k, row in enumerate(df.to_dict("records")):
        csv = path / "runs" / str(row["run_id"]) / "stress_strain.csv"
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
            label = ", ".join(f"{key}={row[key]}" for key in keys) or str(row["run_id"])
            label = f"{label}, seed={row['seed']}"
        else:
            value = row[hue]
            colour = colours(hue_values.index(value) % 10 if value in hue_values else 0)
            label = None if value in labelled else f"{hue} = {value}"
            labelled.add(value)
        ax.plot(eps, stress, color=colour, lw=1.0, label=label,
                ls="-" if row["status"] == "ok" else ":")
        drawn += 1
    if drawn == 0:
        raise PlotInputError(f"runs: no stress_strain.csv under runs/<run_id>/ "
                             f"(got {str(path)!r})")
    ax.set_xlabel("axial strain / strain at the peak" if normalise else "axial strain")
    ax.set_ylabel("stress / peak stress" if normalise else "mean platen stress")
    ax.set_title(f"{drawn} run{'s' * (drawn > 1)} (dotted: failed)", fontsize="medium")
    if drawn <= 12 or hue is not None:
        ax.legend(fontsize="x-small")
    return fig


# Settings whose smallest values make the reference of a work-precision figure.
REFERENCE_KEYS = ("solver.dt", "solver.tol")


def _work_precision_figure(df, keys, metric, cost) -> Figure:
    """Relative error of ``metric`` against the reference run (the ok run with the
    smallest ``solver.dt`` then ``solver.tol`` among the grid keys) against ``cost``
    (a column, default the wall time), log-log; one line per grid key, the other keys
    at their reference values."""
    ok = df[df.status == "ok"]
    for column in (metric, cost):
        if column not in ok.columns:
            raise PlotInputError(f"--y: no such column in results.csv (got {column!r})")
    order = [k for k in REFERENCE_KEYS if k in keys] or keys
    if not order:
        raise PlotInputError("results.csv: no grid key to compare against a reference "
                             "(got a sweep without a grid)")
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
    ax.set_xlabel(cost)
    ax.set_ylabel(f"relative error of {metric}")
    ax.set_title("reference: " + ", ".join(f"{k} = {ref[k]:g}" for k in order), fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
