"""cdem.plot: every figure kind from small synthetic inputs, defaults, input errors."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from cdem import plot
from cdem.geometry import regular_polygon
from cdem.io.run_file import RunWriter
from cdem.io.sample import write_sample
from cdem.plot import PlotInputError, make_figure
from cdem.prep.network import fabric_anisotropy, orientation_histogram
from cdem.prep.sample import grain_arrays

PNG = b"\x89PNG\r\n\x1a\n"
PAIRS = np.array([[0, 1], [1, 2], [3, 4], [4, 5], [0, 3], [1, 4], [2, 5]])
INTERACTIONS = np.repeat(PAIRS, 2, axis=0)  # two interactions per pair
BOX = [-0.6, -0.6, 2.6, 1.6]
# Breakages: (step, interaction, mode)
EVENTS = [(50, 0, 0), (110, 4, 1), (150, 8, 0), (150, 9, 0), (190, 12, 1)]
# Force-bearing grain contacts (i, j, nx, ny) of each snapshot: 2, 3 and 4 contacts.
GRAIN_CONTACTS = {0: [(0, 1, 1, 0), (3, 4, 1, 0)],
                  100: [(0, 1, 1, 0), (1, 4, 0, 1), (2, 5, 0, 1)],
                  200: [(0, 3, 0, 1), (1, 4, 0, 1), (2, 5, 0, 1), (4, 5, 1, 0)]}


def positions():
    return np.array([[x, y] for y in (0.0, 1.0) for x in (0.0, 1.0, 2.0)], dtype=float)


def write_small_sample(path):
    """6 grains (squares and pentagons) on a 3 x 2 grid, 7 cohesive pairs."""
    shapes = [regular_polygon(4 if k % 2 else 5, 0.5, np.pi / 4) for k in range(6)]
    pos = positions()
    grains = grain_arrays(shapes, pos, np.zeros(6), 1.0)
    normals = pos[PAIRS[:, 1]] - pos[PAIRS[:, 0]]
    contacts = np.array([[0, 1, 1.0, 0.0], [1, 4, 0.0, 1.0], [2, 5, 0.0, 1.0]])
    bond_counts, edges = orientation_histogram(normals, 36)
    contact_counts, _ = orientation_histogram(contacts[:, 2:], 36)
    network = {"pairs": PAIRS, "section": np.full(7, 0.5), "R": np.full(7, 0.25),
               "interactions": INTERACTIONS, "constants": np.zeros((14, 3)),
               "columns": ["a", "b", "c"], "stats": {"z": 2 * 7 / 6}}
    attrs = {"phi": 0.7, "z": 2 * 7 / 6, "n_particles": 6, "n_pairs": 7,
             "fabric_contacts": fabric_anisotropy(contacts[:, 2:]),
             "fabric_bonds": fabric_anisotropy(normals)}
    stats = {"contact_histogram": contact_counts, "bond_histogram": bond_counts,
             "orientation_edges": edges}
    return write_sample(path, attrs=attrs, spec_yaml="name: t\n", grains=grains, box=BOX,
                        network=network, contacts=contacts, statistics=stats), grains


def curve(steps):
    """Stress rising linearly to a peak at step 100, then falling."""
    strain = steps * 1e-4
    stress = np.where(steps <= 100, 100.0 * strain, 1.0 - 150.0 * (strain - 0.01))
    return strain, np.maximum(stress, 0.05)


def contact_rows(step):
    """The snapshot's contact rows: its grain contacts, a platen contact (body 6) and a
    contact without force, which the roses leave out."""
    rows = [(i, j, 0.0, 0.0, nx, ny, 0.1, 0.0) for i, j, nx, ny in GRAIN_CONTACTS[step]]
    return np.array(rows + [(0, 6, 0.0, -0.5, 0, -1, 0.1, 0.0), (1, 2, 0, 0, 1, 0, 0, 0)])


def write_run(run_dir, csv=True, summary=True):
    run_dir.mkdir(parents=True, exist_ok=True)
    _, grains = write_small_sample(run_dir / "sample.h5")
    steps = np.arange(0, 201, 10)
    strain, stress = curve(steps)
    n = len(steps)
    broken = np.array([sum(e[0] <= s for e in EVENTS) for s in steps]) / 14
    if csv:
        pd.DataFrame({"step": steps, "time": steps * 1e-3, "strain": strain,
                      "stress_top": stress, "stress_bottom": 0.97 * stress,
                      "broken_fraction": broken, "broken_tension": 0.6 * broken,
                      "broken_shear": 0.4 * broken, "n_contacts": np.full(n, 3),
                      "kinetic_energy": np.zeros(n), "solver_iterations": np.full(n, 5),
                      "solver_residual": np.full(n, 1e-9)}).to_csv(
            run_dir / "stress_strain.csv", index=False)
    if summary:
        (run_dir / "summary.json").write_text(json.dumps(
            {"E_M": 100.0, "E_M_r2": 0.999, "E_M_intercept": 0.0, "nu_M": None,
             "peak_stress": 1.0, "peak_strain": 0.01, "fit_strain_range": [0.001, 0.006]}))
    with RunWriter(run_dir / "run.h5", spec_yaml="name: t\n", seed=1, version="0.1.0",
                   config_hash="x", vertices=grains["vertices"], vstart=grains["vstart"],
                   vcount=grains["vcount"], radius=grains["radius"], bond_ij=INTERACTIONS,
                   box=np.reshape(BOX, (2, 2)), observables=[]) as w:
        for step in (0, 100, 200):
            pos = positions() * [1.0, 1.0 - step * 1e-4]
            gone = {e[1] for e in EVENTS if e[0] <= step}
            w.write_snapshot(step, step * 1e-3, pos, np.full(6, step * 1e-3), np.zeros((6, 2)),
                             np.zeros(6), [i not in gone for i in range(14)],
                             [[-0.6, -0.6], [2.6, 1.6 - step * 2e-4]], contact_rows(step))
            rows = [e for e in EVENTS if e[0] <= step]
            i, j = INTERACTIONS[[e[1] for e in rows]].T.reshape(2, -1)
            w.write_breakages({"step": [e[0] for e in rows], "time": [e[0] * 1e-3 for e in rows],
                               "interaction": [e[1] for e in rows], "body_i": i, "body_j": j,
                               "x": np.zeros(len(rows)), "y": np.zeros(len(rows)),
                               "mode": [e[2] for e in rows]})
    return run_dir


@pytest.fixture(autouse=True)
def low_dpi(monkeypatch):
    monkeypatch.setattr(plot, "DPI", 50)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_run(tmp_path_factory.mktemp("plot") / "run")


@pytest.mark.parametrize("kind", ["sample", "orientations", "stress-strain", "broken-map"])
def test_each_kind_writes_a_png_in_the_run_dir(run_dir, kind):
    out = make_figure(run_dir, kind)
    assert out == run_dir / f"{kind}.png"
    data = out.read_bytes()
    assert data.startswith(PNG) and len(data) > 2000
    assert not [p for p in run_dir.iterdir() if p.name.startswith(".")]


def test_movie_writes_a_gif_with_one_frame_per_snapshot(run_dir):
    from PIL import Image

    out = make_figure(run_dir / "run.h5", "movie")
    assert out == run_dir / "movie.gif"
    assert out.read_bytes()[:6] == b"GIF89a"
    with Image.open(out) as im:
        assert im.n_frames == 3
        assert max(im.size) >= 1000


def test_defaults_pick_kind_and_out(tmp_path, run_dir):
    assert make_figure(run_dir) == run_dir / "stress-strain.png"
    assert make_figure(run_dir / "run.h5") == run_dir / "stress-strain.png"
    sample, _ = write_small_sample(tmp_path / "s.h5")
    assert make_figure(sample) == tmp_path / "s-sample.png"
    assert make_figure(sample, "orientations") == tmp_path / "s-orientations.png"
    only = tmp_path / "packed"
    only.mkdir()
    write_small_sample(only / "sample.h5")
    assert make_figure(only) == only / "sample.png"
    assert (only / "sample.png").read_bytes().startswith(PNG)
    elsewhere = tmp_path / "figs"
    elsewhere.mkdir()
    assert make_figure(run_dir, "sample", out=elsewhere) == elsewhere / "sample.png"
    assert make_figure(run_dir, "sample", out=tmp_path / "x.svg") == tmp_path / "x.svg"


def test_stress_strain_without_summary(tmp_path):
    run = write_run(tmp_path / "run", summary=False)
    assert make_figure(run).read_bytes().startswith(PNG)


def test_panel_strains_around_the_peak():
    steps = np.arange(0, 201, 10)
    strain, stress = curve(steps)
    df = pd.DataFrame({"strain": strain, "stress_top": stress, "stress_bottom": stress})
    rows = plot._panel_rows(df, {})
    # 80 % at step 80, peak at 100, 70 % at 120 (1 - 0.3), 40 % at 140 (1 - 0.6).
    assert [steps[r] for r, _ in rows] == [80, 100, 120, 140]
    df["stress_top"] = df["stress_bottom"] = np.maximum(stress, 0.5)  # never down to 40 %
    rows = plot._panel_rows(df, {"peak_strain": 0.01})
    assert [steps[r] for r, _ in rows] == [80, 100, 120, 200]
    assert rows[3][1].startswith("last recorded")


def listing(path):
    return sorted(p.name for p in path.iterdir())


def test_unknown_kind_names_the_key(run_dir):
    before = listing(run_dir)
    with pytest.raises(PlotInputError) as err:
        make_figure(run_dir, "foo")
    assert str(err.value) == ("kind: unknown figure kind (got 'foo'); one of sample, "
                              "orientations, stress-strain, broken-map, movie")
    assert listing(run_dir) == before


@pytest.mark.parametrize("kind", ["stress-strain", "broken-map"])
def test_missing_csv_names_the_file_and_writes_nothing(tmp_path, kind):
    run = write_run(tmp_path / "run", csv=False)
    before = listing(run)
    with pytest.raises(PlotInputError, match=r"^stress_strain\.csv: no such file"):
        make_figure(run, kind)
    assert listing(run) == before


@pytest.mark.parametrize(("setup", "kind", "match"), [
    (lambda d: (d / "stress_strain.csv").write_text("a,b\n1,2\n"), "stress-strain",
     r"^stress_strain\.csv: missing columns step, strain"),
    (lambda d: (d / "summary.json").write_text("[1, 2"), "stress-strain",
     r"^summary\.json: not a JSON object"),
    (lambda d: (d / "run.h5").write_text("not hdf5"), "movie", r"^run\.h5: not an HDF5 file"),
    (lambda d: (d / "run.h5").unlink(), "broken-map", r"^run\.h5: no such file"),
    (lambda d: (d / "sample.h5").write_text("junk"), "sample", r"^sample: not an HDF5 file"),
])
def test_wrong_files_raise_one_line(tmp_path, setup, kind, match):
    run = write_run(tmp_path / "run")
    setup(run)
    before = listing(run)
    with pytest.raises(PlotInputError, match=match) as err:
        make_figure(run, kind)
    assert "\n" not in str(err.value)
    assert listing(run) == before


def test_bad_paths_and_outs(tmp_path, run_dir):
    with pytest.raises(PlotInputError, match=r"^path: no such file or directory"):
        make_figure(tmp_path / "nope")
    with pytest.raises(PlotInputError, match=r"^path: not a run directory"):
        make_figure(tmp_path)
    (tmp_path / "x.h5").write_text("text")
    with pytest.raises(PlotInputError, match=r"^path: not an HDF5 file"):
        make_figure(tmp_path / "x.h5")
    sample, _ = write_small_sample(tmp_path / "s.h5")
    with pytest.raises(PlotInputError, match=r"^kind: movie needs a run directory"):
        make_figure(sample, "movie")
    with pytest.raises(PlotInputError, match=r"^out: directory does not exist"):
        make_figure(run_dir, out=tmp_path / "no" / "x.png")
    with pytest.raises(PlotInputError, match=r"^out: unsupported image format"):
        make_figure(run_dir, out=tmp_path / "x.foo")
    with pytest.raises(PlotInputError, match=r"^out: a movie is written as"):
        make_figure(run_dir, "movie", out=tmp_path / "x.png")
    assert listing(tmp_path) == ["s.h5", "x.h5"]


@pytest.mark.skipif(shutil.which("ffmpeg") is not None, reason="ffmpeg is installed")
def test_mp4_without_ffmpeg(tmp_path, run_dir):
    with pytest.raises(PlotInputError, match=r"^out: writing an MP4 needs ffmpeg"):
        make_figure(run_dir, "movie", out=tmp_path / "m.mp4")
    assert listing(tmp_path) == []


def test_failure_while_writing_leaves_nothing(tmp_path, monkeypatch):
    run = write_run(tmp_path / "run")
    before = listing(run)

    def boom(*args):
        raise OSError("disk full")

    monkeypatch.setattr(plot.os, "replace", boom)
    for kind in ("sample", "movie"):
        with pytest.raises(OSError, match="disk full"):
            make_figure(run, kind)
        assert listing(run) == before


def test_sample_written_by_pack(tmp_path):
    from cdem.api import pack
    from cdem.spec import load_spec

    spec = load_spec(None, data={"name": "t", "seed": 1, "cohesion": {},
                                 "packing": {"n_particles": 40, "phi": 0.7}})
    pack(spec, out=tmp_path / "run", quiet=True)
    out = make_figure(tmp_path / "run")
    assert out == tmp_path / "run" / "sample.png"
    assert out.read_bytes().startswith(PNG)
    assert make_figure(tmp_path / "run", "orientations").read_bytes().startswith(PNG)


def test_work_precision_figure_picks_the_smallest_dt_as_reference(tmp_path):
    import pandas as pd

    from cdem.plot import sweep_figure

    dts = [0.4, 0.2, 0.1, 0.05]
    pd.DataFrame({"run_id": [f"r{k}" for k in range(4)], "status": "ok", "solver.dt": dts,
                  "seed": 1, "E_M": [1.3, 1.1, 1.02, 1.0],
                  "wall_time_s": [1.0, 2.0, 4.0, 8.0]}).to_csv(tmp_path / "results.csv",
                                                              index=False)
    out = sweep_figure(tmp_path, "work-precision", y="E_M")
    assert out == tmp_path / "work-precision-E_M.png"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(PlotInputError, match="no such column"):
        sweep_figure(tmp_path, "work-precision", y="nope")


# -- issue 21: labels, legends, roses, movie inset, counts in interactions -------------

def rendered(fig):
    """``fig`` drawn on an Agg canvas; its renderer."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig.canvas.get_renderer()


