"""run.h5 (H5MD layout, cdem.io.run_file) and its XDMF sidecar (cdem.io.xdmf)."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest

from cdem.io.run_file import RunWriter, check_h5md
from cdem.io.xdmf import read_xdmf_paths, write_xdmf

ROOT = Path(__file__).resolve().parents[2]
N, NB = 5, 4
OBSERVABLES = ["stress_yy", "strain_yy", "n_contacts"]
DT = 1e-3
# Breakage log: (step, interaction, body_i, body_j, mode)
EVENTS = [(250, 1, 1, 2, "tension"), (450, 3, 3, 4, "shear"), (450, 0, 0, 1, "tension")]


def grains():
    """3 pentagons, 1 unit square, 1 disc: vertices, vstart, vcount, radius."""
    a = 2 * np.pi * np.arange(5) / 5
    pentagon = 0.5 * np.column_stack((np.cos(a), np.sin(a)))
    square = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    vertices = np.concatenate([pentagon] * 3 + [square])
    return vertices, [0, 5, 10, 15, 19], [5, 5, 5, 4, 0], [0.5, 0.5, 0.5, 0.71, 0.4]


def writer(path, resume_step=None):
    vertices, vstart, vcount, radius = grains()
    return RunWriter(path, spec_yaml="name: test\ncompression: {rate: 1.0e-4}\n", seed=7,
                     version="0.1.0", config_hash="c0ffee", vertices=vertices, vstart=vstart,
                     vcount=vcount, radius=radius, bond_ij=[[0, 1], [1, 2], [2, 3], [3, 4]],
                     box=[[0.0, 0.0], [6.0, 2.0]], observables=OBSERVABLES,
                     resume_step=resume_step)


def breakages_until(step):
    """The whole breakage log up to ``step``, as Scene.breakages() gives it."""
    rows = [e for e in EVENTS if e[0] <= step]
    return pd.DataFrame({"step": [e[0] for e in rows], "time": [e[0] * DT for e in rows],
                         "interaction": [e[1] for e in rows], "body_i": [e[2] for e in rows],
                         "body_j": [e[3] for e in rows], "x": [0.1 * e[1] for e in rows],
                         "y": [1.0 for _ in rows], "mode": [e[4] for e in rows]})


def write_steps(w, obs_steps, snap_steps, after=-1):
    """Write the records of the given steps greater than ``after``, in step order."""
    for step in sorted(set(obs_steps) | set(snap_steps)):
        if step <= after:
            continue
        rng = np.random.default_rng(step)
        if step in obs_steps:
            w.write_observables(step, step * DT, {k: float(i + step) for i, k in
                                                  enumerate(OBSERVABLES)})
        if step in snap_steps:
            k = 2 + (step // 100) % 3
            w.write_snapshot(step, step * DT, rng.uniform(0, 6, (N, 2)), rng.uniform(-3, 3, N),
                             rng.normal(size=(N, 2)), rng.normal(size=N),
                             [i not in {e[1] for e in EVENTS if e[0] <= step} for i in range(NB)],
                             [[0.0, 0.0], [6.0, 2.0 - step * 1e-4]], rng.normal(size=(k, 8)))
        w.write_breakages(breakages_until(step))


def datasets(path):
    """{path: array} of every dataset of the file, reached by any link."""
    out = {}

    def walk(group):
        for name, obj in group.items():
            if isinstance(obj, h5py.Group):
                walk(obj)
            else:
                out[f"{group.name}/{name}".replace("//", "/")] = obj[()]

    with h5py.File(path, "r") as f:
        walk(f)
    return out


def assert_same_datasets(a, b):
    da, db = datasets(a), datasets(b)
    assert sorted(da) == sorted(db)
    for name in da:
        assert np.array_equal(np.asarray(da[name]), np.asarray(db[name])), name


OBS = list(range(0, 1000, 100))  # 10 rows
SNAPS = [0, 400, 800]  # contact counts 2, 3, 4


@pytest.fixture
def run(tmp_path):
    path = tmp_path / "run.h5"
    with writer(path) as w:
        write_steps(w, OBS, SNAPS)
    return path


def test_layout_is_valid_h5md(run):
    assert check_h5md(run) == []
    with h5py.File(run, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["version"] == b"0.1.0"
        assert list(f["particles/grains/box"].attrs["boundary"]) == [b"none", b"none"]
        g = f["particles/grains"]
        assert g["position/value"].shape == (3, N, 2)
        assert g["orientation/value"].shape == g["omega/value"].shape == (3, N)
        assert g["vertices_world/value"].shape == (3, 19 + 16, 2)
        assert list(g["position/step"]) == SNAPS
        assert g["box/edges/value"][2].tolist() == [6.0, 2.0 - 800e-4]
        assert f["observables/stress_yy/value"].shape == (10,)
        assert list(f["observables/n_contacts/value"]) == [2.0 + s for s in OBS]
        assert f["connectivity/bonds"].shape == (NB, 2)
        assert f[f["connectivity/bonds"].attrs["particles_group"]].name == "/particles/grains"
        assert f["connectivity/bond_alive/value"][:].tolist() == [
            [1, 1, 1, 1], [1, 0, 1, 1], [0, 0, 1, 0]]
        assert list(f["contacts/offset"]) == [0, 2, 5, 9]
        assert f["contacts/rows"].shape == (9, 8)
        # The whole log was passed at every step: each interaction is recorded once.
        b = f["breakages"]
        assert list(b["interaction"]) == [1, 3, 0]
        assert list(b["step"]) == [250, 450, 450] and list(b["mode"]) == [0, 1, 0]
        assert f["parameters/spec_yaml"].asstr()[()].startswith("name: test")
        assert f["parameters"].attrs["seed"] == 7
        assert f["parameters"].attrs["schema_version"] == 1


@pytest.mark.parametrize("damage, expected", [
    (lambda f: f["h5md"].attrs.__delitem__("version"), "/h5md: attribute version"),
    (lambda f: f.__delitem__("particles/grains/position/time"), "/particles/grains/position"),
    (lambda f: f.__delitem__("observables/strain_yy/time"), "/observables/strain_yy"),
    (lambda f: f.__delitem__("particles/grains/box"), "/particles/grains/box"),
    (lambda f: f["observables/stress_yy/value"].resize((4,)), "/observables/stress_yy/value"),
])
def test_checker_reports_damage(run, tmp_path, damage, expected):
    broken = tmp_path / "broken.h5"
    shutil.copy(run, broken)
    with h5py.File(broken, "r+") as f:
        damage(f)
    problems = check_h5md(broken)
    assert any(expected in p for p in problems), problems


def test_xdmf_names_existing_datasets(run, tmp_path):
    sub = tmp_path / "view"
    sub.mkdir()
    for xdmf in (tmp_path / "run.xdmf", sub / "run.xdmf"):
        write_xdmf(run, xdmf)
        import xml.etree.ElementTree as ET

        root = ET.parse(xdmf).getroot()
        run_grid = root.find("Domain/Grid")
        assert run_grid.get("CollectionType") == "Spatial"
        series = run_grid.findall("Grid")
        assert [g.get("Name") for g in series] == ["grains", "bonds", "platens"]
        for one in series:
            assert one.get("CollectionType") == "Temporal"
            assert len(one.findall("Grid")) == len(SNAPS)
        assert not any(i.get("ItemType") == "HyperSlab" for i in root.iter("DataItem"))
        files = {i.text.strip().split(":")[0] for i in root.iter("DataItem")
                 if i.get("Format") == "HDF"}
        assert {(xdmf.parent / name).resolve() for name in files} == {run.resolve()}
        paths = read_xdmf_paths(xdmf)
        assert paths
        with h5py.File(run, "r") as f:
            for path, dims in paths:
                assert path in f and f[path].shape == dims, (path, dims)
            # Mixed topology: polygon code 3, vertex count, vertex ids, per grain.
            mixed, counts, i = f["xdmf/grain_topology"][:], [], 0
            while i < len(mixed):
                assert mixed[i] == 3
                counts.append(int(mixed[i + 1]))
                i += 2 + mixed[i + 1]
            assert counts == [5, 5, 5, 4, 16]
    assert check_h5md(run) == []


def test_resume_drops_later_records_and_matches_uninterrupted(tmp_path):
    obs, snaps = list(range(100, 700, 100)), [200, 400, 600]
    with writer(tmp_path / "full.h5") as w:
        write_steps(w, obs, snaps)
    resumed = tmp_path / "resumed.h5"
    with writer(resumed) as w:
        write_steps(w, obs, snaps)
    with writer(resumed, resume_step=300) as w:
        with h5py.File(resumed, "r", libver="latest", swmr=True) as f:
            assert list(f["observables/stress_yy/step"]) == [100, 200, 300]
            assert list(f["particles/grains/position/step"]) == [200]
            assert list(f["breakages/step"]) == [250]
            assert list(f["contacts/offset"]) == [0, 4]
        with pytest.raises(ValueError, match="not after"):
            w.write_snapshot(200, 0.2, *([None] * 7))
        write_steps(w, obs, snaps, after=300)
    assert check_h5md(resumed) == []
    assert_same_datasets(tmp_path / "full.h5", resumed)


def _killed_run(path):
    """Subprocess body: write up to step 500, then die without closing."""
    import os

    w = writer(path)
    write_steps(w, list(range(100, 700, 100)), [200, 400, 600])
    w.flush()
    os._exit(1)


def test_resume_after_a_killed_writer(tmp_path):
    obs, snaps = list(range(100, 700, 100)), [200, 400, 600]
    with writer(tmp_path / "full.h5") as w:
        write_steps(w, obs, snaps)
    killed = tmp_path / "killed.h5"
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
            f"from tests.unit.test_run_file import _killed_run; _killed_run({str(killed)!r})")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 1
    assert check_h5md(killed) == []  # valid up to the last flush (read in SWMR mode)
    with writer(killed, resume_step=400) as w:
        write_steps(w, obs, snaps, after=400)
    assert_same_datasets(tmp_path / "full.h5", killed)


def test_resume_refuses_another_config(run):
    vertices, vstart, vcount, radius = grains()
    with pytest.raises(ValueError, match="config_hash"):
        RunWriter(run, spec_yaml="", seed=7, version="0.1.0", config_hash="other",
                  vertices=vertices, vstart=vstart, vcount=vcount, radius=radius,
                  bond_ij=np.zeros((NB, 2), int), box=np.eye(2), observables=OBSERVABLES,
                  resume_step=100)


READER = """
import json, sys, h5py
with h5py.File(sys.argv[1], "r", libver="latest", swmr=True) as f:
    print(json.dumps({"obs": f["observables/stress_yy/value"][:].tolist(),
                      "snap": f["particles/grains/position/step"][:].tolist(),
                      "contacts": int(f["contacts/rows"].shape[0])}))
