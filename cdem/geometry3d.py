"""Shapes in 3D: convex polyhedra from their vertices (the convex hull, its faces and
edges, exact mass properties, principal axes), quaternion conversions, and the vertex
helpers (cube, box, tetrahedron, regular solids, random convex polyhedra).

A polyhedron is the convex hull of the vertices given (``scipy.spatial.ConvexHull``);
coplanar hull triangles are merged into one face, so a cube has six square faces. Mass
properties are exact for the hull: the volume, centroid and second moments are sums over
the tetrahedra joining an interior point to each hull triangle (the second moment of a
tetrahedron with a vertex at the origin and the others ``a, b, c`` is
``V / 20 (a a^T + b b^T + c c^T + s s^T)``, ``s = a + b + c``; Tonon, J. Math. Stat. 1,
2004). The body frame is the principal frame: the vertices are stored about the centroid
in the eigenvectors of the inertia tensor, so the body-frame inertia is diagonal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Relative tolerances: a degenerate hull (volume), coplanar hull triangles (normals and
# offsets), an isotropic inertia tensor (whose principal frame is then the given one).
GEOMETRY_RTOL = 1e-12
COPLANAR_RTOL = 1e-9
ISOTROPIC_RTOL = 1e-10


@dataclass
class Polyhedron:
    """A convex polyhedron in its principal frame.

    ``vertices (k, 3)`` about the centroid in the principal axes; ``faces`` a list of
    vertex-index arrays, counter-clockwise seen from outside; ``normals (f, 3)`` outward;
    ``edges (e, 2)`` vertex indices and ``edge_faces (e, 2)`` the faces along each;
    ``volume``, ``centroid (3,)`` (in the frame the vertices were given in),
    ``inertia (3,)`` the principal second moments per unit density, ``rotation (3, 3)``
    the principal axes in the given frame (columns; ``given = centroid + rotation @
    body``), ``radius`` the bounding radius about the centroid.
    """

    vertices: np.ndarray
    faces: list
    normals: np.ndarray
    edges: np.ndarray
    edge_faces: np.ndarray
    volume: float
    centroid: np.ndarray
    inertia: np.ndarray
    rotation: np.ndarray
    radius: float


def polyhedron_properties(vertices) -> Polyhedron:
    """The convex hull of ``vertices (k >= 4, 3)`` with its exact mass properties.

    Raises ``ValueError`` naming ``vertices`` for fewer than 4 points, non-finite values or
    a degenerate (flat or collinear) hull. Interior points are dropped.
    """
    from scipy.spatial import ConvexHull, QhullError

    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 4:
        raise ValueError(f"vertices: expected an array of shape (k >= 4, 3) (got shape {v.shape})")
    if not np.all(np.isfinite(v)):
        raise ValueError("vertices: must be finite (got NaN or infinity)")
    size = float(np.ptp(v, axis=0).max())
    if size == 0.0:
        raise ValueError("vertices: degenerate polyhedron (all vertices equal)")
    try:
        hull = ConvexHull(v)
    except QhullError:
        raise ValueError("vertices: degenerate polyhedron (coplanar or collinear vertices)"
                         ) from None
    if hull.volume <= GEOMETRY_RTOL * size ** 3:
        raise ValueError(f"vertices: degenerate polyhedron (volume {hull.volume:g})")
    keep = np.sort(hull.vertices)
    index = -np.ones(len(v), np.int64)
    index[keep] = np.arange(len(keep))
    pts = v[keep]
    tris = index[hull.simplices]
    eqs = hull.equations  # outward unit normal and offset: n . x + d = 0
    # Orient every triangle counter-clockwise seen from outside.
    a, b, c = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), eqs[:, :3]) < 0.0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    # Mass properties by tetrahedra from an interior point.
    o = pts.mean(axis=0)
    a, b, c = pts[tris[:, 0]] - o, pts[tris[:, 1]] - o, pts[tris[:, 2]] - o
    vol_t = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    volume = float(vol_t.sum())
    centroid = o + (vol_t[:, None] * (a + b + c)).sum(axis=0) / (4.0 * volume)
    s = a + b + c
    second = np.einsum("t,ti,tj->ij", vol_t / 20.0, a, a)
    second += np.einsum("t,ti,tj->ij", vol_t / 20.0, b, b)
    second += np.einsum("t,ti,tj->ij", vol_t / 20.0, c, c)
    second += np.einsum("t,ti,tj->ij", vol_t / 20.0, s, s)
    dc = centroid - o
    second -= volume * np.outer(dc, dc)
    tensor = np.trace(second) * np.eye(3) - second
    tensor = 0.5 * (tensor + tensor.T)
    moments, axes = np.linalg.eigh(tensor)
    if moments[-1] - moments[0] <= ISOTROPIC_RTOL * moments[-1]:
        moments = np.full(3, moments.mean())
        axes = np.eye(3)  # isotropic: the given frame is principal
    elif np.linalg.det(axes) < 0.0:
        axes[:, 2] = -axes[:, 2]
    body = (pts - centroid) @ axes
    faces, normals = _merge_faces(body, tris, eqs[:, :3] @ axes, size)
    edges, edge_faces = _edges(faces)
    return Polyhedron(vertices=body, faces=faces, normals=normals, edges=edges,
                      edge_faces=edge_faces, volume=volume, centroid=centroid,
                      inertia=moments, rotation=axes,
                      radius=float(np.sqrt((body * body).sum(axis=1)).max()))


def _merge_faces(pts, tris, tri_normals, size):
    """Hull triangles merged into planar faces (counter-clockwise from outside)."""
    offsets = np.einsum("ij,ij->i", tri_normals, pts[tris[:, 0]])
    group = -np.ones(len(tris), np.int64)
    faces, normals = [], []
    for t in range(len(tris)):
        if group[t] >= 0:
            continue
        same = ((np.abs(tri_normals @ tri_normals[t] - 1.0) <= COPLANAR_RTOL)
                & (np.abs(offsets - offsets[t]) <= COPLANAR_RTOL * size) & (group < 0))
        group[same] = len(faces)
        members = np.unique(tris[same])
        n = tri_normals[same].mean(axis=0)
        n /= np.linalg.norm(n)
        centre = pts[members].mean(axis=0)
        u = pts[members[0]] - centre
        u -= (u @ n) * n
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        rel = pts[members] - centre
        order = np.argsort(np.arctan2(rel @ w, rel @ u))
        faces.append(members[order].astype(np.int64))
        normals.append(n)
    return faces, np.array(normals)


def _edges(faces):
    """Every edge once (vertex indices, the lower first) and the two faces along it."""
    owner = {}
    for f, face in enumerate(faces):
        for k in range(len(face)):
            a, b = int(face[k]), int(face[(k + 1) % len(face)])
            owner.setdefault((min(a, b), max(a, b)), []).append(f)
    keys = sorted(owner)
    edges = np.array(keys, dtype=np.int64).reshape(-1, 2)
    edge_faces = np.array([owner[k] for k in keys], dtype=np.int64).reshape(-1, 2)
    return edges, edge_faces


def sphere_properties(radius: float) -> tuple[float, float]:
    """(volume, principal second moment per unit density) of a sphere: ``4/3 pi r^3`` and
    ``2/5 V r^2``."""
    volume = 4.0 / 3.0 * np.pi * radius ** 3
    return volume, 0.4 * volume * radius ** 2


# ------------------------------------------------------------------ quaternions


def quat_to_matrix(q) -> np.ndarray:
    """The rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q, dtype=float)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def matrix_to_quat(m) -> np.ndarray:
    """The unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    m = np.asarray(m, dtype=float)
    tr = np.trace(m)
    k = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0.0 else q


def quat_multiply(a, b) -> np.ndarray:
    """The Hamilton product ``a b`` (rotation ``b`` first, then ``a``)."""
    aw, ax, ay, az = np.asarray(a, dtype=float)
    bw, bx, by, bz = np.asarray(b, dtype=float)
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def quat_conjugate(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, dtype=float)
    return np.array([w, -x, -y, -z])


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    """The unit quaternion of the rotation by ``angle`` about ``axis``."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate(([np.cos(0.5 * angle)], np.sin(0.5 * angle) * axis))


