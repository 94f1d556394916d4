"""``sample.h5``: a packed sample, its cohesive network and its statistics.

Layout (format ``cdem-sample``, :data:`SCHEMA_VERSION`; lengths in d, masses in m):

- root attributes: ``format``, ``schema_version``, ``phi`` (the grains' area fraction,
  the same as ``phi_grain``; kept for readers of older samples), ``phi_grain``,
  ``phi_disc`` and ``phi_basis`` (the solid fraction on both bases and the one the
  spec's ``packing.phi`` names: docs/model.md section 7.1; :func:`sample_phi`),
  ``aspect_ratio``, ``z``, ``z_bulk``, ``n_particles``, ``n_pairs``, ``n_interactions``,
  ``n_contacts``, ``fabric_contacts``, ``fabric_bonds`` (second-order anisotropy),
  ``seed``, ``cdem_version``, ``config_hash``;
- ``/parameters/spec_yaml``: the resolved spec (string);
- ``/grains``: ``kind (n,)`` (0 disc, 1 polygon), ``position (n, 2)``, ``angle (n,)``,
  ``radius (n,)`` (disc radius, 0 for a polygon), ``vstart (n,)``, ``vcount (n,)``,
  ``vertices (m, 2)`` body frame about the centroid, ``area (n,)``, ``mass (n,)``,
  ``inertia (n,)``, ``equivalent_radius (n,)``; attribute ``density``;
- ``/box``: ``faces`` = ``[x_min, y_min, x_max, y_max]``: the removed lateral walls
  and the platens' faces; attribute ``platen_thickness``;
- ``/network``: ``pairs (p, 2)``, ``section (p,)`` (paste section S per interaction,
  ``nan`` for the ``radius`` rule), ``R (p,)``; a voronoi rock's ``edge (p,)`` (its
  cells' shared edge over ``n_pts``, the section of the ``edge`` rule, stored whatever
  the rule); ``interactions (nb, 2)`` and
  ``constants (nb, k)`` (columns ``cdem.engine.layout.BOND_COLUMNS``, their names in
  the attribute ``columns``) as built from the spec's ``cohesion`` section; the
  network's statistics as attributes;
- ``/contacts``: ``body_i, body_j, nx, ny`` of the force-bearing grain contacts at
  the end of compression;
- ``/statistics``: ``contact_histogram``, ``bond_histogram`` (counts over
  :data:`ORIENTATION_BINS` bins of [0, pi)), ``orientation_edges``; the phases'
  wall times and steps as attributes ``<phase>_wall_time_s``, ``<phase>_steps``;
- ``/shape`` (samples written since issue 30): per grain ``inscribed_radius``,
  ``circumradius``, ``disc_fraction`` (area over the circumscribed disc about the
  centroid) and ``elongation`` (:mod:`cdem.prep.shapes`); attributes ``shape``,
  ``n_vertices``, ``disc_share``, ``inscribed_radius_mean``, ``elongation_mean``,
  ``elongation_max``, ``equivalent_diameter_mean`` (and a voronoi rock's ``cell_gap``).

Written to a temporary file beside the target and renamed, so a sample either exists
whole or not at all.
"""

from __future__ import annotations

import json
import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "cdem-sample"
SCHEMA_VERSION = 1
ORIENTATION_BINS = 36
# The solid fraction's root attributes besides ``phi`` (docs/model.md section 7.1).
PHI_KEYS = ("phi_grain", "phi_disc", "phi_basis")


class SampleFileError(ValueError):
    """The file is missing, not HDF5, or not a cdem sample."""


