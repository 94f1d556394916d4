"""``run.xdmf``: the XDMF sidecar that makes ParaView open ``run.h5`` as a time series.

A Spatial collection of three Temporal collections (so a reader names its blocks
``grains``, ``bonds`` and ``platens`` at every step; a Temporal collection of Spatial
ones gets ``grains[8]`` at step 8 from VTK's legacy reader), one grid a snapshot:

- ``grains``: one polygon cell per grain (``Mixed`` topology of Polygon cells, or
  ``Polygon`` when all grains have the same vertex count) over the grains' outlines;
  cell attributes ``id``, ``velocity`` (d/t0, a 3-vector with z = 0), ``speed``
  (d/t0), ``omega`` (rad/t0), ``broken`` (the grain's broken interactions so far);
- ``bonds`` (when there are any): one ``Polyline`` cell of 2 nodes per bonded pair
  (drawn once, whatever its interactions) between the grains' centroids; cell
  attributes ``alive`` (its interactions still alive, 0 to 2) and ``broken_mode``
  (0 none broken, 1 tension, 2 shear: the mode of the pair's lower-numbered
  broken interaction);
- ``platens``: the two platens as rectangles (quads) at their positions.

A 3D run (``box`` attribute ``dimension`` 3) has four blocks: ``grains``, every grain's
surface as triangles (``Triangle`` topology over ``vertices_world``; cell attributes
``id`` and ``broken``, a grain's on each of its triangles); ``centres``, one vertex a grain
at its centroid (point attributes ``id``, ``velocity``, ``speed``, ``omega`` (a world
vector), ``broken``: for glyphs, and cheaper than repeating them on every triangle);
``bonds`` as in 2D with XYZ geometry; ``platens``, two thin hexahedra (drawn
:data:`PLATEN_DRAWN_3D` thick) on the platens' faces.

Every array a DataItem names is a plain HDF5 dataset (no HyperSlab: ParaView 5.11's
Xdmf3 readers crash on hyperslab geometry, ``Skipping unrecognized array type``, then
SIGSEGV in ``vtkXdmf3DataSet::CopyShape``). The per-snapshot arrays are written into
``run.h5`` under ``/xdmf/t<k>`` when the sidecar is written, after the run; the static
ones (topologies, ids) under ``/xdmf``.

ParaView: open ``run.xdmf`` with the reader it offers first (Xdmf3ReaderS) or with
the legacy "XDMF Reader"; both give the three blocks at every time step
(``scripts/paraview_check.py`` checks the three readers and draws the README's picture).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np

from cdem.io.run_file import GRAINS

POLYGON = 3  # XDMF cell code of a polygon, followed by its vertex count in Mixed topologies
# Platen thickness drawn [d] (the experiments' own, cdem.prep.sample.PLATEN_THICKNESS).
PLATEN_DRAWN = 4.0
# 3D: the platens drawn this thick [d] and this much wider than the sample on each side
# (thin slabs, so that a view of the sample is not a view of its platens).
PLATEN_DRAWN_3D = 0.5


def _dims(shape):
    return " ".join(str(int(s)) for s in shape)


def _number_type(dtype):
    dtype = np.dtype(dtype)
    kind = {"f": "Float", "i": "Int", "u": "UInt", "b": "UChar"}[dtype.kind]
    if kind == "UInt" and dtype.itemsize == 1:
        kind = "UChar"
    return {"NumberType": kind, "Precision": str(dtype.itemsize)}


def _hdf(parent, ref, ds):
    """DataItem naming the whole dataset ``ds``."""
    item = ET.SubElement(parent, "DataItem", Format="HDF", Dimensions=_dims(ds.shape),
                         **_number_type(ds.dtype))
    item.text = f"{ref}:{ds.name}"
    return item


def _attribute(grid, name, ref, ds, kind="Scalar", center="Cell"):
    attr = ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center=center)
    _hdf(attr, ref, ds)


def _grain_topology(f):
    """Write /xdmf/grain_cells (n, k) if every grain has k vertices, else /xdmf/grain_topology."""
    g = f[GRAINS]
    wstart, wcount = g["world_vertex_start"][:], g["world_vertex_count"][:]
    n, m = len(wcount), int(wcount.sum())
    x = f["xdmf"]
    if n and np.all(wcount == wcount[0]):
        cells = wstart[:, None] + np.arange(wcount[0])
        return "Polygon", x.create_dataset("grain_cells", data=cells.astype(np.int64))
    mixed = np.empty(2 * n + m, dtype=np.int64)
    head = 2 * np.arange(n) + wstart  # each cell: code, vertex count, vertex ids
    mixed[head], mixed[head + 1] = POLYGON, wcount
    body = np.ones(len(mixed), dtype=bool)
    body[head] = body[head + 1] = False
    mixed[body] = np.arange(m)
    return "Mixed", x.create_dataset("grain_topology", data=mixed)


def bonded_pairs(bonds: np.ndarray):
    """The distinct pairs of the interactions ``bonds (nb, 2)`` and, per interaction,
    its pair's index: ``(pairs (p, 2), which (nb,))``."""
    key = np.sort(bonds, axis=1)
    pairs, which = np.unique(key, axis=0, return_inverse=True)
    return pairs.astype(np.int64), which.ravel()


