"""Open a run's ``run.xdmf`` in ParaView with each of its XDMF readers, check what they
give, and draw the README's screenshot. Runs under ParaView's batch interpreter (Debian:
``apt-get install python3-paraview xvfb``), on a virtual display with software GL:

    Xvfb :58 -screen 0 1600x1600x24 +iglx &
    DISPLAY=:58 MESA_GL_VERSION_OVERRIDE=3.3 LIBGL_ALWAYS_SOFTWARE=1 \
        pvpython scripts/paraview_check.py RUN_DIR [--screenshot docs/figures/paraview.png]

(Debian's ParaView renders through X only; without ``+iglx`` and the two Mesa variables
its GLX context fails about one time in two, ``GLXBadContext``, and ``pvbatch`` under
``xvfb-run`` does not find the display.) The README's picture: RUN_DIR a 5000-grain run
of the friction study (phi 0.7, mu 0.7) after its peak, its run.xdmf rewritten by
``cdem.io.xdmf.write_xdmf`` of this commit.

For each reader (Xdmf3ReaderS, ParaView's default for .xdmf; Xdmf3ReaderT; the legacy
XDMFReader) it checks, at the first and the last time step: the number of time steps,
the three blocks (the grains with their cell arrays, one cell per bonded pair, the two
platens), and for the legacy reader their names (the Xdmf3 readers drop them). It prints one
line per reader and step and exits 1 if any check fails. The screenshot shows the last
step: grains coloured by their broken interactions, the bonds still alive, the platens.

A 3D run (its XDMF has a ``centres`` block) is checked alike: the grains' surfaces (one
triangle a cell, arrays ``id`` and ``broken``), the centroids (one vertex a grain, point
arrays ``id velocity speed omega broken``), the bonds and the two platens (hexahedra);
its screenshot looks at the sample from an oblique angle, cut in half at the middle of
its y extent (ParaView's crinkle clip: the triangles with a vertex at larger y kept,
whole) so that the inside shows.
"""

import argparse
import json
import os
import sys
from pathlib import Path

from paraview import servermanager as sm
from paraview import simple

READERS = ("Xdmf3ReaderS", "Xdmf3ReaderT", "XDMFReader")
GRAIN_ARRAYS = {"id", "velocity", "speed", "omega", "broken"}
SURFACE_ARRAYS = {"id", "broken"}   # 3D: the grains' triangles
CENTRE_ARRAYS = {"id", "velocity", "speed", "omega", "broken"}   # 3D: point arrays


def leaves(source, time):
    """[(block name or None, cells, cell arrays and ``point:``-named point arrays,
    points)] of the reader's output at ``time``."""
    source.UpdatePipeline(time)
    data = sm.Fetch(source)
    out = []
    it = data.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        ds = it.GetCurrentDataObject()
        meta = it.GetCurrentMetaData()
        name = meta.Get(data.NAME()) if meta is not None and meta.Has(data.NAME()) else None
        cd, pd = ds.GetCellData(), ds.GetPointData()
        out.append((name, ds.GetNumberOfCells(),
                    {cd.GetArrayName(k) for k in range(cd.GetNumberOfArrays())}
                    | {f"point:{pd.GetArrayName(k)}" for k in range(pd.GetNumberOfArrays())},
                    ds.GetNumberOfPoints()))
        it.GoToNextItem()
    return out


def check(reader_name, xdmf, expected_steps, n_grains, n_pairs, n_centres=0):
    """The problems of one reader's view of the run (an empty list: none). The Xdmf3
    readers do not carry the block names; the legacy one must. ``n_centres`` > 0: a 3D
    run (``n_grains`` its triangles)."""
    if reader_name == "XDMFReader":
        reader = simple.XDMFReader(FileNames=[str(xdmf)])
    else:
        reader = getattr(simple, reader_name)(FileName=[str(xdmf)])
    times = list(reader.TimestepValues) if reader.TimestepValues else []
    problems = []
    if len(times) != expected_steps:
        problems.append(f"{len(times)} time steps, expected {expected_steps}")
    for time in (times[0], times[-1]) if times else ():
        found = leaves(reader, time)
        if n_centres:
            centres = [f for f in found if {f"point:{a}" for a in CENTRE_ARRAYS} <= f[2]]
            grains = [f for f in found if SURFACE_ARRAYS <= f[2] and f not in centres]
            points = [f[3] for f in centres]   # (the Xdmf3 readers make no vertex cells)
            if points != [n_centres]:
                problems.append(f"t={time:g}: centres {points} points, expected {n_centres}")
        else:
            centres = []
            grains = [f for f in found if GRAIN_ARRAYS <= f[2]]
        bonds = [f for f in found if "alive" in f[2]]
        platens = [f for f in found if f not in grains + bonds + centres]
        if [f[1] for f in grains] != [n_grains]:
            problems.append(f"t={time:g}: grains {[f[1] for f in grains]}, expected {n_grains}")
        if n_pairs and [f[1] for f in bonds] != [n_pairs]:
            problems.append(f"t={time:g}: bonds {[f[1] for f in bonds]}, expected {n_pairs}")
        if [f[1] for f in platens] != [2]:
            problems.append(f"t={time:g}: platens {[f[1] for f in platens]}, expected [2]")
        if reader_name == "XDMFReader":
            names = sorted(str(f[0]) for f in found)
            if names != sorted(["grains", "platens"] + (["bonds"] if n_pairs else [])
                               + (["centres"] if n_centres else [])):
                problems.append(f"t={time:g}: block names {names}")
        print(f"{reader_name} t={time:g}: " + "; ".join(
            f"{name or '(unnamed)'} {cells} cells [{' '.join(sorted(arrays))}]"
            for name, cells, arrays, _ in found))
    simple.Delete(reader)
    return problems