@dataclass
class Sample:
    """A sample read back: everything :func:`read_sample` finds in the file."""

    attrs: dict
    spec_yaml: str
    kind: np.ndarray
    position: np.ndarray
    angle: np.ndarray
    radius: np.ndarray
    vstart: np.ndarray
    vcount: np.ndarray
    vertices: np.ndarray
    area: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    density: float
    box: np.ndarray
    pairs: np.ndarray
    section: np.ndarray
    interactions: np.ndarray
    constants: np.ndarray
    network_stats: dict
    contacts: np.ndarray
    statistics: dict
    edge: np.ndarray | None = None
    shape_info: dict | None = None

    @property
    def n_particles(self) -> int:
        return len(self.kind)

    def shape(self, k):
        """Body-frame vertices (v, 2) of grain ``k``, or its radius for a disc."""
        if self.vcount[k] == 0:
            return float(self.radius[k])
        return self.vertices[self.vstart[k]:self.vstart[k] + self.vcount[k]]

    def world_vertices(self, k) -> np.ndarray:
        """Grain ``k``'s vertices in the world frame (a disc as a 32-gon)."""
        s = self.shape(k)
        if isinstance(s, float):
            t = np.linspace(0.0, 2.0 * np.pi, 32, endpoint=False)
            return self.position[k] + s * np.column_stack((np.cos(t), np.sin(t)))
        c, si = np.cos(self.angle[k]), np.sin(self.angle[k])
        return s @ np.array([[c, si], [-si, c]]) + self.position[k]


def attr_value(value):
    if value is None:
        return "none"
    if isinstance(value, (dict, list, tuple)):
        return json.dumps(value, default=float)
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value


def phi_bases(phi_grain: float, packing, disc_share: float | None = None) -> dict:
    """The solid fraction on both bases (docs/model.md section 7.1), from the grains' area
    fraction ``phi_grain`` and the ``packing`` section the sample was packed with (any
    object with ``shape``, ``n_vertices`` and ``phi_basis``).

    ``phi_disc`` counts the deposited discs: each regular polygon fills the share
    :func:`cdem.prep.packing.inscribed_area_ratio` of its disc, the ratio by which the
    packing turns a disc target into its grain target (``grain_phi``), so ``phi_disc =
    phi_grain / ratio`` (equal for discs). Grains drawn one by one (``random_convex``, a
    ``mixture``) give their own ratio, ``disc_share`` (their area over their
    circumscribed discs'); a voronoi rock has no disc basis (``disc_share`` nan:
    ``phi_disc`` nan). Returns ``phi_grain``, ``phi_disc``, ``phi_basis``.
    """
    from cdem.prep.packing import inscribed_area_ratio, vertex_count

    ratio = inscribed_area_ratio(vertex_count(packing)) if disc_share is None else float(
        disc_share)
    return {"phi_grain": float(phi_grain), "phi_disc": float(phi_grain) / ratio,
            "phi_basis": str(packing.phi_basis)}


def sample_phi(sample: Sample) -> dict:
    """``phi_grain``, ``phi_disc``, ``phi_basis`` of a sample read back.

    A sample written before these attributes existed has only ``phi`` (the grains'
    fraction): the other two then come from the ``packing`` section of its resolved
    spec, ``grain`` when that names no basis (the only reading before
    ``packing.phi_basis`` existed); with no packing section, ``phi_disc`` is None and
    the basis ``grain``.
    """
    import types

    import yaml

    a = sample.attrs
    if all(key in a for key in PHI_KEYS):
        return {"phi_grain": float(a["phi_grain"]), "phi_disc": float(a["phi_disc"]),
                "phi_basis": str(a["phi_basis"])}
    grain = float(a["phi"])
    try:
        packing = (yaml.safe_load(sample.spec_yaml) or {}).get("packing")
    except (yaml.YAMLError, AttributeError):
        packing = None
    if not isinstance(packing, dict):
        return {"phi_grain": grain, "phi_disc": None, "phi_basis": "grain"}
    return phi_bases(grain, types.SimpleNamespace(
        shape=packing.get("shape", "pentagon"), n_vertices=packing.get("n_vertices"),
        phi_basis=packing.get("phi_basis", "grain")))