def source(path):
    return plot._resolve(path)


def test_axes_are_labelled_with_units(run_dir):
    for fig in (plot._sample_figure(source(run_dir)), plot._broken_map_figure(source(run_dir))):
        assert fig.axes
        for ax in fig.axes:
            assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (d)", "y (d)")
    main, inset = plot._movie_figure(source(run_dir)).axes
    assert (main.get_xlabel(), main.get_ylabel()) == ("x (d)", "y (d)")
    assert (inset.get_xlabel(), inset.get_ylabel()) == ("strain", "stress (E_mu)")
    ax = plot._stress_strain_figure(source(run_dir)).axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("strain", "stress (E_mu)")


def test_stress_strain_legend_and_notes_are_beside_the_axes(run_dir):
    fig = plot._stress_strain_figure(source(run_dir))
    renderer = rendered(fig)
    ax = fig.axes[0]
    area = ax.get_window_extent(renderer)
    legends = [a.get_legend() for a in fig.axes if a.get_legend()] + fig.legends
    assert len(legends) == 1
    labels = [t.get_text() for t in legends[0].get_texts()]
    assert labels[:4] == ["top platen", "bottom platen", "E_M fit", "peak"]
    assert not legends[0].get_window_extent(renderer).overlaps(area)
    notes = [t for a in fig.axes for t in a.texts if "E_M =" in t.get_text()]
    assert len(notes) == 1 and not notes[0].get_window_extent(renderer).overlaps(area)
    assert fig.figbbox.contains(*legends[0].get_window_extent(renderer).max)