"""


def test_reader_sees_rows_while_the_writer_is_open(tmp_path):
    path = tmp_path / "run.h5"

    def read():
        out = subprocess.run([sys.executable, "-c", READER, str(path)], capture_output=True,
                             text=True, check=True)
        return json.loads(out.stdout)

    with writer(path) as w:
        write_steps(w, [0, 100], [0])
        w.flush()  # observables' rows are written in batches (and at snapshots)
        assert read() == {"obs": [0.0, 100.0], "snap": [0], "contacts": 2}
        write_steps(w, [200], [200])  # the snapshot flushes the row before it
        assert read() == {"obs": [0.0, 100.0, 200.0], "snap": [0, 200], "contacts": 6}


def test_observables_are_written_in_batches(tmp_path):
    """A row is held until OBSERVABLE_BATCH rows are, or a flush: a reader sees the
    whole batches, then everything after the flush."""
    from cdem.io.run_file import OBSERVABLE_BATCH

    path = tmp_path / "run.h5"
    with writer(path) as w:
        steps = list(range(0, 100 * (OBSERVABLE_BATCH + 3), 100))
        for step in steps:
            w.write_observables(step, step * DT, {k: float(step) for k in OBSERVABLES})
        with h5py.File(path, "r", libver="latest", swmr=True) as f:
            seen = f["observables"][OBSERVABLES[0]]["step"][:]
        assert list(seen) == steps[:OBSERVABLE_BATCH]
        w.flush()
        with h5py.File(path, "r", libver="latest", swmr=True) as f:
            assert list(f["observables"][OBSERVABLES[0]]["step"][:]) == steps


def test_vertices_world_of_a_rotated_square_and_a_disc(tmp_path):
    path = tmp_path / "run.h5"
    square = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]
    with RunWriter(path, spec_yaml="", seed=0, version="0.1.0", config_hash="h",
                   vertices=square, vstart=[0, 4], vcount=[4, 0], radius=[0.71, 0.25],
                   bond_ij=np.zeros((0, 2), int), box=[[0, 0], [5, 5]], observables=[]) as w:
        w.write_snapshot(10, 0.01, [[2.0, 3.0], [1.0, 1.0]], [math.pi / 6, math.pi / 2],
                         np.zeros((2, 2)), np.zeros(2), np.zeros(0, bool), [[0, 0], [5, 5]],
                         np.zeros((0, 8)))
    # Square rotated by 30 degrees about (2, 3): half-diagonal components a, b.
    a, b = (math.sqrt(3) - 1) / 4, (math.sqrt(3) + 1) / 4
    expected = [[2 - a, 3 - b], [2 + b, 3 - a], [2 + a, 3 + b], [2 - b, 3 + a]]
    with h5py.File(path, "r") as f:
        world = f["particles/grains/vertices_world/value"][0]
        assert world.shape == (4 + 16, 2)
        np.testing.assert_allclose(world[:4], expected, atol=1e-14)
        # Disc of radius 0.25 at (1, 1) turned by 90 degrees: vertex 0 straight up,
        # vertex 4 (a quarter turn further) to the left.
        np.testing.assert_allclose(world[4], [1.0, 1.25], atol=1e-14)
        np.testing.assert_allclose(world[8], [0.75, 1.0], atol=1e-14)
        assert list(f["particles/grains/world_vertex_start"]) == [0, 4]
    assert check_h5md(path) == []
    write_xdmf(path, tmp_path / "run.xdmf")  # no bonds: grains only
    with h5py.File(path, "r") as f:
        for p, dims in read_xdmf_paths(tmp_path / "run.xdmf"):
            assert f[p].shape == dims


def test_bad_input_is_refused_without_a_partial_row(tmp_path):
    path = tmp_path / "run.h5"
    with writer(path) as w:
        write_steps(w, [0], [0])
        with pytest.raises(ValueError, match="omegas"):
            w.write_snapshot(100, 0.1, np.zeros((N, 2)), np.zeros(N), np.zeros((N, 2)),
                             np.zeros(N + 1), np.ones(NB, bool), np.eye(2), np.zeros((3, 8)))
        with pytest.raises(ValueError, match="observables"):
            w.write_observables(100, 0.1, {"stress_yy": 1.0})
        with pytest.raises(ValueError, match="mode"):
            w.write_breakages({**breakages_until(300), "mode": ["bending"]})
        assert check_h5md(path) == []  # read in SWMR mode while open
    assert check_h5md(path) == []
    with h5py.File(path, "r") as f:
        assert list(f["contacts/offset"]) == [0, 2] and f["contacts/rows"].shape == (2, 8)


def test_a_3d_writer_refuses_triangles_across_grains_and_a_2d_resume(tmp_path):
    """3D: a triangle whose vertices are not all one polyhedron's rows is refused; a 3D
    file reopened by a 2D writer (no triangles) is refused before anything is truncated
    (it would cut the breakages' columns to different lengths)."""
    import numpy as np

    from cdem.geometry3d import cube, polyhedron_properties
    from cdem.io.run_file import RunWriter, check_h5md, fan_triangles

    h = polyhedron_properties(cube(1.0))
    tris = fan_triangles(h.faces)
    verts = np.concatenate((h.vertices, h.vertices + 2.0))
    kw = dict(spec_yaml="", seed=0, version="t", config_hash="c", vstart=[0, 8],
              vcount=[8, 8], radius=[0.9, 0.9], bond_ij=np.zeros((0, 2)),
              box=np.zeros((2, 3)), observables=["a"])
    bad = np.concatenate((tris, [[0, 1, 9]]))
    with pytest.raises(ValueError, match="not all in one polyhedron"):
        RunWriter(tmp_path / "bad.h5", vertices=verts, triangles=bad, **kw)
    path = tmp_path / "run.h5"
    with RunWriter(path, vertices=verts, triangles=np.concatenate((tris, tris + 8)), **kw):
        pass
    with pytest.raises(ValueError, match="a 3D file, and the writer is 2D"):
        RunWriter(path, vertices=np.zeros((0, 2)), resume_step=0,
                  **{**kw, "vcount": [0, 0], "box": np.zeros((2, 2))})
    assert check_h5md(path) == []
