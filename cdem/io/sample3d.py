"""``sample.h5`` of a 3D sample (``dimension: 3``): packed grains in a square prism.

The same file name, format tag (``cdem-sample``) and schema version as 2D
(:mod:`cdem.io.sample`), with the root attribute ``dimension = 3``; lengths in d (mean
diameter), masses with density 1. Layout:

- root attributes: ``format``, ``schema_version``, ``dimension`` (3), ``shape``
  (``sphere``, a regular solid or ``random_convex``), ``phi`` (the grains' volume
  fraction in the box W x W x H),
  ``aspect_ratio`` (H / W), ``n_particles``, ``seed``, ``cdem_version``,
  ``config_hash``;
- ``/parameters/spec_yaml``: the resolved spec (string);
- ``/grains``: ``position (n, 3)`` (centroids), ``radius (n,)`` (a sphere's radius, a
  polyhedron's bounding radius about its centroid); for polyhedra also ``vertex_count (n,)`` and
  ``vertices (sum of the counts, 3)``: each grain's vertices about its centroid in the
  world frame, grain after grain;
- ``/box``: ``faces`` = ``[0, 0, 0, W, W, H]``;
- ``/statistics``: how the packing went, as attributes (``cdem.prep.packing3d``'s
  ``Packed3D.stats``: the deposit's phi, the press, the final mix, the overlaps).

No network: a 3D compression bonds the Delaunay neighbours after seating its platen
(docs/model.md section 11.2), from the compression spec's cohesion section.

Written to a temporary file beside the target and renamed: a sample exists whole or not
at all.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdem.io.sample import FORMAT, SampleFileError, attr_value, new_sample_file, open_sample


@dataclass
class Sample3D:
    """A 3D sample read back."""

    attrs: dict
    spec_yaml: str
    position: np.ndarray
    radius: np.ndarray
    box: np.ndarray
    statistics: dict
    vertex_count: np.ndarray | None = None
    vertices: np.ndarray | None = None

    @property
    def n_particles(self) -> int:
        return len(self.radius)

    def grain_vertices(self) -> list | None:
        """Each polyhedron's vertices about its centroid (None for spheres)."""
        if self.vertex_count is None:
            return None
        ends = np.cumsum(self.vertex_count)
        return [self.vertices[e - k:e].copy() for k, e in zip(self.vertex_count, ends,
                                                             strict=True)]

    def packed(self):
        """The :class:`cdem.prep.packing3d.Packed3D` that ``compress3d`` takes."""
        from cdem.prep.packing3d import Packed3D

        return Packed3D(radii=self.radius.copy(), positions=self.position.copy(),
                        box=tuple(float(v) for v in self.box), stats=dict(self.statistics),
                        vertices=self.grain_vertices())


def sample_dimension(path) -> int | None:
    """The ``dimension`` attribute of a cdem sample file (2 when absent: every 2D sample),
    or None when ``path`` is not a readable cdem sample."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                return None
            return int(f.attrs.get("dimension", 2))
    except OSError:
        return None


def write_sample3d(path, *, packed, attrs: dict, spec_yaml: str) -> Path:
    """Write ``packed`` (a :class:`~cdem.prep.packing3d.Packed3D`) atomically."""
    with new_sample_file(path, {"dimension": 3, **attrs}, spec_yaml) as f:
        g = f.create_group("grains")
        g.create_dataset("position", data=np.asarray(packed.positions, float))
        g.create_dataset("radius", data=np.asarray(packed.radii, float))
        if packed.vertices is not None:
            g.create_dataset("vertex_count", data=np.array([len(v) for v in packed.vertices]))
            g.create_dataset("vertices", data=np.concatenate(packed.vertices).astype(float))
        f.create_group("box").create_dataset("faces", data=np.asarray(packed.box, float))
        s = f.create_group("statistics")
        for key, value in packed.stats.items():
            s.attrs[key] = attr_value(value)
    return Path(path)


def sample3d_problem(sample: Sample3D) -> str | None:
    """What is wrong with a 3D sample read back (None if nothing)."""
    n = len(sample.radius)
    if sample.position.shape != (n, 3):
        return f"damaged: /grains/position has shape {sample.position.shape}, {n} grains " \
               f"expect {(n, 3)}"
    if n < 2 or int(sample.attrs.get("n_particles", n)) != n:
        return f"damaged: {n} grains against n_particles {sample.attrs.get('n_particles')}"
    for name in ("position", "radius", "box"):
        if not np.all(np.isfinite(getattr(sample, name))):
            return f"damaged: {name} holds NaN or infinite values"
    if np.any(sample.radius <= 0):
        return "damaged: a grain's radius is not positive"
    if sample.box.shape != (6,) or not np.all(sample.box[3:] > sample.box[:3]):
        return f"damaged: /box/faces {list(sample.box)} is not a box"
    if (sample.vertex_count is None) != (sample.vertices is None):
        return "damaged: /grains/vertex_count and /grains/vertices go together"
    shape = sample.attrs.get("shape", "sphere")
    shape = shape.decode() if isinstance(shape, bytes) else str(shape)
    if (shape == "sphere") != (sample.vertex_count is None):
        return (f"damaged: shape {shape!r} with"
                f"{'' if sample.vertex_count is not None else 'out'} /grains/vertices")
    if sample.vertex_count is not None:
        count, v = sample.vertex_count, sample.vertices
        if count.shape != (n,) or np.any(count < 4) or v.shape != (int(count.sum()), 3):
            return (f"damaged: /grains/vertex_count {count.shape} and /grains/vertices "
                    f"{v.shape} do not make {n} polyhedra of at least 4 vertices")
        if not np.all(np.isfinite(v)):
            return "damaged: vertices holds NaN or infinite values"
        reach = np.linalg.norm(v, axis=1)
        beyond = np.flatnonzero(reach > sample.radius.repeat(count) * (1.0 + 1e-9))
        if len(beyond):
            grain = int(np.searchsorted(np.cumsum(count), beyond[0], side="right"))
            return (f"damaged: grain {grain}'s vertex lies {reach[beyond[0]]:.6g} d from "
                    f"its centroid, beyond its radius {sample.radius[grain]:.6g} d")
    return None


def read_sample3d(path) -> Sample3D:
    """Read a 3D sample file; :class:`SampleFileError` if it is not one."""
    path = Path(path)
    with open_sample(path) as f:
        if int(f.attrs.get("dimension", 2)) != 3:
            raise SampleFileError(f"sample: not a 3D cdem sample file (got {str(path)!r})")
        try:
            return Sample3D(attrs=dict(f.attrs),
                            spec_yaml=f["parameters/spec_yaml"][()].decode(),
                            position=f["grains/position"][()], radius=f["grains/radius"][()],
                            box=f["box/faces"][()], statistics=dict(f["statistics"].attrs),
                            vertex_count=(f["grains/vertex_count"][()]
                                          if "grains/vertex_count" in f else None),
                            vertices=(f["grains/vertices"][()]
                                      if "grains/vertices" in f else None))
        except KeyError as err:
            raise SampleFileError(f"sample: damaged cdem sample, missing {err} "
                                  f"(got {str(path)!r})") from None