def rose_axes(fig):
    return [ax for ax in fig.axes if ax.name == "polar"]


def assert_radial_scale(fig, units):
    """Every rose of ``fig`` shows radial tick labels in % and says what the radius is."""
    rendered(fig)
    roses = rose_axes(fig)
    assert [unit for unit in units for _ in range(len(roses) // len(units))] == [
        ax.get_xlabel().removeprefix("radius: share of the ").removesuffix(" in each 5° bin")
        for ax in roses]
    for ax in roses:
        ticks = [t for t in ax.get_yticklabels() if t.get_visible() and t.get_text()]
        assert ticks and all(t.get_text().endswith("%") for t in ticks)


def test_orientations_of_a_run_at_the_start_the_peak_and_the_end(run_dir):
    fig = plot._orientations_figure(source(run_dir))
    assert len(rose_axes(fig)) == 6
    titles = [ax.get_title() for ax in rose_axes(fig)]
    # Peak at step 100 (the stress maximum of stress_strain.csv: summary.json has no
    # peak_step); contacts counted with fn > 0 between grains only.
    fabric = [fabric_anisotropy(np.array(c, float)[:, 2:]) for c in GRAIN_CONTACTS.values()]
    assert titles[:3] == [f"start: step 0, strain 0\n2 contacts, a = {fabric[0]:.3f}",
                          f"peak: step 100, strain 0.01\n3 contacts, a = {fabric[1]:.3f}",
                          f"end: step 200, strain 0.02\n4 contacts, a = {fabric[2]:.3f}"]
    assert [t.split("\n")[1].split(",")[0] for t in titles[3:]] == [
        "intact: 14 interactions (7 pairs)", "intact: 13 interactions (7 pairs)",
        "intact: 9 interactions (6 pairs)"]
    assert_radial_scale(fig, ["contacts", "intact interactions"])
    # One radial scale per row, so that the roses of a row compare.
    assert len({ax.get_rmax() for ax in rose_axes(fig)[:3]}) == 1


def test_rose_snapshots_and_the_peak_step(tmp_path, run_dir):
    steps = np.array([0, 100, 200, 300])
    # No contact rows are recorded before the first step: the start is the next one.
    assert plot._rose_snapshots(steps, np.array([0, 0, 5, 9, 12]), 180) == [1, 2, 3]
    assert plot._rose_snapshots(steps, np.zeros(5, int), 0) == [0, 0, 3]
    assert plot._peak_step(source(run_dir)) == 100  # from stress_strain.csv
    run = write_run(tmp_path / "run")
    summary = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({**summary, "peak_step": 180}))
    assert plot._peak_step(source(run)) == 180
    titles = [ax.get_title() for ax in rose_axes(plot._orientations_figure(source(run)))]
    assert titles[1].startswith("peak: step 200,")


