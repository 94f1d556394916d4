"""``run.xdmf``: the XDMF 3 sidecar that makes ParaView open ``run.h5`` as a time series.

One Temporal collection of Spatial collections, one per snapshot t, each with

- ``grains``: one polygon cell per grain (``Mixed`` topology of Polygon cells,
  or ``Polygon`` when all grains have the same vertex count) over the points
  ``vertices_world[t]``; cell attributes ``id``, ``speed`` (d/t0), ``omega``
  (rad/t0);
- ``bonds`` (when there are any): one ``Polyline`` cell of 2 nodes per cohesive
  interaction over the points ``position[t]``; cell attribute ``alive``.

Time-dependent arrays are HyperSlabs picking row t of the (T, ...) datasets.
The static arrays only the XDMF needs are written into ``run.h5`` under
``/xdmf``: ``grain_topology`` (2 n + M,) or ``grain_cells`` (n, k), and ``speed``
(T, n), the norm of the velocities.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np

from cdem.io.run_file import GRAINS

POLYGON = 3  # XDMF cell code of a polygon, followed by its vertex count in Mixed topologies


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


def _row(parent, ref, ds, t):
    """HyperSlab DataItem picking row ``t`` of ``ds`` (shape (T, ...)): shape ds.shape[1:].

    Its first child is a comment naming the row: VTK's XDMF reader keys its
    geometry cache on the first child's text (and reports an error when there is
    none), so the key must differ from one snapshot to the next.
    """
    shape = ds.shape
    slab = ET.SubElement(parent, "DataItem", ItemType="HyperSlab", Type="HyperSlab",
                         Dimensions=_dims(shape[1:]), **_number_type(ds.dtype))
    slab.append(ET.Comment(f" row {t} of {ds.name} "))
    start, stride, count = [t] + [0] * (len(shape) - 1), [1] * len(shape), [1, *shape[1:]]
    sel = ET.SubElement(slab, "DataItem", Format="XML", NumberType="Int",
                        Dimensions=f"3 {len(shape)}")
    sel.text = "\n".join(_dims(r) for r in (start, stride, count))
    _hdf(slab, ref, ds)
    return slab


def _attribute(grid, name, center="Cell"):
    return ET.SubElement(grid, "Attribute", Name=name, AttributeType="Scalar", Center=center)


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
    series = ET.SubElement(ET.SubElement(root, "Domain"), "Grid", Name="run",
                           GridType="Collection", CollectionType="Temporal")
    with h5py.File(h5_path, "r+") as f:
        if "xdmf" in f:
            del f["xdmf"]
        f.create_group("xdmf")
        g = f[GRAINS]
        kind, topo = _grain_topology(f)
        n = g["id"].shape[0]
        vel = g["velocity/value"]
        speed = f["xdmf"].create_dataset("speed", shape=vel.shape[:2], dtype=np.float64)
        for t in range(vel.shape[0]):
            speed[t] = np.hypot(vel[t, :, 0], vel[t, :, 1])
        bonds, alive = f["connectivity/bonds"], f["connectivity/bond_alive/value"]
        for t, time in enumerate(g["position/time"][:]):
            snap = ET.SubElement(series, "Grid", Name=f"snapshot_{t}", GridType="Collection",
                                 CollectionType="Spatial")
            ET.SubElement(snap, "Time", Value=repr(float(time)))
            grains = ET.SubElement(snap, "Grid", Name="grains", GridType="Uniform")
            ET.SubElement(grains, "Time", Value=repr(float(time)))
            top = ET.SubElement(grains, "Topology", TopologyType=kind, NumberOfElements=str(n))
            if kind == "Polygon":
                top.set("NodesPerElement", str(topo.shape[1]))
            _hdf(top, ref, topo)
            _row(ET.SubElement(grains, "Geometry", GeometryType="XY"), ref,
                 g["vertices_world/value"], t)
            _hdf(_attribute(grains, "id"), ref, g["id"])
            _row(_attribute(grains, "speed"), ref, speed, t)
            _row(_attribute(grains, "omega"), ref, g["omega/value"], t)
            if bonds.shape[0] == 0:
                continue
            links = ET.SubElement(snap, "Grid", Name="bonds", GridType="Uniform")
            ET.SubElement(links, "Time", Value=repr(float(time)))
            top = ET.SubElement(links, "Topology", TopologyType="Polyline", NodesPerElement="2",
                                NumberOfElements=str(bonds.shape[0]))
            _hdf(top, ref, bonds)
            _row(ET.SubElement(links, "Geometry", GeometryType="XY"), ref,
                 g["position/value"], t)
            _row(_attribute(links, "alive"), ref, alive, t)
    ET.indent(root)
    for slab in root.iter("DataItem"):
        if slab.get("ItemType") == "HyperSlab":
            slab.text = None  # the comment first, no blank text before it
    with open(xdmf_path, "w", encoding="utf-8") as out:
        out.write('<?xml version="1.0" encoding="utf-8"?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n')
        out.write(ET.tostring(root, encoding="unicode"))
        out.write("\n")


def read_xdmf_paths(xdmf_path) -> list[tuple[str, tuple[int, ...]]]:
    """(HDF5 dataset path, stated Dimensions) of every ``Format="HDF"`` DataItem, in order."""
    root = ET.parse(xdmf_path).getroot()
    return [(item.text.strip().split(":", 1)[1], tuple(int(d) for d in item.get("Dimensions")
                                                       .split()))
            for item in root.iter("DataItem") if item.get("Format") == "HDF"]