def _pair_states(alive, which, n_pairs, modes):
    """Per pair at one snapshot: alive interactions, and the first breakage's mode (1
    tension, 2 shear, 0 none; the lower-numbered broken interaction's when both are).
    ``modes (nb,)``: an interaction's breakage mode code."""
    alive_pairs = np.bincount(which, weights=alive.astype(float), minlength=n_pairs)
    mode = np.zeros(n_pairs, np.uint8)
    broken = np.flatnonzero(alive == 0)
    for k in broken[::-1]:  # the first (lowest index) wins
        mode[which[k]] = modes[k]
    return alive_pairs.astype(np.uint8), mode


def write_xdmf(h5_path, xdmf_path) -> None:
    """Write the XDMF sidecar of a closed ``run.h5`` (and its ``/xdmf`` arrays).

    Parameters
    ----------
    h5_path : str or Path
        The run file, written by :class:`cdem.io.run_file.RunWriter` and closed;
        it is opened read-write to (re)write its ``/xdmf`` group.
    xdmf_path : str or Path
        The sidecar to write; it names ``h5_path`` relative to its own folder.
    """
    h5_path, xdmf_path = Path(h5_path), Path(xdmf_path)
    ref = Path(os.path.relpath(h5_path.resolve(), xdmf_path.resolve().parent)).as_posix()
    root = ET.Element("Xdmf", Version="3.0")
    run = ET.SubElement(ET.SubElement(root, "Domain"), "Grid", Name="run",
                        GridType="Collection", CollectionType="Spatial")
    with h5py.File(h5_path, "r+") as f:
        dim = int(np.ravel(f[GRAINS]["box"].attrs["dimension"])[0])
        blocks = ("grains", "bonds", "platens") if dim == 2 else ("grains", "centres",
                                                                  "bonds", "platens")
        series = {name: ET.SubElement(run, "Grid", Name=name, GridType="Collection",
                                      CollectionType="Temporal") for name in blocks}
        if "xdmf" in f:
            del f["xdmf"]
        x = f.create_group("xdmf")
        if dim == 3:
            _write3(f, x, ref, series)
        else:
            _write2(f, x, ref, series)
    if not len(series["bonds"]):
        run.remove(series["bonds"])
    ET.indent(root)
    tmp = xdmf_path.with_name(f".{xdmf_path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8") as out:
        out.write('<?xml version="1.0" encoding="utf-8"?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n')
        out.write(ET.tostring(root, encoding="unicode"))
        out.write("\n")
    os.replace(tmp, xdmf_path)


def _bond_modes(f):
    """The run's interactions ``(nb, 2)``, their pairs and pair index, and each
    interaction's breakage mode code (0 none, 1 tension, 2 shear)."""
    bonds = f["connectivity/bonds"][()]
    pairs, which = bonded_pairs(bonds) if len(bonds) else (np.zeros((0, 2), np.int64),
                                                           np.zeros(0, np.int64))
    modes = np.zeros(len(bonds), np.uint8)
    brk = f["breakages"]
    if len(brk["interaction"]):
        modes[brk["interaction"][()]] = brk["mode"][()] + 1  # 0 tension -> 1, shear -> 2
    return bonds, pairs, which, modes


def _uniform(series, name, time):
    grid = ET.SubElement(series, "Grid", Name=name, GridType="Uniform")
    ET.SubElement(grid, "Time", Value=repr(float(time)))
    return grid