def test_orientations_of_a_sample_have_a_radial_scale(tmp_path):
    sample, _ = write_small_sample(tmp_path / "s.h5")
    fig = plot._orientations_figure(source(sample))
    assert [ax.get_title().split("\n")[0] for ax in rose_axes(fig)] == [
        "contact normals: 3 contacts", "cohesive normals: 14 interactions (7 pairs)"]
    assert_radial_scale(fig, ["contacts", "pairs"])


def test_movie_frame_has_a_stress_strain_inset_marking_its_strain(run_dir):
    fig = plot._movie_figure(source(run_dir), 1)
    main, inset = fig.axes
    assert main.get_title() == ("step 100, strain 0.01\n"
                                "broken: 1 of 14 interactions (1 of 7 pairs)")
    (curve,) = [line for line in inset.lines if len(line.get_xdata()) > 2]
    assert len(curve.get_xdata()) == 21  # every row of stress_strain.csv
    (dot,) = [line for line in inset.lines if line.get_label() == "frame"]
    assert list(dot.get_xdata()) == pytest.approx([0.01])
    assert list(dot.get_ydata()) == pytest.approx([0.985])  # mean of the platens' stress
    assert plot._movie_figure(source(run_dir)).axes[0].get_title().endswith(
        "broken: 5 of 14 interactions (4 of 7 pairs)")


