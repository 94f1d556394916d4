"""``run.xdmf`` read by VTK's XDMF reader (the ``vtk`` wheel's ``vtkXdmfReader``, the
legacy reader ParaView also offers): every time step, the same three blocks at the
first and the last step, the grains as polygons with their fields, each bonded pair
drawn once, the two platens. ParaView's default Xdmf3 readers are checked by
``scripts/paraview_check.py`` (it needs Debian's ``python3-paraview``)."""

import h5py
import pytest

vtk = pytest.importorskip("vtk")

CONFIG = """name: x
seed: 3
packing: {n_particles: 40, phi: 0.8}
cohesion: {z: 6.0}
compression: {velocity: 2.5e-4, eps_max: 0.05, stop_fraction: 0.0, record_every: 20,
              snapshot_every: 300, checkpoint_every: 600, max_steps: 1200}
"""


def _blocks(reader, time):
    reader.UpdateTimeStep(time)
    out = reader.GetOutputDataObject(0)
    it = out.NewIterator()
    it.InitTraversal()
    found = {}
    while not it.IsDoneWithTraversal():
        ds = it.GetCurrentDataObject()
        cells = ds.GetCellData()
        found[it.GetCurrentMetaData().Get(vtk.vtkCompositeDataSet.NAME())] = (
            ds.GetNumberOfCells(), {cells.GetArrayName(k) for k in range(
                cells.GetNumberOfArrays())}, ds)
        it.GoToNextItem()
    return found


def test_the_legacy_xdmf_reader_opens_every_step(tmp_path):
    from cdem import api
    from cdem.spec import load_spec

    config = tmp_path / "c.yaml"
    config.write_text(CONFIG, encoding="utf-8")
    out = api.compress(load_spec(config), out=tmp_path / "run", quiet=True)
    with h5py.File(out / "run.h5", "r") as f:
        # H5MD: every observable's value carries its unit (README, Units)
        units = {k: g["value"].attrs["unit"].decode() for k, g in f["observables"].items()}
        assert units["stress_top"] == "E_mu" and units["strain"] == "1"
        assert units["kinetic_energy"] == "E_mu d^2" and len(units) == 16
        steps = len(f["particles/grains/position/time"])
        n = f["particles/grains/id"].shape[0]
        pairs = len({tuple(sorted(p)) for p in f["connectivity/bonds"][()]})
    reader = vtk.vtkXdmfReader()
    reader.SetFileName(str(out / "run.xdmf"))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(
        vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert len(times) == steps == 5  # 0, 300, ..., 1200
    for time in (times[0], times[-1]):
        blocks = _blocks(reader, time)
        assert set(blocks) == {"grains", "bonds", "platens"}
        cells, arrays, grains = blocks["grains"]
        assert cells == n and {"id", "velocity", "speed", "omega", "broken"} <= arrays
        assert grains.GetCell(0).GetCellType() == vtk.VTK_POLYGON
        assert blocks["bonds"][0] == pairs and {"alive", "broken_mode"} <= blocks["bonds"][1]
        assert blocks["platens"][0] == 2


CONFIG_3D = """name: x3
dimension: 3
seed: 1
packing: {n_particles: 40, shape: dodecahedron, phi: 0.45, aspect_ratio: 1.5,
          final_mix_travel: 1.0}
cohesion: {E: 1.0, nu: 0.25, sigma_r: 5.0e-3, section: diameter}
compression: {velocity: 2.0e-4, eps_max: 0.02, stop_fraction: 0.0, record_every: 50,
              snapshot_every: 200, max_steps: 600}
"""


@pytest.mark.slow  # a 3D dodecahedra run: 7 s
def test_a_3d_run_opens_with_its_surfaces_centres_bonds_and_platens(tmp_path):
    """A 3D compression writes run.h5 (2D's H5MD layout with a third coordinate; valid
    by ``check_h5md``) and run.xdmf: at every snapshot the legacy reader gives the grains'
    surfaces (every face of every grain as triangles: 36 for an uncut dodecahedron, 12
    pentagons), one point a grain with its velocity, each bonded pair once and the two
    platens; the surfaces' vertices are the grains' own where they are (the first
    grain's, against the sample's centroid and vertices at step 0)."""
    import numpy as np

    from cdem import api
    from cdem.io.run_file import check_h5md
    from cdem.io.sample3d import read_sample3d
    from cdem.spec import load_spec

    config = tmp_path / "c.yaml"
    config.write_text(CONFIG_3D, encoding="utf-8")
    out = api.compress(load_spec(config), out=tmp_path / "run", quiet=True)
    assert check_h5md(out / "run.h5") == []
    with h5py.File(out / "run.h5", "r") as f:
        g = f["particles/grains"]
        steps = len(g["position/time"])
        n = g["id"].shape[0]
        pairs = len({tuple(sorted(p)) for p in f["connectivity/bonds"][()]})
        first = g["vertices_world/value"][0][:g["world_vertex_count"][0]]
        triangles = len(g["world_triangles"])
        per_grain = np.bincount(g["world_triangle_owner"][()], minlength=n)
        uncut = g["vertex_count"][()] == 20
        units = {k: v["value"].attrs["unit"].decode() for k, v in f["observables"].items()}
        assert f["contacts/rows"].shape[1] == 10 and "z" in f["breakages"]

    assert units["stress_top"] == "E_mu" and units["strain"] == "1"
    assert uncut.sum() > n // 2 and (per_grain[uncut] == 36).all() and (per_grain >= 4).all()
    packed = read_sample3d(out / "sample.h5").packed()
    seated = np.sort(np.round(packed.vertices[0] + packed.positions[0], 2), axis=0)
    assert np.abs(np.sort(first, axis=0) - seated).max() < 0.05   # the seating moves it
    reader = vtk.vtkXdmfReader()
    reader.SetFileName(str(out / "run.xdmf"))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(
        vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert len(times) == steps == 4   # 0, 200, 400, 600
    for time in (times[0], times[-1]):
        blocks = _blocks(reader, time)
        assert set(blocks) == {"grains", "centres", "bonds", "platens"}
        cells, arrays, grains = blocks["grains"]
        assert cells == triangles and {"id", "broken"} <= arrays
        assert grains.GetCell(0).GetCellType() == vtk.VTK_TRIANGLE
        centres = blocks["centres"][2]
        assert centres.GetNumberOfPoints() == n
        assert centres.GetPointData().GetArray("velocity").GetNumberOfComponents() == 3
        assert blocks["bonds"][0] == pairs and {"alive", "broken_mode"} <= blocks["bonds"][1]
        assert blocks["platens"][0] == 2
        assert blocks["platens"][2].GetCell(0).GetCellType() == vtk.VTK_HEXAHEDRON