def phi_label(bases: dict, digits: int = 4) -> str:
    """The solid fraction as the sample line prints it: the basis ``packing.phi`` names
    first, the other beside it, e.g. ``0.8400 (disc; grain 0.6357)``."""
    basis = bases["phi_basis"]
    other = "grain" if basis == "disc" else "disc"
    value, beside = bases[f"phi_{basis}"], bases[f"phi_{other}"]
    if value is None or beside is None or beside != beside:
        # an old sample whose packing is not known, or a voronoi rock (no disc basis)
        return f"{bases['phi_grain']:.{digits}f} (grain)"
    return f"{value:.{digits}f} ({basis}; {other} {beside:.{digits}f})"


@contextmanager
def new_sample_file(path, attrs: dict, spec_yaml: str):
    """The open HDF5 file of a new sample (2D or 3D), its root attributes (``format``,
    ``schema_version``, then ``attrs``) and ``/parameters/spec_yaml`` written; on leaving
    the ``with`` it is renamed onto ``path`` (written beside it: a sample exists whole or
    not at all)."""
    import h5py

    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["schema_version"] = SCHEMA_VERSION
            for key, value in attrs.items():
                f.attrs[key] = attr_value(value)
            f.create_group("parameters").create_dataset("spec_yaml", data=spec_yaml,
                                                        dtype=h5py.string_dtype())
            yield f
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_sample(path, *, attrs: dict, spec_yaml: str, grains: dict, box, network: dict | None,
                 contacts: np.ndarray, statistics: dict, shape: dict | None = None) -> Path:
    """Write ``sample.h5`` atomically (see the module docstring for the layout)."""
    path = Path(path)
    with new_sample_file(path, attrs, spec_yaml) as f:
        g = f.create_group("grains")
        density = grains.pop("density")
        g.attrs["density"] = density
        for key, value in grains.items():
            g.create_dataset(key, data=value)
        b = f.create_group("box")
        b.create_dataset("faces", data=np.asarray(box, dtype=float))
        net = f.create_group("network")
        if network is not None:
            for key in ("pairs", "section", "R", "interactions", "constants"):
                net.create_dataset(key, data=network[key])
            if network.get("edge") is not None:
                net.create_dataset("edge", data=network["edge"])
            net["constants"].attrs["columns"] = json.dumps(network["columns"])
            for key, value in network["stats"].items():
                net.attrs[key] = attr_value(value)
        c = f.create_group("contacts")
        for k, key in enumerate(("body_i", "body_j", "nx", "ny")):
            col = contacts[:, k]
            c.create_dataset(key, data=col.astype(np.int64) if k < 2 else col)
        s = f.create_group("statistics")
        for key, value in statistics.items():
            if isinstance(value, np.ndarray):
                s.create_dataset(key, data=value)
            else:
                s.attrs[key] = attr_value(value)
        if shape is not None:
            g = f.create_group("shape")
            for key, value in shape["datasets"].items():
                g.create_dataset(key, data=value)
            for key, value in shape["attrs"].items():
                g.attrs[key] = attr_value(value)
    return path