def test_movie_keeps_its_frames_and_colours_few(tmp_path, monkeypatch):
    from PIL import Image

    assert list(plot._movie_frames(3)) == [0, 1, 2]
    frames = plot._movie_frames(1000)
    assert len(frames) == plot.MOVIE_FRAMES and frames[0] == 0 and frames[-1] == 999
    monkeypatch.setattr(plot, "MOVIE_FRAMES", 2)
    out = make_figure(write_run(tmp_path / "run"), "movie")
    with Image.open(out) as im:
        assert im.n_frames == 2
        im.seek(1)
        assert len(im.convert("RGB").getcolors(256)) <= 32


def test_sample_figure_counts_interactions_and_pairs(run_dir):
    fig = plot._sample_figure(source(run_dir))
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "cohesive: 14 interactions (7 pairs)",
        "broken at the last snapshot: 5 interactions (4 pairs)"]


def test_broken_map_counts_interactions(run_dir):
    titles = [ax.get_title() for ax in plot._broken_map_figure(source(run_dir)).axes]
    # Panels at steps 80, 100, 120, 140 (test_panel_strains_around_the_peak).
    assert [t.split("\n")[2] for t in titles] == [
        "broken: 1 interaction (1 tension, 0 shear)",
        "broken: 1 interaction (1 tension, 0 shear)",
        "broken: 2 interactions (1 tension, 1 shear)",
        "broken: 2 interactions (1 tension, 1 shear)"]