# ------------------------------------------------------------------ vertex helpers


def box3(wx: float, wy: float, wz: float) -> np.ndarray:
    """The 8 vertices of a ``wx x wy x wz`` box about the origin."""
    return 0.5 * np.array([[sx * wx, sy * wy, sz * wz] for sx in (-1, 1) for sy in (-1, 1)
                           for sz in (-1, 1)])


def cube(side: float = 1.0) -> np.ndarray:
    return box3(side, side, side)


def tetrahedron(circumradius: float = 1.0) -> np.ndarray:
    """A regular tetrahedron about the origin, a face down (normal -z)."""
    top = np.array([0.0, 0.0, 1.0])
    ring = [np.array([np.sqrt(8.0 / 9.0) * np.cos(a), np.sqrt(8.0 / 9.0) * np.sin(a), -1.0 / 3.0])
            for a in (0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0)]
    return circumradius * np.array([top, *ring])


def octahedron(circumradius: float = 1.0) -> np.ndarray:
    e = np.eye(3)
    return circumradius * np.vstack((e, -e))


GOLDEN = 0.5 * (1.0 + 5.0 ** 0.5)


def icosahedron(circumradius: float = 1.0) -> np.ndarray:
    """The 12 vertices of a regular icosahedron about the origin: the cyclic permutations
    of (0, +-1, +-golden ratio), scaled to ``circumradius``."""
    v = [(0.0, a, b * GOLDEN) for a in (-1, 1) for b in (-1, 1)]
    v = np.array([p[k:] + p[:k] for p in v for k in range(3)], float)
    return circumradius * v / np.linalg.norm(v[0])


