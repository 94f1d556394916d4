"""``run.h5``: the time series of a run in the H5MD 1.1 layout.

Shapes: ``T`` snapshots, ``R`` observable rows, ``n`` grains, ``m`` body-frame
polygon vertices, ``M`` world vertices (polygons' own plus a 16-gon per disc),
``nb`` cohesive interactions, ``K`` contact rows over all snapshots, ``B``
breakages. Lengths in d, time in t0, angles in rad.

::

    /h5md                             attr version = [1, 1]; author (name), creator (name, version)
    /particles/grains/box                 attrs dimension = 2, boundary = ["none", "none"]
        box/edges/{step, time, value (T, 2)}    x_max - x_min, y_max - y_min
        box/offset/{step, time, value (T, 2)}   x_min, y_min
        position/{step (T,), time (T,), value (T, n, 2)}
        orientation/{..., value (T, n)}         angle
        velocity/{..., value (T, n, 2)}, omega/{..., value (T, n)}
        vertices_world/{..., value (T, M, 2)}   drawn outline of every grain
        id, radius, vertex_start, vertex_count (n,); vertices (m, 2) body frame;
        world_vertex_start, world_vertex_count (n,): rows of grain k in vertices_world
    /observables/<name>/{step (R,), time (R,), value (R,)}
    /connectivity/bonds (nb, 2)           attr particles_group (object reference)
    /connectivity/bond_alive/{step, time, value (T, nb) uint8}
    /contacts/{step (T,), time (T,), offset (T + 1,), rows (K, 8)}
        rows offset[t]:offset[t + 1] are snapshot t: body_i, body_j, x, y, nx, ny, fn, ft
    /breakages/{step, time, interaction, body_i, body_j, x, y, mode} (B,)
    /parameters/spec_yaml (scalar string), initial_box (2, 2)
        attrs seed, cdem_version, config_hash, schema_version

In 3D (``box`` attribute ``dimension = 3``) the same groups with a third coordinate:
``box/edges``, ``box/offset`` ``(T, 3)``; ``position``, ``velocity`` ``(T, n, 3)``;
``orientation`` ``(T, n, 4)``, the unit quaternion ``(w, x, y, z)`` of each grain's
principal axes (the frame of ``vertices``); ``omega`` ``(T, n, 3)`` (world frame);
``vertices_world`` ``(T, M, 3)``, every grain's surface (a polyhedron's own vertices, a
sphere as the hull of :data:`SPHERE_POINTS` points on it); static ``triangles (F, 3)``
(rows of ``vertices``: the polyhedra's faces fanned into triangles),
``world_triangles (F', 3)`` (rows of ``vertices_world``) and ``world_triangle_owner
(F',)``; contact rows ``body_i, body_j, x, y, z, nx, ny, nz, fn, ft``; breakages with
a ``z`` column; ``initial_box (2, 3)``.

Every snapshot element shares one ``step`` and one ``time`` dataset (hard
links, as H5MD allows), and so do the observables. A row is complete when its
``step`` is: each write fills the values first and ``step`` last, then flushes,
so a reader in SWMR mode (``h5py.File(path, "r", libver="latest", swmr=True)``)
reads ``len(step)`` rows and a crashed file is valid up to its last flush.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

SCHEMA_VERSION = 1
DISC_SIDES = 16
# v110 as the lower bound: the oldest format with SWMR, readable by HDF5 >= 1.10.
LIBVER = ("v110", "latest")
GRAINS = "/particles/grains"
SNAPSHOT_ELEMENTS = ("box/edges", "box/offset", "position", "orientation", "velocity", "omega",
                     "vertices_world")
CONTACT_COLUMNS = ("body_i", "body_j", "x", "y", "nx", "ny", "fn", "ft")
N_CONTACT_COLUMNS = len(CONTACT_COLUMNS)
CONTACT_COLUMNS_3D = ("body_i", "body_j", "x", "y", "z", "nx", "ny", "nz", "fn", "ft")
BREAKAGE_COLUMNS = {"step": np.int64, "time": np.float64, "interaction": np.int64,
                    "body_i": np.int64, "body_j": np.int64, "x": np.float64, "y": np.float64,
                    "mode": np.int8}
BREAKAGE_COLUMNS_3D = {**{k: v for k, v in BREAKAGE_COLUMNS.items() if k != "mode"},
                       "z": np.float64, "mode": np.int8}
# A sphere is drawn as the hull of this many points spread on it (a Fibonacci lattice).
SPHERE_POINTS = 42
MODE_CODES = {"tension": 0, "shear": 1}
# Observable rows written to the file at once (RunWriter.write_observables).
OBSERVABLE_BATCH = 50


def world_layout(vertices, vstart, vcount, radius):
    """Body-frame outline of every grain, as drawn in ``vertices_world``.

    Parameters
    ----------
    vertices : (m, 2) float
        Polygon vertices in the body frame (d), all grains concatenated.
    vstart, vcount : (n,) int
        First row and number of rows of grain k in ``vertices`` (count 0: disc).
    radius : (n,) float
        Disc radius (d); a disc is drawn as a regular 16-gon with vertex 0 on
        its body x axis.

    Returns
    -------
    template : (M, 2) float
        Outline vertices in the body frame (d).
    owner : (M,) int
        Grain of each outline vertex.
    wstart, wcount : (n,) int
        First row and number of rows of grain k in ``template``.
    """
    a = 2.0 * np.pi * np.arange(DISC_SIDES) / DISC_SIDES
    unit = np.column_stack((np.cos(a), np.sin(a)))
    parts = [vertices[s:s + c] if c > 0 else r * unit
             for s, c, r in zip(vstart, vcount, radius, strict=True)]
    wcount = np.array([len(p) for p in parts], dtype=np.int64)
    wstart = np.concatenate(([0], np.cumsum(wcount)[:-1])).astype(np.int64)
    template = np.concatenate(parts) if parts else np.zeros((0, 2))
    return template, np.repeat(np.arange(len(parts)), wcount), wstart, wcount


def contact_columns(dim: int) -> tuple:
    """The columns of a contact row in ``dim`` dimensions."""
    return CONTACT_COLUMNS if dim == 2 else CONTACT_COLUMNS_3D


def breakage_columns(dim: int) -> dict:
    """The breakage columns (name: dtype) in ``dim`` dimensions."""
    return BREAKAGE_COLUMNS if dim == 2 else BREAKAGE_COLUMNS_3D


def sphere_surface():
    """The unit sphere as drawn: ``(vertices (SPHERE_POINTS, 3), triangles (f, 3))``, the
    hull of a Fibonacci lattice (deterministic), its triangles counter-clockwise seen from
    outside."""
    from cdem.geometry3d import polyhedron_properties

    k = np.arange(SPHERE_POINTS) + 0.5
    z = 1.0 - 2.0 * k / SPHERE_POINTS
    a = np.pi * (1.0 + 5.0 ** 0.5) * k
    pts = np.column_stack((np.sqrt(1.0 - z * z) * np.cos(a), np.sqrt(1.0 - z * z) * np.sin(a), z))
    hull = polyhedron_properties(pts)
    verts = hull.rotation @ hull.vertices.T
    verts = (verts.T + hull.centroid)
    return verts / np.linalg.norm(verts, axis=1)[:, None], fan_triangles(hull.faces)


def fan_triangles(faces) -> np.ndarray:
    """The polygons ``faces`` (vertex-index sequences) as triangles ``(f, 3)``, each fanned
    from its first vertex (the faces are convex)."""
    tris = [(f[0], f[j], f[j + 1]) for f in faces for j in range(1, len(f) - 1)]
    return np.array(tris, dtype=np.int64).reshape(-1, 3)


def world_layout3(vertices, vstart, vcount, radius, triangles):
    """The 3D counterpart of :func:`world_layout`: each grain's surface in its body frame.
    ``triangles (F, 3)`` index ``vertices`` (rows of one grain each); a sphere (count 0)
    is drawn as :func:`sphere_surface` of its radius. Returns ``template (M, 3), owner
    (M,), wstart, wcount (n,), world_triangles (F', 3)`` (rows of ``template``) and
    ``triangle_owner (F',)``."""
    unit, unit_tris = sphere_surface()
    poly = np.flatnonzero(vcount > 0)
    poly = poly[np.argsort(vstart[poly], kind="stable")]
    tri_owner = (poly[np.searchsorted(vstart[poly], triangles[:, 0], side="right") - 1]
                 if len(triangles) and len(poly) else np.zeros(len(triangles), np.int64))
    if len(triangles):
        lo, hi = vstart[tri_owner], vstart[tri_owner] + vcount[tri_owner]
        if not len(poly) or ((triangles < lo[:, None]) | (triangles >= hi[:, None])).any():
            raise ValueError("triangles: a triangle's vertices are not all in one "
                             "polyhedron's rows of vertices")
    by_owner = np.argsort(tri_owner, kind="stable")
    first = np.searchsorted(tri_owner[by_owner], np.arange(len(vcount) + 1))
    parts, tris, towner = [], [], []
    row = 0
    for k, (s, c, r) in enumerate(zip(vstart, vcount, radius, strict=True)):
        if c > 0:
            parts.append(vertices[s:s + c])
            tris.append(triangles[by_owner[first[k]:first[k + 1]]] - s + row)
        else:
            parts.append(r * unit)
            tris.append(unit_tris + row)
        towner.append(np.full(len(tris[-1]), k, np.int64))
        row += len(parts[-1])
    wcount = np.array([len(p) for p in parts], dtype=np.int64)
    wstart = np.concatenate(([0], np.cumsum(wcount)[:-1])).astype(np.int64)
    template = np.concatenate(parts) if parts else np.zeros((0, 3))
    world_tris = np.concatenate(tris).astype(np.int64) if tris else np.zeros((0, 3), np.int64)
    owner_of_tri = np.concatenate(towner) if towner else np.zeros(0, np.int64)
    return (template, np.repeat(np.arange(len(parts)), wcount), wstart, wcount, world_tris,
            owner_of_tri)


def quat_matrices(q) -> np.ndarray:
    """The rotation matrices ``(n, 3, 3)`` of the unit quaternions ``q (n, 4)`` (w, x, y,
    z)."""
    w, x, y, z = (np.asarray(q, dtype=np.float64)[:, k] for k in range(4))
    return np.stack((np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z),
                               2 * (x * z + w * y)), axis=-1),
                     np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z),
                               2 * (y * z - w * x)), axis=-1),
                     np.stack((2 * (x * z - w * y), 2 * (y * z + w * x),
                               1 - 2 * (x * x + y * y)), axis=-1)), axis=1)