def test_work_precision_refuses_a_sweep_without_dt_or_tol(tmp_path):
    from cdem.plot import sweep_figure

    pd.DataFrame({"run_id": ["r0", "r1"], "status": "ok", "friction.mu": [0.3, 0.5],
                  "seed": 1, "E_M": [1.0, 1.1], "wall_time_s": [1.0, 2.0]}).to_csv(
        tmp_path / "results.csv", index=False)
    with pytest.raises(PlotInputError) as err:
        sweep_figure(tmp_path, "work-precision", y="E_M")
    assert str(err.value) == ("kind: work-precision needs solver.dt or solver.tol among "
                              "the sweep's grid keys (got grid keys: friction.mu)")
    assert listing(tmp_path) == ["results.csv"]


def test_sweep_curves_legend_is_below_the_axes(tmp_path):
    steps = np.arange(0, 201, 10)
    strain, stress = curve(steps)
    for k in range(2):
        (tmp_path / "runs" / f"r{k}").mkdir(parents=True)
        pd.DataFrame({"step": steps, "strain": strain, "stress_top": stress * (1 + k),
                      "stress_bottom": stress * (1 + k)}).to_csv(
            tmp_path / "runs" / f"r{k}" / "stress_strain.csv", index=False)
    df = pd.DataFrame({"run_id": ["r0", "r1"], "status": "ok", "packing.phi": [0.6, 0.7],
                       "contact.mu_pp": 0.3, "seed": 1})
    fig = plot._sweep_curves_figure(tmp_path, df, ["packing.phi", "contact.mu_pp"], None,
                                    False)
    renderer = rendered(fig)
    (ax,) = fig.axes
    assert ax.get_ylabel() == "mean platen stress (E_mu)"
    assert ax.get_title() == "2 runs"  # no failed run, no word of one
    (legend,) = fig.legends
    assert not legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))
    # the labels name what differs between the curves, not the key all share
    assert [t.get_text() for t in legend.get_texts()] == ["packing.phi=0.6, seed=1",
                                                         "packing.phi=0.7, seed=1"]


def test_a_sweep_figure_defaults_and_names_metrics(tmp_path):
    """``cdem plot SWEEP`` alone: E_M against the first grid key, by the second, with
    units; a bad --y lists the metric columns."""
    from cdem.plot import PlotInputError, column_label, sweep_figure

    sweep = tmp_path / "sw"
    sweep.mkdir()
    pd.DataFrame({"run_id": ["a", "b", "c", "d"], "status": ["ok"] * 4,
                  "cohesion.sigma_r": [1e-3, 2e-3, 1e-3, 2e-3],
                  "contact.mu_pp": [0.1, 0.1, 0.3, 0.3], "seed": [1] * 4,
                  "E_M": [1.0, 1.1, 1.2, 1.3], "peak_stress": [1e-3, 2e-3, 1e-3, 2e-3]}
                 ).to_csv(sweep / "results.csv", index=False)
    out = sweep_figure(sweep)
    assert out.name == "sweep-E_M-vs-cohesion.sigma_r-by-contact.mu_pp.png"
    assert column_label("E_M") == "E_M (E_mu)"
    assert column_label("packing.phi") == "packing.phi (-)"
    with pytest.raises(PlotInputError, match=r"^--y: .*metrics: E_M, peak_stress$"):
        sweep_figure(sweep, y="foo")


@pytest.mark.parametrize("statuses, line", [
    (["failed", "failed"], "results.csv: no run has finished ok yet, nothing to draw "
                           "(got 2 failed)"),
    (["ok", "failed"], "kind: work-precision needs two ok runs, a reference and one to "
                       "compare with it (got 1)")])