def _bonds_grid(s, series, ref, time, states, pair_ds, centres, geometry):
    """One snapshot's ``bonds`` grid: a line per bonded pair between the centroids
    (``centres``: their dataset, or their array, written as ``centres`` after the pairs'
    states), with ``alive`` and ``broken_mode`` (:func:`_pair_states` of ``states``)."""
    n_alive, mode = _pair_states(*states)
    a = s.create_dataset("bond_alive", data=n_alive)
    m = s.create_dataset("bond_broken_mode", data=mode)
    where = centres if isinstance(centres, h5py.Dataset) else s.create_dataset(
        "centres", data=centres)
    links = _uniform(series, "bonds", time)
    top = ET.SubElement(links, "Topology", TopologyType="Polyline", NodesPerElement="2",
                        NumberOfElements=str(len(pair_ds)))
    _hdf(top, ref, pair_ds)
    _hdf(ET.SubElement(links, "Geometry", GeometryType=geometry), ref, where)
    _attribute(links, "alive", ref, a)
    _attribute(links, "broken_mode", ref, m)


def _write3(f, x, ref, series):
    """The 3D blocks: ``grains`` (each grain's surface as triangles; cell attributes
    ``id`` and ``broken``), ``centres`` (a vertex per grain; ``id``, ``velocity``,
    ``speed``, ``omega``, ``broken``), ``bonds`` (a line per bonded pair between the
    centroids; ``alive``, ``broken_mode``) and ``platens`` (two hexahedra)."""
    g = f[GRAINS]
    n = g["id"].shape[0]
    tris = x.create_dataset("grain_triangles", data=g["world_triangles"][()])
    owner = g["world_triangle_owner"][()]
    tri_id = x.create_dataset("triangle_id", data=owner.astype(np.int64))
    ids = g["id"]
    bonds, pairs, which, modes = _bond_modes(f)
    pair_ds = x.create_dataset("bond_pairs", data=pairs)
    hexes = x.create_dataset("platen_cells", data=np.arange(16).reshape(2, 8))
    alive_all = f["connectivity/bond_alive/value"]
    edges, offset = g["box/edges/value"], g["box/offset/value"]
    for t, time in enumerate(g["position/time"][:]):
        s = x.create_group(f"t{t:05d}")
        verts = s.create_dataset("vertices", data=g["vertices_world/value"][t])
        centres = s.create_dataset("centres", data=g["position/value"][t])
        vel = g["velocity/value"][t]
        vel_ds = s.create_dataset("velocity", data=vel)
        speed = s.create_dataset("speed", data=np.linalg.norm(vel, axis=1))
        omega = s.create_dataset("omega", data=g["omega/value"][t])
        alive = alive_all[t] if len(bonds) else np.zeros(0, np.uint8)
        broken_grain = (np.bincount(bonds[alive == 0].ravel(), minlength=n) if len(bonds)
                        else np.zeros(n)).astype(np.int32)
        broken = s.create_dataset("broken", data=broken_grain)
        broken_tri = s.create_dataset("broken_triangle", data=broken_grain[owner])
        (x0, y0, z0), (w, d, h) = offset[t], edges[t]
        th = PLATEN_DRAWN_3D
        corners = []
        for lo, hi in ((z0 - th, z0), (z0 + h, z0 + h + th)):
            for z in (lo, hi):
                corners += [[x0 - th, y0 - th, z], [x0 + w + th, y0 - th, z],
                            [x0 + w + th, y0 + d + th, z], [x0 - th, y0 + d + th, z]]
        plat = s.create_dataset("platen_points", data=np.array(corners))
        grains = _uniform(series["grains"], "grains", time)
        top = ET.SubElement(grains, "Topology", TopologyType="Triangle",
                            NumberOfElements=str(len(owner)))
        _hdf(top, ref, tris)
        _hdf(ET.SubElement(grains, "Geometry", GeometryType="XYZ"), ref, verts)
        _attribute(grains, "id", ref, tri_id)
        _attribute(grains, "broken", ref, broken_tri)
        dots = _uniform(series["centres"], "centres", time)
        ET.SubElement(dots, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n),
                      NodesPerElement="1")
        _hdf(ET.SubElement(dots, "Geometry", GeometryType="XYZ"), ref, centres)
        _attribute(dots, "id", ref, ids, center="Node")
        _attribute(dots, "velocity", ref, vel_ds, kind="Vector", center="Node")
        _attribute(dots, "speed", ref, speed, center="Node")
        _attribute(dots, "omega", ref, omega, kind="Vector", center="Node")
        _attribute(dots, "broken", ref, broken, center="Node")
        if len(bonds):
            _bonds_grid(s, series["bonds"], ref, time, (alive, which, len(pairs), modes),
                        pair_ds, centres, "XYZ")
        platens = _uniform(series["platens"], "platens", time)
        top = ET.SubElement(platens, "Topology", TopologyType="Hexahedron",
                            NumberOfElements="2")
        _hdf(top, ref, hexes)
        _hdf(ET.SubElement(platens, "Geometry", GeometryType="XYZ"), ref, plat)