def world_vertices3(template, owner, positions, quaternions):
    """World coordinates (M, 3) (d) of ``template`` turned by ``quaternions[owner]`` and
    moved to ``positions[owner]``."""
    rot = quat_matrices(quaternions)
    return positions[owner] + np.einsum("mij,mj->mi", rot[owner], template)


def world_vertices(template, owner, positions, angles):
    """World coordinates (M, 2) (d) of ``template`` rotated by ``angles[owner]``
    (rad, counter-clockwise) and moved to ``positions[owner]`` (d)."""
    c, s = np.cos(angles)[owner], np.sin(angles)[owner]
    x, y = template[:, 0], template[:, 1]
    return positions[owner] + np.column_stack((c * x - s * y, s * x + c * y))


def _series(group, name, shape=(), dtype=np.float64, fill=0):
    """Resizable dataset of shape (0, *shape), chunked by whole rows (about 64 KiB a chunk)."""
    row = tuple(max(1, s) for s in shape)
    rows = max(1, 65536 // (np.dtype(dtype).itemsize * int(np.prod(row))))
    return group.create_dataset(name, shape=(0, *shape), maxshape=(None,) * (1 + len(shape)),
                                dtype=dtype, chunks=(rows, *row), fillvalue=fill)


def _element(parent, name, step, time, shape, dtype=np.float64, unit=None):
    """H5MD time-dependent element sharing the ``step`` and ``time`` datasets given."""
    g = parent.create_group(name)
    g["step"], g["time"] = step, time
    value = _series(g, "value", shape, dtype)
    if unit:
        value.attrs["unit"] = np.bytes_(unit)
    return g


def _append(ds, rows):
    rows = np.asarray(rows, dtype=ds.dtype)
    k = ds.shape[0]
    ds.resize(k + len(rows), axis=0)
    if rows.size:
        ds[k:] = rows


def _rows_upto(step, last):
    """Number of leading rows of ``step`` that are complete, increasing and <= ``last``."""
    s = np.asarray(step)
    bad = (s < 0) | (s > last)
    bad[1:] |= s[1:] <= s[:-1]
    return int(np.argmax(bad)) if bad.any() else len(s)


def _lookup3(data: bytes) -> int:
    """Jenkins' lookup3 ``hashlittle`` (initval 0), the checksum of HDF5 metadata."""
    mask = 0xFFFFFFFF

    def rot(x, k):
        return ((x << k) | (x >> (32 - k))) & mask

    a = b = c = (0xDEADBEEF + len(data)) & mask
    if not data:
        return c
    words = np.frombuffer(data + bytes(-len(data) % 12), dtype="<u4").tolist()
    for i in range(0, len(words), 3):
        a, b, c = (a + words[i]) & mask, (b + words[i + 1]) & mask, (c + words[i + 2]) & mask
        if i + 3 == len(words):
            break
        a = ((a - c) & mask) ^ rot(c, 4)
        c = (c + b) & mask
        b = ((b - a) & mask) ^ rot(a, 6)
        a = (a + c) & mask
        c = ((c - b) & mask) ^ rot(b, 8)
        b = (b + a) & mask
        a = ((a - c) & mask) ^ rot(c, 16)
        c = (c + b) & mask
        b = ((b - a) & mask) ^ rot(a, 19)
        a = (a + c) & mask
        c = ((c - b) & mask) ^ rot(b, 4)
        b = (b + a) & mask
    c = ((c ^ b) - rot(b, 14)) & mask
    a = ((a ^ c) - rot(c, 11)) & mask
    b = ((b ^ a) - rot(a, 25)) & mask
    c = ((c ^ b) - rot(b, 16)) & mask
    a = ((a ^ c) - rot(c, 4)) & mask
    b = ((b ^ a) - rot(a, 14)) & mask
    c = ((c ^ b) - rot(b, 24)) & mask
    return c


def clear_swmr_flags(path) -> None:
    """Clear the superblock's "open for writing" flags left by a crashed writer.

    The same as ``h5clear -s``: HDF5 refuses to reopen such a file for writing
    (and, outside SWMR, for reading). Call it only when no process has the file
    open. Raises ``ValueError`` if the file has no version 2/3 superblock at
    offset 0 or its checksum does not match.
    """
    with open(path, "r+b") as fh:
        head = fh.read(12)
        if head[:8] != b"\x89HDF\r\n\x1a\n" or head[8] not in (2, 3):
            raise ValueError(f"{path}: no HDF5 version 2/3 superblock at offset 0")
        size = 12 + 4 * head[9]
        fh.seek(0)
        block = bytearray(fh.read(size + 4))
        if _lookup3(bytes(block[:size])) != int.from_bytes(block[size:], "little"):
            raise ValueError(f"{path}: superblock checksum mismatch")
        block[11] = 0
        block[size:] = _lookup3(bytes(block[:size])).to_bytes(4, "little")
        fh.seek(0)
        fh.write(block)


def _open_for_append(path):
    try:
        return h5py.File(path, "r+", libver=LIBVER)
    except OSError as err:
        if "h5clear" not in str(err):
            raise
    clear_swmr_flags(path)  # left by a writer that was killed
    return h5py.File(path, "r+", libver=LIBVER)


class RunWriter:
    """Writer of ``run.h5`` (layout in the module docstring); a context manager.

    Parameters
    ----------
    path : str or Path
        File to write.
    spec_yaml : str
        The resolved experiment spec, stored in ``/parameters/spec_yaml``.
    seed : int
        Random seed of the run.
    version : str
        cdem version (``/h5md/creator`` and ``/parameters``).
    config_hash : str
        Hash of the resolved configuration; a resume must give the same.
    vertices : (m, 2) float
        Body-frame polygon vertices (d) of all grains, concatenated.
    vstart, vcount : (n,) int
        First row and vertex count of grain k in ``vertices`` (count 0: disc).
    radius : (n,) float
        Disc radius (d); discs are drawn as 16-gons in ``vertices_world``.
    bond_ij : (nb, 2) int
        Grains of each cohesive interaction.
    box : (2, 2) float
        Initial sample box ``[[x_min, y_min], [x_max, y_max]]`` (d).
    observables : list of str
        Names of the scalar observables given to :meth:`write_observables`.
    units : dict, optional
        The ``unit`` attribute of each observable's value ("1", dimensionless, for a
        name it does not hold).
    triangles : (F, 3) int, optional
        3D: the polyhedra's surfaces as triangles (rows of ``vertices``, counter-clockwise
        seen from outside); given, the file is 3D (``vertices (m, 3)``, spheres of
        ``radius`` where ``vcount`` is 0). None: 2D.
    resume_step : int, optional
        None: create the file (overwriting). An int S: reopen the file, drop
        every record with step > S (and a ``/xdmf`` group, now stale), append.

    Snapshots and breakages are flushed as they are written; the observables' rows
    are held and written, one resize a dataset, every :data:`OBSERVABLE_BATCH` rows
    and at every :meth:`flush` (a snapshot, a checkpoint, :meth:`close`): one row a
    time cost 8 ms on the benchmark (16 datasets resized, the file flushed), 8 % of its
    run. The file is in SWMR mode from the end of ``__init__`` on: a reader may open it
    with ``h5py.File(path, "r", libver="latest", swmr=True)``.
    """

    def __init__(self, path, *, spec_yaml: str, seed: int, version: str, config_hash: str,
                 vertices, vstart, vcount, radius, bond_ij, box, observables,
                 units: dict | None = None, resume_step: int | None = None, triangles=None):
        self.path = Path(path)
        self.dim = 2 if triangles is None else 3
        self._contact_columns = contact_columns(self.dim)
        self._brk_columns = breakage_columns(self.dim)
        vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, self.dim)
        vstart, vcount = (np.asarray(a, dtype=np.int64).ravel() for a in (vstart, vcount))
        radius = np.asarray(radius, dtype=np.float64).ravel()
        bond_ij = np.asarray(bond_ij, dtype=np.int64).reshape(-1, 2)
        self.n, self.nb = len(vcount), len(bond_ij)
        self.observables = [str(name) for name in observables]
        self.units = dict(units or {})
        if len(vstart) != self.n or len(radius) != self.n:
            raise ValueError("vstart, vcount and radius must have one entry per grain")
        if np.any(vcount < 0) or np.any((vcount > 0) & (vstart + vcount > len(vertices))):
            raise ValueError("vstart, vcount name rows outside vertices")
        if any("/" in name or not name for name in self.observables):
            raise ValueError(f"observable names must be non-empty without '/': {observables}")
        if self.dim == 2:
            self._template, self._owner, wstart, wcount = world_layout(vertices, vstart,
                                                                       vcount, radius)
            surface = None
        else:
            triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
            if len(triangles) and (triangles.min() < 0 or triangles.max() >= len(vertices)):
                raise ValueError("triangles name rows outside vertices")
            (self._template, self._owner, wstart, wcount, world_tris,
             tri_owner) = world_layout3(vertices, vstart, vcount, radius, triangles)
            surface = (triangles, world_tris, tri_owner)
            self._world_tris = world_tris
        if resume_step is None:
            self._f = h5py.File(self.path, "w", libver=LIBVER)
        else:
            self._f = _open_for_append(self.path)
        try:
            if resume_step is None:
                self._create(spec_yaml, seed, version, config_hash, vertices, vstart, vcount,
                             radius, bond_ij, box, wstart, wcount, surface)
            else:
                self._check_same(config_hash)
                self._truncate(int(resume_step))
            self._bind()
        except BaseException:
            self._f.close()
            raise

    def _bind(self):
        """Keep the datasets written to, then switch to SWMR mode."""
        f = self._f
        g = f[GRAINS]
        self._snap = {name: g[name]["value"] for name in SNAPSHOT_ELEMENTS}
        self._snap["bond_alive"] = f["connectivity/bond_alive/value"]
        self._snap_step, self._snap_time = g["position/step"], g["position/time"]
        self._obs = {name: f["observables"][name]["value"] for name in self.observables}
        if self.observables:
            first = f["observables"][self.observables[0]]
            self._obs_step, self._obs_time = first["step"], first["time"]
        self._offset, self._rows = f["contacts/offset"], f["contacts/rows"]
        self._brk = {name: f["breakages"][name] for name in self._brk_columns}
        self._broken = set(self._brk["interaction"][:].tolist())
        self._last_snap = int(self._snap_step[-1]) if len(self._snap_step) else None
        self._last_obs = (int(self._obs_step[-1])
                          if self.observables and len(self._obs_step) else None)
        self._pending = []  # observables' rows not yet written (write_observables)
        f.swmr_mode = True
        f.flush()

    # -- file creation and resume ------------------------------------------------------

    def _create(self, spec_yaml, seed, version, config_hash, vertices, vstart, vcount, radius,
                bond_ij, box, wstart, wcount, surface):
        f = self._f
        h5md = f.create_group("h5md")
        h5md.attrs["version"] = np.array([1, 1], dtype=np.int32)
        h5md.create_group("author").attrs["name"] = np.bytes_("cdem")
        creator = h5md.create_group("creator")
        creator.attrs["name"], creator.attrs["version"] = np.bytes_("cdem"), np.bytes_(version)

        g = f.create_group(GRAINS)
        # Shared step and time, created under temporary names then linked into each element.
        step = _series(g, "_step", (), np.int64, fill=-1)
        time = _series(g, "_time", (), np.float64)
        time.attrs["unit"] = np.bytes_("t0")
        box_g = g.create_group("box")
        d = self.dim
        box_g.attrs["dimension"] = np.int32(d)
        box_g.attrs["boundary"] = np.array([b"none"] * d, dtype="S4")
        turn = ((self.n,), "rad") if d == 2 else ((self.n, 4), "1")   # angle, quaternion
        shapes = {"box/edges": ((d,), "d"), "box/offset": ((d,), "d"),
                  "position": ((self.n, d), "d"), "orientation": turn,
                  "velocity": ((self.n, d), "d/t0"),
                  "omega": ((self.n,) if d == 2 else (self.n, 3), "rad/t0"),
                  "vertices_world": ((len(self._owner), d), "d")}
        for name in SNAPSHOT_ELEMENTS:
            shape, unit = shapes[name]
            _element(g, name, step, time, shape, unit=unit)
        del g["_step"], g["_time"]
        for name, data in (("id", np.arange(self.n)), ("radius", radius),
                           ("vertex_start", vstart), ("vertex_count", vcount),
                           ("vertices", vertices), ("world_vertex_start", wstart),
                           ("world_vertex_count", wcount)):
            g.create_dataset(name, data=data)
        for name in ("radius", "vertices"):
            g[name].attrs["unit"] = np.bytes_("d")
        if surface is not None:   # 3D: the grains' surfaces as triangles
            for name, data in zip(("triangles", "world_triangles", "world_triangle_owner"),
                                  surface, strict=True):
                g.create_dataset(name, data=data)

        obs = f.create_group("observables")
        ostep = _series(obs, "_step", (), np.int64, fill=-1)
        otime = _series(obs, "_time", (), np.float64)
        otime.attrs["unit"] = np.bytes_("t0")
        for name in self.observables:
            _element(obs, name, ostep, otime, (), unit=self.units.get(name, "1"))
        del obs["_step"], obs["_time"]

        con = f.create_group("connectivity")
        bonds = con.create_dataset("bonds", data=bond_ij)
        bonds.attrs["particles_group"] = g.ref
        alive = _element(con, "bond_alive", step, time, (self.nb,), np.uint8)
        alive.attrs["particles_group"] = g.ref

        c = f.create_group("contacts")
        c["step"], c["time"] = step, time
        offset = _series(c, "offset", (), np.int64)
        offset.resize((1,))
        rows = _series(c, "rows", (len(self._contact_columns),), np.float64)
        rows.attrs["columns"] = np.array([s.encode() for s in self._contact_columns])
        c.attrs["description"] = "rows offset[t]:offset[t+1] are the contacts of snapshot t"

        b = f.create_group("breakages")
        for name, dtype in self._brk_columns.items():
            _series(b, name, (), dtype, fill=-1 if name == "step" else 0)
        b.attrs["mode_codes"] = "0: tension, 1: shear"

        p = f.create_group("parameters")
        p.create_dataset("spec_yaml", data=spec_yaml, dtype=h5py.string_dtype())
        p.create_dataset("initial_box", data=np.asarray(box, dtype=np.float64).reshape(2, d))
        p.attrs.update(seed=int(seed), cdem_version=str(version), config_hash=str(config_hash),
                       schema_version=SCHEMA_VERSION)

    def _check_same(self, config_hash):
        f, problems = self._f, []
        old = f["parameters"].attrs["config_hash"]
        if old != config_hash:
            problems.append(f"config_hash {old!r} != {config_hash!r}")
        g = f[GRAINS]
        dim = int(np.ravel(g["box"].attrs.get("dimension", 2))[0])
        if dim != self.dim:
            problems.append(f"a {dim}D file, and the writer is {self.dim}D")
        elif dim == 3 and not np.array_equal(g["world_triangles"][()], self._world_tris):
            problems.append("the grains' surfaces differ")
        if (g["position/value"].shape[1] != self.n
                or g["vertices_world/value"].shape[1] != len(self._owner)):
            problems.append("the grains differ")
        if f["connectivity/bonds"].shape[0] != self.nb:
            problems.append("the bonds differ")
        if sorted(f["observables"]) != sorted(self.observables):
            problems.append(f"observables {sorted(f['observables'])} != {self.observables}")
        if problems:
            raise ValueError(f"cannot resume {self.path}: " + "; ".join(problems))

    def _truncate(self, last):
        """Drop every record with step > ``last`` (and incomplete trailing rows)."""
        f = self._f
        if "xdmf" in f:
            del f["xdmf"]
        elements = [g for _, g in _groups(f) if "value" in g and "step" in g]
        keep = [_rows_upto(g["step"][:], last) for g in elements]
        for g, k in zip(elements, keep, strict=True):
            g["value"].resize(k, axis=0)
        for g, k in zip(elements, keep, strict=True):
            g["time"].resize(k, axis=0)
            g["step"].resize(k, axis=0)
        t = len(f[GRAINS]["position/step"])
        offset = f["contacts/offset"]
        f["contacts/rows"].resize(int(offset[t]), axis=0)
        offset.resize(t + 1, axis=0)
        b = f["breakages"]
        s = b["step"][:]
        rows = np.flatnonzero((s >= 0) & (s <= last))
        for name in self._brk_columns:
            data = b[name][:][rows]
            b[name].resize(len(rows), axis=0)
            if len(rows):
                b[name][:] = data

    # -- writing ----------------------------------------------------------------------

    def _array(self, a, shape, name, dtype=np.float64):
        a = np.asarray(a, dtype=dtype)
        if a.shape != shape:
            raise ValueError(f"{name} has shape {a.shape}, expected {shape}")
        return a

    @staticmethod
    def _next_step(step, last, what):
        step = int(step)
        if last is not None and step <= last:
            raise ValueError(f"{what} step {step} is not after the last one written ({last})")
        return step

    def write_observables(self, step: int, time: float, values: dict[str, float]) -> None:
        """Append one row to every observable.

        Parameters
        ----------
        step : int
            Step number, greater than the last row's.
        time : float
            Time (t0).
        values : dict
            One float per name of ``observables``, no other key.
        """
        if set(values) != set(self.observables):
            raise ValueError(f"observables {sorted(values)} != {sorted(self.observables)}")
        step = self._next_step(step, self._last_obs, "observable")
        if not self.observables:
            return
        self._pending.append((step, float(time), [float(values[n]) for n in self.observables]))
        self._last_obs = step
        if len(self._pending) >= OBSERVABLE_BATCH:
            self.flush()

    def _write_pending(self):
        """The observables' rows held since the last flush, one resize a dataset."""
        if not self._pending:
            return
        steps, times, rows = zip(*self._pending, strict=True)
        table = np.array(rows, dtype=np.float64)
        for k, name in enumerate(self.observables):
            _append(self._obs[name], table[:, k])
        _append(self._obs_time, times)
        _append(self._obs_step, steps)
        self._pending = []

    def write_snapshot(self, step: int, time: float, positions, angles, velocities, omegas,
                       bond_alive, box, contacts) -> None:
        """Append one snapshot.

        Parameters
        ----------
        step : int
            Step number, greater than the last snapshot's.
        time : float
            Time (t0).
        positions : (n, 2) float
            Grain centroids (d).
        angles : (n,) float
            Grain rotations (rad, counter-clockwise).
        velocities : (n, 2) float
            Centroid velocities (d/t0).
        omegas : (n,) float
            Angular velocities (rad/t0).
        bond_alive : (nb,) bool
            Whether each cohesive interaction is still intact.
        box : (2, 2) float
            Current box ``[[x_min, y_min], [x_max, y_max]]`` (d).
        contacts : (k, 8) float
            Contact rows ``body_i, body_j, x, y, nx, ny, fn, ft`` (d, unit normal from
            i to j, force units), any k.

        In 3D (the writer made with ``triangles``): ``positions``, ``velocities`` ``(n,
        3)``, ``angles`` the principal axes' quaternions ``(n, 4)``, ``omegas`` ``(n,
        3)``, ``box (2, 3)``, ``contacts (k, 10)`` (:data:`CONTACT_COLUMNS_3D`).
        """
        step = self._next_step(step, self._last_snap, "snapshot")
        n, d = self.n, self.dim
        ncol = len(self._contact_columns)
        pos = self._array(positions, (n, d), "positions")
        ang = self._array(angles, (n,) if d == 2 else (n, 4), "angles")
        box = self._array(box, (2, d), "box")
        contacts = np.asarray(contacts, dtype=np.float64)
        if contacts.size == 0:
            contacts = contacts.reshape(0, ncol)
        if contacts.ndim != 2 or contacts.shape[1] != ncol:
            raise ValueError(f"contacts has shape {contacts.shape}, expected (k, {ncol})")
        draw = world_vertices if d == 2 else world_vertices3
        values = {"box/edges": box[1] - box[0], "box/offset": box[0], "position": pos,
                  "orientation": ang, "velocity": self._array(velocities, (n, d), "velocities"),
                  "omega": self._array(omegas, (n,) if d == 2 else (n, 3), "omegas"),
                  "vertices_world": draw(self._template, self._owner, pos, ang),
                  "bond_alive": self._array(bond_alive, (self.nb,), "bond_alive", bool)}
        # Everything checked: contacts, values, then time and step (the row is complete).
        _append(self._rows, contacts)
        _append(self._offset, [self._rows.shape[0]])
        for name, v in values.items():
            _append(self._snap[name], v[None])
        _append(self._snap_time, [float(time)])
        _append(self._snap_step, [step])
        self._last_snap = step
        self.flush()

    def write_breakages(self, events) -> None:
        """Append breakage events.

        Parameters
        ----------
        events : pandas.DataFrame, structured array or dict of arrays
            Columns ``step`` (int), ``time`` (t0), ``interaction`` (int),
            ``body_i``, ``body_j`` (int), ``x``, ``y`` (d) and ``mode`` (0 or
            ``"tension"``, 1 or ``"shear"``). An interaction breaks once: rows
            of an interaction already recorded are skipped, so the whole
            breakage log so far (``Scene.breakages()``) may be passed each time.
        """
        cols = {name: np.asarray(events[name]).ravel() for name in self._brk_columns}
        mode = cols["mode"]
        if mode.dtype.kind in "OUS":
            try:
                cols["mode"] = np.array([MODE_CODES[m.decode() if isinstance(m, bytes) else m]
                                         for m in mode], dtype=np.int8)
            except KeyError as err:
                raise ValueError(f"unknown breakage mode {err}; known: {MODE_CODES}") from None
        if len({len(c) for c in cols.values()}) > 1 or not np.isin(cols["mode"], (0, 1)).all():
            raise ValueError("breakage columns of different lengths, or a mode not 0 or 1")
        inter = cols["interaction"].astype(np.int64)
        _, first = np.unique(inter, return_index=True)
        new = np.array(sorted(i for i in first if int(inter[i]) not in self._broken), dtype=int)
        if len(new) == 0:
            return
        for name in [*(c for c in self._brk_columns if c != "step"), "step"]:  # step last
            _append(self._brk[name], cols[name][new])
        self._broken.update(inter[new].tolist())
        self.flush()

    @property
    def last_snapshot_step(self) -> int | None:
        """The step of the last snapshot in the file (None: none yet)."""
        return self._last_snap

    def flush(self) -> None:
        """Write the held observables' rows and flush everything to the file."""
        self._write_pending()
        self._f.flush()

    def close(self) -> None:
        """Flush and close the file (idempotent)."""
        if self._f.id.valid:
            self.flush()
            self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _groups(root):
    """(path, group) of ``root`` and of every group below it."""
    found = [(root.name, root)]
    root.visititems(lambda _, o: found.append((o.name, o)) if isinstance(o, h5py.Group) else None)
    return found