def dodecahedron(circumradius: float = 1.0) -> np.ndarray:
    """The 20 vertices of a regular dodecahedron about the origin: (+-1, +-1, +-1) and the
    cyclic permutations of (0, +-1/golden, +-golden), scaled to ``circumradius``."""
    v = [(a, b, c) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]
    ring = [(0.0, a / GOLDEN, b * GOLDEN) for a in (-1, 1) for b in (-1, 1)]
    v += [p[k:] + p[:k] for p in ring for k in range(3)]
    return circumradius * np.array(v, float) / 3.0 ** 0.5


def platonic(name: str, circumradius: float = 1.0) -> np.ndarray:
    """The vertices of the regular solid ``name`` (tetrahedron, cube, octahedron,
    dodecahedron, icosahedron) inscribed in the sphere of ``circumradius``."""
    if name == "cube":
        return cube(2.0 * circumradius / 3.0 ** 0.5)
    makers = {"tetrahedron": tetrahedron, "octahedron": octahedron,
              "dodecahedron": dodecahedron, "icosahedron": icosahedron}
    if name not in makers:
        raise ValueError(f"shape: {name!r} is not a regular solid (one of cube, "
                         f"{', '.join(makers)})")
    return makers[name](circumradius)


def random_rotation(rng) -> np.ndarray:
    """A rotation matrix uniform over the rotations (a normalised Gaussian quaternion)."""
    q = rng.normal(size=4)
    return quat_to_matrix(q / np.linalg.norm(q))


def random_convex(n_vertices: int, rng, radius: float = 0.5, squash: float = 0.3) -> np.ndarray:
    """``n_vertices`` random points on an ellipsoid of semi-axes ``radius (1 - squash u)``
    (``u`` uniform per axis): a convex polyhedron with every point a hull vertex."""
    d = rng.normal(size=(n_vertices, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return radius * d * (1.0 - squash * rng.random(3))


# clip_convex: a piece below this share of the hull's volume counts as none (a grain
# cut 1e-6 d below a face would be a flake of almost no mass).
MIN_CLIP_SHARE = 1e-3


def clip_convex(vertices, point, normal) -> np.ndarray | None:
    """The part of the convex hull of ``vertices (k, 3)`` on the side of the plane through
    ``point`` that ``normal`` points to: the hull's vertices there and its edges' crossings
    of the plane (the vertices of the clipped hull, in the given frame; duplicates within
    1e-12 merged). None when less than :data:`MIN_CLIP_SHARE` of its volume is left (or no
    solid: fewer than 4 points, or all of them on a plane)."""
    hull = polyhedron_properties(vertices)
    v = hull.vertices @ hull.rotation.T + hull.centroid
    n = np.asarray(normal, dtype=float)
    s = (v - np.asarray(point, dtype=float)) @ n
    a, b = hull.edges[:, 0], hull.edges[:, 1]
    cross = (s[a] > 0) != (s[b] > 0)
    t = s[a][cross] / (s[a][cross] - s[b][cross])
    pts = v[a][cross] + t[:, None] * (v[b][cross] - v[a][cross])
    out = np.concatenate((v[s >= 0], pts))
    out = out[np.unique(np.round(out / 1e-12).astype(np.int64), axis=0, return_index=True)[1]]
    if len(out) < 4:
        return None
    try:
        left = polyhedron_properties(out).volume
    except ValueError:   # flat: the plane through a face
        return None
    return out if left >= MIN_CLIP_SHARE * hull.volume else None