def _write2(f, x, ref, series):
    """The 2D blocks (the module docstring)."""
    g = f[GRAINS]
    kind, topo = _grain_topology(f)
    n = g["id"].shape[0]
    ids = g["id"]
    bonds, pairs, which, modes = _bond_modes(f)
    pair_ds = x.create_dataset("bond_pairs", data=pairs)
    platen_cells = x.create_dataset("platen_cells", data=np.array([[0, 1, 2, 3],
                                                                   [4, 5, 6, 7]]))
    alive_all = f["connectivity/bond_alive/value"]
    edges, offset = g["box/edges/value"], g["box/offset/value"]
    for t, time in enumerate(g["position/time"][:]):
        s = x.create_group(f"t{t:05d}")
        verts = s.create_dataset("vertices", data=g["vertices_world/value"][t])
        vel = g["velocity/value"][t]
        vel3 = s.create_dataset("velocity", data=np.column_stack((vel, np.zeros(n))))
        speed = s.create_dataset("speed", data=np.hypot(vel[:, 0], vel[:, 1]))
        omega = s.create_dataset("omega", data=g["omega/value"][t])
        alive = alive_all[t] if len(bonds) else np.zeros(0, np.uint8)
        broken_grain = np.bincount(bonds[alive == 0].ravel(), minlength=n) if len(
            bonds) else np.zeros(n)
        broken = s.create_dataset("broken", data=broken_grain.astype(np.int32))
        (x0, y0), (w, h) = offset[t], edges[t]
        th = PLATEN_DRAWN
        plat = s.create_dataset("platen_points", data=np.array([
            [x0 - th, y0 - th], [x0 + w + th, y0 - th], [x0 + w + th, y0], [x0 - th, y0],
            [x0 - th, y0 + h], [x0 + w + th, y0 + h], [x0 + w + th, y0 + h + th],
            [x0 - th, y0 + h + th]]))
        grains = ET.SubElement(series["grains"], "Grid", Name="grains", GridType="Uniform")
        ET.SubElement(grains, "Time", Value=repr(float(time)))
        top = ET.SubElement(grains, "Topology", TopologyType=kind, NumberOfElements=str(n))
        if kind == "Polygon":
            top.set("NodesPerElement", str(topo.shape[1]))
        _hdf(top, ref, topo)
        _hdf(ET.SubElement(grains, "Geometry", GeometryType="XY"), ref, verts)
        _attribute(grains, "id", ref, ids)
        _attribute(grains, "velocity", ref, vel3, kind="Vector")
        _attribute(grains, "speed", ref, speed)
        _attribute(grains, "omega", ref, omega)
        _attribute(grains, "broken", ref, broken)
        if len(bonds):
            _bonds_grid(s, series["bonds"], ref, time, (alive, which, len(pairs), modes),
                        pair_ds, g["position/value"][t], "XY")
        platens = ET.SubElement(series["platens"], "Grid", Name="platens",
                                GridType="Uniform")
        ET.SubElement(platens, "Time", Value=repr(float(time)))
        top = ET.SubElement(platens, "Topology", TopologyType="Quadrilateral",
                            NumberOfElements="2")
        _hdf(top, ref, platen_cells)
        _hdf(ET.SubElement(platens, "Geometry", GeometryType="XY"), ref, plat)


def read_xdmf_paths(xdmf_path) -> list[tuple[str, tuple[int, ...]]]:
    """(HDF5 dataset path, stated Dimensions) of every ``Format="HDF"`` DataItem, in order."""
    root = ET.parse(xdmf_path).getroot()
    return [(item.text.strip().split(":", 1)[1], tuple(int(d) for d in item.get("Dimensions")
                                                       .split()))
            for item in root.iter("DataItem") if item.get("Format") == "HDF"]