def test_work_precision_refuses_too_few_ok_runs(tmp_path, statuses, line):
    """A sweep whose runs failed (or all but one): one line, not an IndexError."""
    from cdem.plot import sweep_figure

    pd.DataFrame({"run_id": ["r0", "r1"], "status": statuses, "solver.dt": [0.1, 0.05],
                  "seed": 1, "E_M": [1.0, None], "wall_time_s": [1.0, 2.0]}).to_csv(
        tmp_path / "results.csv", index=False)
    with pytest.raises(PlotInputError) as err:
        sweep_figure(tmp_path, "work-precision", y="E_M")
    assert str(err.value) == line
    assert listing(tmp_path) == ["results.csv"]


def test_sweep_curves_legend_follows_the_hue_in_numeric_order(tmp_path):
    """sigma_r 2e-4, 5e-3, 1e-3 in the table: the legend reads 2e-4, 1e-3, 5e-3 (by
    value, not as text)."""
    steps = np.arange(0, 201, 10)
    strain, stress = curve(steps)
    values = [2e-4, 5e-3, 1e-3]
    for k in range(3):
        (tmp_path / "runs" / f"r{k}").mkdir(parents=True)
        pd.DataFrame({"step": steps, "strain": strain, "stress_top": stress,
                      "stress_bottom": stress}).to_csv(
            tmp_path / "runs" / f"r{k}" / "stress_strain.csv", index=False)
    df = pd.DataFrame({"run_id": ["r0", "r1", "r2"], "status": "ok",
                       "cohesion.sigma_r": values, "seed": 1})
    fig = plot._sweep_curves_figure(tmp_path, df, ["cohesion.sigma_r"], "cohesion.sigma_r",
                                    False)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [
        "cohesion.sigma_r = 0.0002", "cohesion.sigma_r = 0.001", "cohesion.sigma_r = 0.005"]


@pytest.fixture(scope="module")
def run3d(tmp_path_factory):
    """A small 3D run (60 spheres; snapshots at steps 0, 200, 400 and 600)."""
    from cdem import api
    from cdem.spec import load_spec

    d = tmp_path_factory.mktemp("run3d")
    (d / "c.yaml").write_text("""name: p3
dimension: 3
seed: 1
packing: {n_particles: 60, shape: sphere, phi: 0.48, aspect_ratio: 1.5}
cohesion: {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, section: diameter}
compression: {velocity: 1.0e-3, eps_max: 0.05, stop_fraction: 0.0, record_every: 50,
              snapshot_every: 200, max_steps: 600}
""", encoding="utf-8")
    return api.compress(load_spec(d / "c.yaml"), out=d / "run", quiet=True)


@pytest.mark.parametrize("kind", ["sample", "broken-map", "orientations", "stress-strain"])
def test_each_3d_kind_writes_a_png(run3d, kind):
    out = make_figure(run3d, kind=kind)
    assert out == run3d / f"{kind}.png" and out.stat().st_size > 10_000


def test_3d_movie_is_refused_in_one_line_and_the_projection_is_equal_area(run3d):
    """A 3D movie: one line naming the kind, nothing written. The projection: the vertical
    at the centre, horizontals on the unit circle, n and -n at one point, and equal areas:
    directions uniform on the sphere fill the disc uniformly (the share within radius
    sqrt(1/2), the cap up to 60 degrees from vertical, is 1/2 within 0.01 for 20 000)."""
    from cdem.plot3d import lambert, vertical_share

    with pytest.raises(PlotInputError, match="kind: movie draws 2D runs only"):
        make_figure(run3d, kind="movie")
    assert not (run3d / "movie.gif").exists()
    p = lambert(np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 0, -1.0], [0.6, 0, -0.8]]))
    np.testing.assert_allclose(p[0], 0.0)
    np.testing.assert_allclose(np.linalg.norm(p[1]), 1.0)
    np.testing.assert_allclose(p[2], 0.0)
    np.testing.assert_allclose(p[3], lambert(np.array([[-0.6, 0, 0.8]]))[0])
    u = np.random.default_rng(0).normal(size=(20_000, 3))
    r = np.linalg.norm(lambert(u), axis=1)
    assert abs((r <= np.sqrt(0.5)).mean() - 0.5) < 0.01
    assert abs(vertical_share(u) - (1 - np.cos(np.radians(30)))) < 0.01