def _check_element(g, where, problems):
    missing = [k for k in ("step", "time", "value") if k not in g]
    if missing:
        problems.append(f"{where}: time-dependent element without {', '.join(missing)}")
        return
    step, time, value = g["step"], g["time"], g["value"]
    if step.ndim != 1 or step.dtype.kind not in "iu":
        problems.append(f"{where}/step: not a 1-d integer dataset")
        return
    if time.shape != step.shape or time.dtype.kind != "f":
        problems.append(f"{where}/time: not a float dataset of the shape of step {step.shape}")
    if value.ndim < 1 or value.shape[0] != step.shape[0]:
        problems.append(f"{where}/value: {value.shape[:1]} rows, step has {step.shape[0]}")
    s = step[:]
    if np.any(s[1:] <= s[:-1]):
        problems.append(f"{where}/step: not increasing")


def _check_cdem(f, problems):
    """The cdem extensions: /parameters, /contacts, /breakages."""
    p = f.get("parameters")
    if not isinstance(p, h5py.Group) or "spec_yaml" not in p:
        problems.append("/parameters/spec_yaml: missing")
    else:
        for key in ("seed", "cdem_version", "config_hash", "schema_version"):
            if key not in p.attrs:
                problems.append(f"/parameters: attribute {key} missing")
    dim = int(np.ravel(f[GRAINS]["box"].attrs.get("dimension", 2))[0]) if (
        GRAINS in f and "box" in f[GRAINS]) else 2
    ncol, brk_columns = len(contact_columns(dim)), breakage_columns(dim)
    c = f.get("contacts")
    if not isinstance(c, h5py.Group) or any(k not in c for k in ("step", "offset", "rows")):
        problems.append("/contacts: step, offset or rows missing")
    else:
        off = c["offset"][:]
        if len(off) != len(c["step"]) + 1 or off[0] != 0 or np.any(np.diff(off) < 0):
            problems.append("/contacts/offset: not an increasing (T + 1,) array from 0")
        elif c["rows"].shape != (off[-1], ncol):
            problems.append(f"/contacts/rows: shape {c['rows'].shape}, "
                            f"expected ({off[-1]}, {ncol})")
    b = f.get("breakages")
    if not isinstance(b, h5py.Group) or any(k not in b for k in brk_columns):
        problems.append(f"/breakages: a column of {list(brk_columns)} missing")
    elif len({b[k].shape for k in brk_columns}) != 1:
        problems.append("/breakages: columns of different lengths")


