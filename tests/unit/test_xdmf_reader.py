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