def _view(reader):
    """A white 1200 x 1200 render view at the reader's last time step."""
    view = simple.CreateRenderView()
    view.ViewSize = [1200, 1200]
    view.ViewTime = list(reader.TimestepValues)[-1]
    view.OrientationAxesVisibility = 0
    view.Background = [1, 1, 1]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    return view


def _colour_broken(shown, grains, view):
    """Colour ``shown`` by the cells' ``broken`` (grey none, then pale to dark red), with
    its scalar bar."""
    simple.ColorBy(shown, ("CELLS", "broken"))
    lut = simple.GetColorTransferFunction("broken")
    top = max(1.0, float(grains.CellData["broken"].GetRange()[1]))
    lut.RGBPoints = [0.0, 0.75, 0.75, 0.75, 1.0, 1.0, 0.75, 0.55, top, 0.55, 0.0, 0.0]
    shown.SetScalarBarVisibility(view, True)
    bar = simple.GetScalarBar(lut, view)
    bar.Title = "broken interactions"
    bar.ComponentTitle = ""
    bar.TitleColor = bar.LabelColor = [0, 0, 0]


def screenshot3(xdmf, path):
    """The 3D picture: the last step, oblique, the triangles beyond the middle of the y
    extent kept (the half towards the camera hidden), coloured by their grains' broken
    interactions."""
    reader = simple.XDMFReader(FileNames=[str(xdmf)])
    view = _view(reader)
    grains = simple.ExtractBlock(Input=reader, Selectors=["/Root/grains"])
    grains.UpdatePipeline(view.ViewTime)
    bounds = grains.GetDataInformation().GetBounds()
    mid_y = 0.5 * (bounds[2] + bounds[3])
    half = simple.Clip(Input=grains, ClipType="Plane", Crinkleclip=1)
    half.ClipType.Origin = [0.0, mid_y, 0.0]
    half.ClipType.Normal = [0.0, 1.0, 0.0]
    half.Invert = 0
    _colour_broken(simple.Show(half, view), grains, view)
    platens = simple.ExtractBlock(Input=reader, Selectors=["/Root/platens"])
    p = simple.Show(platens, view)
    p.ColorArrayName = [None, ""]
    p.DiffuseColor = [0.3, 0.3, 0.3]
    p.Opacity = 0.4
    cx, cz = 0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[4] + bounds[5])
    size = max(bounds[1] - bounds[0], bounds[5] - bounds[4])
    view.CameraFocalPoint = [cx, mid_y, cz]
    view.CameraPosition = [cx + 1.2 * size, mid_y - 2.2 * size, cz + 0.9 * size]
    view.CameraViewUp = [0.0, 0.0, 1.0]
    view.ResetCamera()
    simple.Render(view)
    simple.SaveScreenshot(str(path), view, ImageResolution=[1200, 1200])


def screenshot(xdmf, path):
    reader = simple.XDMFReader(FileNames=[str(xdmf)])
    view = _view(reader)
    grains = simple.ExtractBlock(Input=reader, Selectors=["/Root/grains"])
    _colour_broken(simple.Show(grains, view), grains, view)
    bonds = simple.Threshold(Input=simple.ExtractBlock(Input=reader,
                                                       Selectors=["/Root/bonds"]),
                             Scalars=["CELLS", "alive"], LowerThreshold=1, UpperThreshold=2)
    b = simple.Show(bonds, view)
    b.ColorArrayName = [None, ""]
    b.AmbientColor = b.DiffuseColor = [0.2, 0.4, 0.8]
    b.Opacity = 0.5
    platens = simple.ExtractBlock(Input=reader, Selectors=["/Root/platens"])
    p = simple.Show(platens, view)
    p.ColorArrayName = [None, ""]
    p.DiffuseColor = [0.3, 0.3, 0.3]
    view.ResetCamera()
    view.CameraParallelProjection = 1
    simple.Render(view)
    view.CameraParallelScale *= 0.8
    simple.SaveScreenshot(str(path), view, ImageResolution=[1200, 1200])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--screenshot", type=Path)
    args = ap.parse_args()
    xdmf = args.run / "run.xdmf"
    import xml.etree.ElementTree as ET  # (ParaView's Python has no h5py: the XML tells)

    grids = list(ET.parse(xdmf).getroot().iter("Grid"))

    def uniform(name):
        return [g for g in grids if g.get("Name") == name and g.get("GridType") == "Uniform"]

    steps = len(uniform("grains"))
    n = int(uniform("grains")[0].find("Topology").get("NumberOfElements"))
    pairs = int(uniform("bonds")[0].find("Topology").get("NumberOfElements")) if uniform(
        "bonds") else 0
    centres = int(uniform("centres")[0].find("Topology").get("NumberOfElements")) if uniform(
        "centres") else 0
    if args.screenshot:  # (first: a render window opened after the readers' fetches
        (screenshot3 if centres else screenshot)(xdmf, args.screenshot)  # fails under GLX)
        print(f"screenshot: {args.screenshot}")
    problems = {name: check(name, xdmf, steps, n, pairs, centres) for name in READERS}
    for name, found in problems.items():
        print(f"{name}: {'ok' if not found else '; '.join(found)}")
    print(json.dumps({k: not v for k, v in problems.items()}))
    sys.stdout.flush()  # (os._exit: ParaView's teardown of the render window under Xvfb
    os._exit(1 if any(problems.values()) else 0)  # can fail with GLXBadContext)


if __name__ == "__main__":
    main()