def check_h5md(path) -> list[str]:
    """Problems of the H5MD 1.1 structure of ``path`` and of the cdem extensions.

    Checks ``/h5md`` (version [1, 1], author and creator names), every
    ``/particles/*/box`` (dimension, boundary, edges), that every group under
    ``/particles``, ``/observables`` and ``/connectivity`` holding ``step``,
    ``time`` or ``value`` holds the three with matching lengths and increasing
    steps, then ``/parameters``, ``/contacts`` and ``/breakages``. Returns []
    when the file is valid. A file being written (or left by a crash) is read
    in SWMR mode.
    """
    try:
        f = h5py.File(path, "r")
    except OSError:
        try:
            f = h5py.File(path, "r", libver="latest", swmr=True)
        except OSError as err:
            return [f"{path}: cannot be opened: {err}"]
    problems: list[str] = []
    with f:
        h5md = f.get("h5md")
        if not isinstance(h5md, h5py.Group):
            problems.append("/h5md: missing")
        else:
            if list(np.ravel(h5md.attrs.get("version", []))) != [1, 1]:
                problems.append("/h5md: attribute version is not [1, 1]")
            for sub, keys in (("author", ("name",)), ("creator", ("name", "version"))):
                for key in keys:
                    if sub not in h5md or key not in h5md[sub].attrs:
                        problems.append(f"/h5md/{sub}: attribute {key} missing")
        particles = f.get("particles")
        if not isinstance(particles, h5py.Group) or not len(particles):
            problems.append("/particles: missing or empty")
            particles = {}
        for name, group in particles.items():
            box = group.get("box")
            if not isinstance(box, h5py.Group):
                problems.append(f"/particles/{name}/box: missing")
                continue
            dim = box.attrs.get("dimension")
            if dim is None or len(np.ravel(box.attrs.get("boundary", []))) != dim:
                problems.append(f"/particles/{name}/box: dimension or boundary attribute wrong")
            if "edges" not in box:
                problems.append(f"/particles/{name}/box/edges: missing")
        for top in ("particles", "observables", "connectivity"):
            if not isinstance(f.get(top), h5py.Group):
                problems.append(f"/{top}: missing")
                continue
            for where, g in _groups(f[top]):
                if any(k in g for k in ("step", "time", "value")):
                    _check_element(g, where, problems)
        _check_cdem(f, problems)
    return problems