def sample_problem(sample: Sample, with_cohesion: bool = True) -> str | None:
    """What is wrong with a sample read back, as a whole (None if nothing): finite
    positions, angles, shapes and masses, the groups' sizes against each other and
    against the root attributes, pair indices in range, and a cohesive network when
    ``with_cohesion`` (a spec with a ``cohesion`` section)."""
    n = len(sample.kind)
    per_grain = {"position": (n, 2), "angle": (n,), "radius": (n,), "vstart": (n,),
                 "vcount": (n,), "area": (n,), "mass": (n,), "inertia": (n,)}
    for name, shape in per_grain.items():
        if getattr(sample, name).shape != shape:
            return (f"damaged: /grains/{name} has shape {getattr(sample, name).shape}, "
                    f"{n} grains expect {shape}")
    if n < 2 or int(sample.attrs.get("n_particles", n)) != n:
        return f"damaged: {n} grains against n_particles {sample.attrs.get('n_particles')}"
    for name in ("position", "angle", "radius", "area", "mass", "inertia", "vertices", "box"):
        if not np.all(np.isfinite(getattr(sample, name))):
            return f"damaged: /grains/{name} holds NaN or infinite values"
    if np.any(sample.mass <= 0) or np.any(sample.area <= 0) or np.any(sample.inertia <= 0):
        return "damaged: a grain's area, mass or inertia is not positive"
    ends = sample.vstart + sample.vcount
    if np.any(sample.vcount < 0) or np.any(ends > len(sample.vertices)):
        return "damaged: /grains/vcount and vstart name vertices that are not there"
    x0, y0, x1, y1 = sample.box
    if not (x1 > x0 and y1 > y0):
        return f"damaged: /box/faces {list(sample.box)} is not a box"
    n_pairs = int(sample.attrs.get("n_pairs", len(sample.pairs)))
    if with_cohesion and n_pairs > 0 and len(sample.pairs) == 0:
        return (f"no cohesive network (/network/pairs missing) but the attributes count "
                f"{n_pairs} pairs and the spec has a cohesion section")
    if len(sample.pairs) != n_pairs:
        return f"damaged: {len(sample.pairs)} pairs in /network against n_pairs {n_pairs}"
    if len(sample.pairs) and (sample.pairs.min() < 0 or sample.pairs.max() >= n):
        return "damaged: /network/pairs names grains that are not there"
    if len(sample.section) != len(sample.pairs):
        return "damaged: /network/section and pairs differ in length"
    if sample.edge is not None and len(sample.edge) != len(sample.pairs):
        return "damaged: /network/edge and pairs differ in length"
    return None


def open_sample(path):
    """The open HDF5 file of a cdem sample (2D or 3D) of this schema version, to use in a
    ``with``; :class:`SampleFileError` if ``path`` is not one."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise SampleFileError(f"sample: no such file (got {str(path)!r})")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise SampleFileError(f"sample: not an HDF5 file (got {str(path)!r})") from None
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise SampleFileError(f"sample: not a cdem sample file, no format={FORMAT!r} "
                              f"attribute (got {str(path)!r})")
    version = int(f.attrs.get("schema_version", -1))
    if version != SCHEMA_VERSION:
        f.close()
        raise SampleFileError(f"sample: schema version {version} is not supported "
                              f"(this cdem reads {SCHEMA_VERSION}) (got {str(path)!r})")
    return f


def read_sample(path) -> Sample:
    """Read a sample file; :class:`SampleFileError` if it is not one."""
    path = Path(path)
    with open_sample(path) as f:
        if int(f.attrs.get("dimension", 2)) != 2:
            raise SampleFileError(f"sample: a 3D sample, read by cdem.io.sample3d "
                                  f"(got {str(path)!r})")
        try:
            g, net = f["grains"], f["network"]
            has_net = "pairs" in net
            empty2 = np.zeros((0, 2), np.int64)
            sample = Sample(
                attrs=dict(f.attrs),
                spec_yaml=f["parameters/spec_yaml"][()].decode(),
                kind=g["kind"][()], position=g["position"][()], angle=g["angle"][()],
                radius=g["radius"][()], vstart=g["vstart"][()], vcount=g["vcount"][()],
                vertices=g["vertices"][()], area=g["area"][()], mass=g["mass"][()],
                inertia=g["inertia"][()], density=float(g.attrs["density"]),
                box=f["box/faces"][()],
                pairs=net["pairs"][()] if has_net else empty2,
                section=net["section"][()] if has_net else np.zeros(0),
                interactions=net["interactions"][()] if has_net else empty2,
                constants=net["constants"][()] if has_net else np.zeros((0, 0)),
                network_stats=dict(net.attrs),
                contacts=np.column_stack([f["contacts"][k][()] for k in
                                          ("body_i", "body_j", "nx", "ny")]),
                statistics={**{k: v[()] for k, v in f["statistics"].items()},
                            **dict(f["statistics"].attrs)},
                edge=net["edge"][()] if has_net and "edge" in net else None,
                shape_info=({**{k: v[()] for k, v in f["shape"].items()},
                             **dict(f["shape"].attrs)} if "shape" in f else None),
            )
        except KeyError as err:
            raise SampleFileError(f"sample: damaged cdem sample, missing {err} "
                                  f"(got {str(path)!r})") from None
    return sample
