"""Narrow phase in 3D: contact points between spheres, convex polyhedra and planes.

Every kernel writes up to ``MAX_PATCH`` points into the caller's scratch ``out[k, 0:5]``
(``x, y, z`` the point midway between the surfaces, ``gap`` the signed distance along
the normal, negative in overlap, and a feature id, stable while the same features touch,
for the warm start) and returns ``(count, nx, ny, nz, low)``: the unit normal from body
``i`` to body ``j`` and a lower bound ``low`` of the gap any point can have (the
separating-axis distance; with no point, the separation that exceeded the alert
distance).

Polyhedron pairs: the separating-axis test over the face normals of both bodies and the
cross products of edge pairs that form a face of the Minkowski difference (the Gauss-map
arc test, Gregorius, "The separating axis test between convex polyhedra", GDC 2013). A
face axis is the reference face: the most anti-parallel face of the other body (the
incident face) is clipped against the reference face's side planes (Sutherland-Hodgman),
the points within the alert distance kept and reduced to ``MAX_PATCH`` (the deepest, the
farthest from it, then those adding the most area: :func:`reduce_patch`). An edge axis
gives the one point between the two edges. Faces are preferred over edge axes, and the
previous step's reference feature is kept, unless another separates better by more than
``REFERENCE_HYSTERESIS`` times the smaller bounding radius (as in 2D), so resting faces
neither rock nor swap normals from step to step.
"""

import numpy as np
from numba import njit

from cdem.engine.detect.narrowphase import NO_REFERENCE, REFERENCE_HYSTERESIS
from cdem.engine.layout import MAX_PATCH

# Reference feature codes: side * REF_BASE + local face (side 0: body i, 1: body j), or
# EDGE_REF + edge_i * EDGE_BASE + edge_j for an edge pair.
REF_BASE = 1 << 20
EDGE_BASE = 1 << 12
EDGE_REF = 2 * REF_BASE
# Feature ids of clipped points: (reference code, two line labels) packed; a label is an
# incident face edge (< LABEL_CLIP) or LABEL_CLIP + a reference face side.
LABEL_BASE = 1 << 10
LABEL_CLIP = 1 << 9
# A clipped point this far outside a side plane (times the smaller bounding radius)
# still counts as inside: aligned faces keep their corners exactly.
CLIP_RTOL = 1e-9
# Edge pairs closer to parallel than this (sine of their angle) give no axis.
PARALLEL_SINE = 1e-6
# The clipping buffer: at most an incident face's vertices plus one per side plane.
MAX_CLIP = 128


@njit(cache=True)
def sphere_sphere(xi, yi, zi, ri, xj, yj, zj, rj, alert, out):
    dx = xj - xi
    dy = yj - yi
    dz = zj - zi
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    g = dist - ri - rj
    nx, ny, nz = 0.0, 0.0, 1.0
    if dist > 0.0:
        nx, ny, nz = dx / dist, dy / dist, dz / dist
    count = 0
    if g <= alert:
        s = ri + 0.5 * g
        out[0, 0] = xi + s * nx
        out[0, 1] = yi + s * ny
        out[0, 2] = zi + s * nz
        out[0, 3] = g
        out[0, 4] = 0.0
        count = 1
    return count, nx, ny, nz, g


@njit(cache=True)
def sphere_plane(cx, cy, cz, r, px, py, pz, nx, ny, nz, alert, out):
    """A sphere against the plane through ``p`` of outward normal ``n``; the normal
    returned is the plane's (from the plane to the sphere)."""
    g = nx * (cx - px) + ny * (cy - py) + nz * (cz - pz) - r
    count = 0
    if g <= alert:
        s = r + 0.5 * g
        out[0, 0] = cx - s * nx
        out[0, 1] = cy - s * ny
        out[0, 2] = cz - s * nz
        out[0, 3] = g
        out[0, 4] = 0.0
        count = 1
    return count, nx, ny, nz, g


@njit(cache=True, inline="always")
def _patch_area(out, a, b, c):
    """Twice the area of the triangle of points ``a, b, c`` of ``out``."""
    ux = out[b, 0] - out[a, 0]
    uy = out[b, 1] - out[a, 1]
    uz = out[b, 2] - out[a, 2]
    vx = out[c, 0] - out[a, 0]
    vy = out[c, 1] - out[a, 1]
    vz = out[c, 2] - out[a, 2]
    cx = uy * vz - uz * vy
    cy = uz * vx - ux * vz
    cz = ux * vy - uy * vx
    return np.sqrt(cx * cx + cy * cy + cz * cz)


@njit(cache=True, inline="always")
def _swap(out, a, b):
    for c in range(5):
        t = out[a, c]
        out[a, c] = out[b, c]
        out[b, c] = t


@njit(cache=True, inline="always")
def _in_contact_from(out, first, count):
    """Whether any of the points ``first .. count`` of ``out`` is in contact (gap <= 0)."""
    for k in range(first, count):
        if out[k, 3] <= 0.0:
            return True
    return False


@njit(cache=True)
def reduce_patch(out, count):
    """Keep ``MAX_PATCH`` of the ``count`` points of ``out`` in its first rows: the
    deepest (least gap), the farthest from it, the one making the largest triangle with
    those two, and the one adding the most area to that triangle (ties: the first);
    each of the last three among the points in contact (gap <= 0) while any is left
    (an edge resting on a plane keeps both its ends, not a far point of positive gap:
    with one end dropped the other sank 1e-5 d a step in a settling pile, 2026-12-24).
    Returns the count kept."""
    if count <= MAX_PATCH:
        return count
    best = 0
    for k in range(1, count):
        if out[k, 3] < out[best, 3]:
            best = k
    _swap(out, 0, best)
    touching = _in_contact_from(out, 1, count)
    best = 1
    far = -1.0
    for k in range(1, count):
        if touching and out[k, 3] > 0.0:
            continue
        d = ((out[k, 0] - out[0, 0]) ** 2 + (out[k, 1] - out[0, 1]) ** 2
             + (out[k, 2] - out[0, 2]) ** 2)
        if d > far:
            far = d
            best = k
    _swap(out, 1, best)
    touching = _in_contact_from(out, 2, count)
    best = 2
    area = -1.0
    for k in range(2, count):
        if touching and out[k, 3] > 0.0:
            continue
        a = _patch_area(out, 0, 1, k)
        if a > area:
            area = a
            best = k
    _swap(out, 2, best)
    # The fourth: the largest triangle it makes with an edge of the first three, on the
    # far side of that edge (signed by the triangle's own normal).
    ux = out[1, 0] - out[0, 0]
    uy = out[1, 1] - out[0, 1]
    uz = out[1, 2] - out[0, 2]
    vx = out[2, 0] - out[0, 0]
    vy = out[2, 1] - out[0, 1]
    vz = out[2, 2] - out[0, 2]
    tnx = uy * vz - uz * vy
    tny = uz * vx - ux * vz
    tnz = ux * vy - uy * vx
    touching = _in_contact_from(out, 3, count)
    best = 3
    gain = -np.inf
    for k in range(3, count):
        if touching and out[k, 3] > 0.0:
            continue
        top = -np.inf
        for e in range(3):
            a = e
            b = (e + 1) % 3
            ex = out[b, 0] - out[a, 0]
            ey = out[b, 1] - out[a, 1]
            ez = out[b, 2] - out[a, 2]
            wx = out[k, 0] - out[a, 0]
            wy = out[k, 1] - out[a, 1]
            wz = out[k, 2] - out[a, 2]
            # Negative of the signed area of (a, b, k) about the triangle's normal:
            # positive when k lies outside edge (a, b).
            s = -(tnx * (ey * wz - ez * wy) + tny * (ez * wx - ex * wz)
                  + tnz * (ex * wy - ey * wx))
            if s > top:
                top = s
        if top > gain:
            gain = top
            best = k
    _swap(out, 3, best)
    return MAX_PATCH


@njit(cache=True)
def polyhedron_plane(wverts, v0, vcount, px, py, pz, nx, ny, nz, alert, out, scratch):
    """The vertices of a polyhedron (rows ``v0 .. v0 + vcount``) within the alert
    distance of a plane (point ``p``, outward normal ``n``), reduced to ``MAX_PATCH``;
    feature id the vertex. The normal returned is the plane's."""
    count = 0
    low = np.inf
    for k in range(vcount):
        x = wverts[v0 + k, 0]
        y = wverts[v0 + k, 1]
        z = wverts[v0 + k, 2]
        g = nx * (x - px) + ny * (y - py) + nz * (z - pz)
        if g < low:
            low = g
        if g <= alert and count < scratch.shape[0]:
            scratch[count, 0] = x - 0.5 * g * nx
            scratch[count, 1] = y - 0.5 * g * ny
            scratch[count, 2] = z - 0.5 * g * nz
            scratch[count, 3] = g
            scratch[count, 4] = k
            count += 1
    count = reduce_patch(scratch, count)
    for k in range(count):
        for c in range(5):
            out[k, c] = scratch[k, c]
    return count, nx, ny, nz, low


@njit(cache=True, inline="always")
def _face_offset(wverts, face_vstart, face_verts, wfnormals, f):
    a = face_verts[face_vstart[f]]
    return (wfnormals[f, 0] * wverts[a, 0] + wfnormals[f, 1] * wverts[a, 1]
            + wfnormals[f, 2] * wverts[a, 2])


@njit(cache=True, inline="always")
def _segment_closest(ax, ay, az, bx, by, bz, cx, cy, cz):
    """The point of segment ``a b`` closest to ``c``."""
    ex = bx - ax
    ey = by - ay
    ez = bz - az
    ee = ex * ex + ey * ey + ez * ez
    u = 0.0
    if ee > 0.0:
        u = ((cx - ax) * ex + (cy - ay) * ey + (cz - az) * ez) / ee
        u = min(max(u, 0.0), 1.0)
    return ax + u * ex, ay + u * ey, az + u * ez


@njit(cache=True)
def sphere_polyhedron(wverts, wfnormals, face_vstart, face_vcount, face_verts, f0, fcount,
                      cx, cy, cz, r, alert, out):
    """A sphere (centre ``c``, radius ``r``) against a polyhedron (faces ``f0 .. f0 +
    fcount``): one point; the normal from the polyhedron to the sphere, from the closest
    boundary point to the centre (continuous across faces, edges and vertices), or the
    face of least penetration when the centre is inside."""
    best = -np.inf
    best_f = f0
    for f in range(f0, f0 + fcount):
        s = (wfnormals[f, 0] * cx + wfnormals[f, 1] * cy + wfnormals[f, 2] * cz
             - _face_offset(wverts, face_vstart, face_verts, wfnormals, f))
        if s > best:
            best = s
            best_f = f
    nx = wfnormals[best_f, 0]
    ny = wfnormals[best_f, 1]
    nz = wfnormals[best_f, 2]
    g = best - r
    if best > 0.0 and g <= alert:
        # Outside: the closest point of the boundary, over every face.
        dbest = np.inf
        qx = qy = qz = 0.0
        for f in range(f0, f0 + fcount):
            fnx = wfnormals[f, 0]
            fny = wfnormals[f, 1]
            fnz = wfnormals[f, 2]
            s = fnx * cx + fny * cy + fnz * cz - _face_offset(wverts, face_vstart,
                                                               face_verts, wfnormals, f)
            if s < 0.0:
                continue  # the centre is behind this face: its closest point is elsewhere
            m = face_vcount[f]
            base = face_vstart[f]
            inside = True
            for k in range(m):
                a = face_verts[base + k]
                b = face_verts[base + (k + 1) % m]
                ex = wverts[b, 0] - wverts[a, 0]
                ey = wverts[b, 1] - wverts[a, 1]
                ez = wverts[b, 2] - wverts[a, 2]
                # side normal e x n (outward in the face plane)
                sx = ey * fnz - ez * fny
                sy = ez * fnx - ex * fnz
                sz = ex * fny - ey * fnx
                if (sx * (cx - wverts[a, 0]) + sy * (cy - wverts[a, 1])
                        + sz * (cz - wverts[a, 2])) > 0.0:
                    inside = False
                    px, py, pz = _segment_closest(wverts[a, 0], wverts[a, 1], wverts[a, 2],
                                                  wverts[b, 0], wverts[b, 1], wverts[b, 2],
                                                  cx, cy, cz)
                    d2 = (cx - px) ** 2 + (cy - py) ** 2 + (cz - pz) ** 2
                    if d2 < dbest:
                        dbest = d2
                        qx, qy, qz = px, py, pz
            if inside and s * s < dbest:
                dbest = s * s
                qx = cx - s * fnx
                qy = cy - s * fny
                qz = cz - s * fnz
        dist = np.sqrt(dbest)
        g = dist - r
        if dist > 0.0:
            nx = (cx - qx) / dist
            ny = (cy - qy) / dist
            nz = (cz - qz) / dist
    count = 0
    if g <= alert:
        s = r + 0.5 * g
        out[0, 0] = cx - s * nx
        out[0, 1] = cy - s * ny
        out[0, 2] = cz - s * nz
        out[0, 3] = g
        out[0, 4] = 0.0
        count = 1
    return count, nx, ny, nz, g


@njit(cache=True, inline="always")
def _face_separation(wverts, wfnormals, face_vstart, face_verts, f, v0, vcount):
    """Least distance of the other body's vertices (rows ``v0 ..``) from face ``f``'s
    plane."""
    d = _face_offset(wverts, face_vstart, face_verts, wfnormals, f)
    nx = wfnormals[f, 0]
    ny = wfnormals[f, 1]
    nz = wfnormals[f, 2]
    sep = np.inf
    for k in range(v0, v0 + vcount):
        s = nx * wverts[k, 0] + ny * wverts[k, 1] + nz * wverts[k, 2] - d
        if s < sep:
            sep = s
    return sep


@njit(cache=True, inline="always")
def _max_face_separation(wverts, wfnormals, face_vstart, face_verts, f0, fcount, v0, vcount):
    """The largest :func:`_face_separation` over faces ``f0 .. f0 + fcount`` and that face
    (local; the first of equals). A face is left as soon as a vertex puts it at or below
    the best so far: it cannot be the largest (the same result as the full loop)."""
    best = -np.inf
    best_f = 0
    for f in range(fcount):
        g = f0 + f
        d = _face_offset(wverts, face_vstart, face_verts, wfnormals, g)
        nx = wfnormals[g, 0]
        ny = wfnormals[g, 1]
        nz = wfnormals[g, 2]
        sep = np.inf
        for k in range(v0, v0 + vcount):
            s = nx * wverts[k, 0] + ny * wverts[k, 1] + nz * wverts[k, 2] - d
            if s < sep:
                sep = s
                if sep <= best:
                    break
        if sep > best:
            best = sep
            best_f = f
    return best, best_f


@njit(cache=True, inline="always")
def _edge_axis(wverts, wfnormals, edges, edge_faces, ea, eb, cix, ciy, ciz):
    """The separation along the axis of edge ``ea`` (body i, centroid ``ci``) and edge
    ``eb`` (body j) if they form a Minkowski face, else -inf; and the axis (from i to j)."""
    a = edge_faces[ea, 0]
    b = edge_faces[ea, 1]
    c = edge_faces[eb, 0]
    d = edge_faces[eb, 1]
    # Gauss-map arcs: (a, b) of i against (-c, -d) of j.
    bax = wfnormals[b, 1] * wfnormals[a, 2] - wfnormals[b, 2] * wfnormals[a, 1]
    bay = wfnormals[b, 2] * wfnormals[a, 0] - wfnormals[b, 0] * wfnormals[a, 2]
    baz = wfnormals[b, 0] * wfnormals[a, 1] - wfnormals[b, 1] * wfnormals[a, 0]
    dcx = wfnormals[d, 1] * wfnormals[c, 2] - wfnormals[d, 2] * wfnormals[c, 1]
    dcy = wfnormals[d, 2] * wfnormals[c, 0] - wfnormals[d, 0] * wfnormals[c, 2]
    dcz = wfnormals[d, 0] * wfnormals[c, 1] - wfnormals[d, 1] * wfnormals[c, 0]
    cba = -(wfnormals[c, 0] * bax + wfnormals[c, 1] * bay + wfnormals[c, 2] * baz)
    dba = -(wfnormals[d, 0] * bax + wfnormals[d, 1] * bay + wfnormals[d, 2] * baz)
    adc = wfnormals[a, 0] * dcx + wfnormals[a, 1] * dcy + wfnormals[a, 2] * dcz
    bdc = wfnormals[b, 0] * dcx + wfnormals[b, 1] * dcy + wfnormals[b, 2] * dcz
    if not (cba * dba < 0.0 and adc * bdc < 0.0 and cba * bdc > 0.0):
        return -np.inf, 0.0, 0.0, 0.0
    p = edges[ea, 0]
    q = edges[ea, 1]
    s = edges[eb, 0]
    t = edges[eb, 1]
    e1x = wverts[q, 0] - wverts[p, 0]
    e1y = wverts[q, 1] - wverts[p, 1]
    e1z = wverts[q, 2] - wverts[p, 2]
    e2x = wverts[t, 0] - wverts[s, 0]
    e2y = wverts[t, 1] - wverts[s, 1]
    e2z = wverts[t, 2] - wverts[s, 2]
    lx = e1y * e2z - e1z * e2y
    ly = e1z * e2x - e1x * e2z
    lz = e1x * e2y - e1y * e2x
    ll = np.sqrt(lx * lx + ly * ly + lz * lz)
    size = np.sqrt((e1x * e1x + e1y * e1y + e1z * e1z) * (e2x * e2x + e2y * e2y + e2z * e2z))
    if ll <= PARALLEL_SINE * size:
        return -np.inf, 0.0, 0.0, 0.0
    lx /= ll
    ly /= ll
    lz /= ll
    if lx * (wverts[p, 0] - cix) + ly * (wverts[p, 1] - ciy) + lz * (wverts[p, 2] - ciz) < 0.0:
        lx = -lx
        ly = -ly
        lz = -lz
    sep = (lx * (wverts[s, 0] - wverts[p, 0]) + ly * (wverts[s, 1] - wverts[p, 1])
           + lz * (wverts[s, 2] - wverts[p, 2]))
    return sep, lx, ly, lz


@njit(cache=True)
def _max_edge_separation(wverts, wfnormals, edges, edge_faces, ei0, eicount, fj0, fjcount,
                         ej0, ejcount, cix, ciy, ciz, cjx, cjy, cjz, floor):
    """The largest separation over the edge pairs of i and j that form a Minkowski face
    (:func:`_edge_axis`), and that pair (local indices), where it can exceed ``floor``.

    Culling (exact): any axis ``L`` separates by at most ``L . D``, ``D = c_j - c_i``
    (interior points of the bodies), and a Minkowski face's axis lies on the arc between
    the two face normals of its edge of i (and between the negated ones of its edge of
    j). On an arc shorter than a half turn whose two ends have ``n . D <= 0``, ``L . D`` is
    at most the larger end's; so an edge of i with ``max(n_a . D, n_b . D) <= floor``
    (or of j with ``max(-n_c . D, -n_d . D) <= floor``) gives no axis above ``floor`` and
    is skipped. The arc test's first half, ``c . (b x a)`` and ``d . (b x a)`` of
    opposite signs, is one dot product per face of j for each edge of i, then a look-up
    per edge pair; only the pairs it passes are tested in full."""
    dx = cjx - cix
    dy = cjy - ciy
    dz = cjz - ciz
    kept_j = np.empty(ejcount, np.int64)
    nj = 0
    for b in range(ejcount):
        fc = edge_faces[ej0 + b, 0]
        fd = edge_faces[ej0 + b, 1]
        sc = -(wfnormals[fc, 0] * dx + wfnormals[fc, 1] * dy + wfnormals[fc, 2] * dz)
        sd = -(wfnormals[fd, 0] * dx + wfnormals[fd, 1] * dy + wfnormals[fd, 2] * dz)
        if sc <= 0.0 and sd <= 0.0 and max(sc, sd) <= floor:
            continue
        kept_j[nj] = b
        nj += 1
    dots = np.empty(fjcount)
    best = -np.inf
    best_a = 0
    best_b = 0
    for a in range(eicount):
        fa = edge_faces[ei0 + a, 0]
        fb = edge_faces[ei0 + a, 1]
        sa = wfnormals[fa, 0] * dx + wfnormals[fa, 1] * dy + wfnormals[fa, 2] * dz
        sb = wfnormals[fb, 0] * dx + wfnormals[fb, 1] * dy + wfnormals[fb, 2] * dz
        if sa <= 0.0 and sb <= 0.0 and max(sa, sb) <= floor:
            continue
        ux = wfnormals[fb, 1] * wfnormals[fa, 2] - wfnormals[fb, 2] * wfnormals[fa, 1]
        uy = wfnormals[fb, 2] * wfnormals[fa, 0] - wfnormals[fb, 0] * wfnormals[fa, 2]
        uz = wfnormals[fb, 0] * wfnormals[fa, 1] - wfnormals[fb, 1] * wfnormals[fa, 0]
        for f in range(fjcount):
            dots[f] = (wfnormals[fj0 + f, 0] * ux + wfnormals[fj0 + f, 1] * uy
                       + wfnormals[fj0 + f, 2] * uz)
        for m in range(nj):
            b = kept_j[m]
            if dots[edge_faces[ej0 + b, 0] - fj0] * dots[edge_faces[ej0 + b, 1] - fj0] >= 0.0:
                continue
            s = _edge_axis(wverts, wfnormals, edges, edge_faces, ei0 + a, ej0 + b, cix, ciy,
                           ciz)[0]
            if s > best:
                best = s
                best_a = a
                best_b = b
    return best, best_a, best_b


@njit(cache=True, inline="always")
def _edge_points(wverts, edges, ea, eb):
    """The closest points of edges ``ea`` and ``eb`` (segments), as the midpoint between
    them (Ericson, Real-Time Collision Detection, 5.1.9)."""
    p = edges[ea, 0]
    q = edges[ea, 1]
    s = edges[eb, 0]
    t = edges[eb, 1]
    px = wverts[p, 0]
    py = wverts[p, 1]
    pz = wverts[p, 2]
    sx = wverts[s, 0]
    sy = wverts[s, 1]
    sz = wverts[s, 2]
    d1x = wverts[q, 0] - px
    d1y = wverts[q, 1] - py
    d1z = wverts[q, 2] - pz
    d2x = wverts[t, 0] - sx
    d2y = wverts[t, 1] - sy
    d2z = wverts[t, 2] - sz
    rx = px - sx
    ry = py - sy
    rz = pz - sz
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    b = d1x * d2x + d1y * d2y + d1z * d2z
    c1 = d1x * rx + d1y * ry + d1z * rz
    f = d2x * rx + d2y * ry + d2z * rz
    den = a * e - b * b
    u = 0.0
    if den > 0.0:
        u = min(max((b * f - c1 * e) / den, 0.0), 1.0)
    v = (b * u + f) / e if e > 0.0 else 0.0
    if v < 0.0:
        v = 0.0
        u = min(max(-c1 / a, 0.0), 1.0) if a > 0.0 else 0.0
    elif v > 1.0:
        v = 1.0
        u = min(max((b - c1) / a, 0.0), 1.0) if a > 0.0 else 0.0
    return (0.5 * (px + u * d1x + sx + v * d2x), 0.5 * (py + u * d1y + sy + v * d2y),
            0.5 * (pz + u * d1z + sz + v * d2z))


@njit(cache=True)
def _clip_patch(wverts, wfnormals, face_vstart, face_vcount, face_verts, ref_f, inc_f,
                ref_code, scale, alert, out, poly, labels):
    """The incident face ``inc_f`` clipped against the side planes of the reference face
    ``ref_f``; its points within the alert distance of the reference plane into ``out``
    (point midway, gap, feature). Returns the count (before reduction)."""
    nx = wfnormals[ref_f, 0]
    ny = wfnormals[ref_f, 1]
    nz = wfnormals[ref_f, 2]
    d = _face_offset(wverts, face_vstart, face_verts, wfnormals, ref_f)
    m = face_vcount[inc_f]
    base = face_vstart[inc_f]
    cur = 0
    size = m
    for k in range(m):
        v = face_verts[base + k]
        for c in range(3):
            poly[0, k, c] = wverts[v, c]
        labels[0, k, 0] = (k - 1) % m  # the incident edges meeting at vertex k
        labels[0, k, 1] = k
    r_m = face_vcount[ref_f]
    r_base = face_vstart[ref_f]
    eps = CLIP_RTOL * scale
    for side in range(r_m):
        if size == 0:
            break
        a = face_verts[r_base + side]
        b = face_verts[r_base + (side + 1) % r_m]
        ex = wverts[b, 0] - wverts[a, 0]
        ey = wverts[b, 1] - wverts[a, 1]
        ez = wverts[b, 2] - wverts[a, 2]
        sx = ey * nz - ez * ny
        sy = ez * nx - ex * nz
        sz = ex * ny - ey * nx
        sl = np.sqrt(sx * sx + sy * sy + sz * sz)
        sx /= sl
        sy /= sl
        sz /= sl
        so = sx * wverts[a, 0] + sy * wverts[a, 1] + sz * wverts[a, 2] + eps
        nxt = 1 - cur
        out_size = 0
        lab = LABEL_CLIP + side
        for k in range(size):
            k2 = (k + 1) % size
            s1 = sx * poly[cur, k, 0] + sy * poly[cur, k, 1] + sz * poly[cur, k, 2] - so
            s2 = sx * poly[cur, k2, 0] + sy * poly[cur, k2, 1] + sz * poly[cur, k2, 2] - so
            if s1 <= 0.0 and out_size < MAX_CLIP:
                for c in range(3):
                    poly[nxt, out_size, c] = poly[cur, k, c]
                labels[nxt, out_size, 0] = labels[cur, k, 0]
                labels[nxt, out_size, 1] = labels[cur, k, 1]
                out_size += 1
            if (s1 <= 0.0) != (s2 <= 0.0) and out_size < MAX_CLIP:
                u = s1 / (s1 - s2)
                for c in range(3):
                    poly[nxt, out_size, c] = poly[cur, k, c] + u * (poly[cur, k2, c]
                                                                    - poly[cur, k, c])
                # the segment's own line: the label its two ends share
                l1 = labels[cur, k, 0]
                if l1 != labels[cur, k2, 0] and l1 != labels[cur, k2, 1]:
                    l1 = labels[cur, k, 1]
                labels[nxt, out_size, 0] = l1
                labels[nxt, out_size, 1] = lab
                out_size += 1
        cur = nxt
        size = out_size
    count = 0
    for k in range(size):
        g = nx * poly[cur, k, 0] + ny * poly[cur, k, 1] + nz * poly[cur, k, 2] - d
        if g <= alert and count < out.shape[0]:
            out[count, 0] = poly[cur, k, 0] - 0.5 * g * nx
            out[count, 1] = poly[cur, k, 1] - 0.5 * g * ny
            out[count, 2] = poly[cur, k, 2] - 0.5 * g * nz
            out[count, 3] = g
            la = labels[cur, k, 0]
            lb = labels[cur, k, 1]
            lo = min(la, lb)
            hi = max(la, lb)
            out[count, 4] = (ref_code * LABEL_BASE + lo) * LABEL_BASE + hi
            count += 1
    return count


@njit(cache=True, inline="always")
def _within(wverts, wfnormals, face_vstart, face_verts, f0, fcount, k, alert):
    """Whether vertex ``k`` lies within ``alert`` of every face plane of the body of
    faces ``f0 .. f0 + fcount`` (inside it, or touching it)."""
    for f in range(f0, f0 + fcount):
        g = (wfnormals[f, 0] * wverts[k, 0] + wfnormals[f, 1] * wverts[k, 1]
             + wfnormals[f, 2] * wverts[k, 2]
             - _face_offset(wverts, face_vstart, face_verts, wfnormals, f))
        if g > alert:
            return False
    return True


@njit(cache=True)
def polyhedron_polyhedron(wverts, wfnormals, face_vstart, face_vcount, face_verts, edges,
                          edge_faces, vi0, vicount, fi0, ficount, ei0, eicount, vj0, vjcount,
                          fj0, fjcount, ej0, ejcount, cix, ciy, ciz, scale, alert, prev_ref,
                          out, scratch, poly, labels):
    """The contact patch of polyhedra i and j (the module docstring). Returns (count,
    reference code, nx, ny, nz, low); ``count`` points in ``out`` (at most
    ``MAX_PATCH``), with no point the reference code ``NO_REFERENCE``."""
    hyst = REFERENCE_HYSTERESIS * scale
    sep_i, face_i = _max_face_separation(wverts, wfnormals, face_vstart, face_verts, fi0,
                                         ficount, vj0, vjcount)
    if sep_i > alert:
        return 0, NO_REFERENCE, 0.0, 0.0, 1.0, sep_i
    sep_j, face_j = _max_face_separation(wverts, wfnormals, face_vstart, face_verts, fj0,
                                         fjcount, vi0, vicount)
    if sep_j > alert:
        return 0, NO_REFERENCE, 0.0, 0.0, 1.0, sep_j
    # The centroid of j: the mean of its vertices (any interior point serves).
    cjx = cjy = cjz = 0.0
    for k in range(vj0, vj0 + vjcount):
        cjx += wverts[k, 0]
        cjy += wverts[k, 1]
        cjz += wverts[k, 2]
    cjx /= vjcount
    cjy /= vjcount
    cjz /= vjcount
    sep_e, edge_a, edge_b = _max_edge_separation(wverts, wfnormals, edges, edge_faces, ei0,
                                                 eicount, fj0, fjcount, ej0, ejcount, cix,
                                                 ciy, ciz, cjx, cjy, cjz,
                                                 max(sep_i, sep_j))
    if sep_e > alert:
        return 0, NO_REFERENCE, 0.0, 0.0, 1.0, sep_e
    # The reference feature: faces of i, then faces of j, then edges, each replacing the
    # one before only if it separates better by the hysteresis.
    code = face_i
    best = sep_i
    if sep_j > best + hyst:
        code = REF_BASE + face_j
        best = sep_j
    face_best = max(sep_i, sep_j)
    if sep_e > face_best + hyst:
        code = EDGE_REF + edge_a * EDGE_BASE + edge_b
        best = sep_e
    low = max(face_best, sep_e)
    if prev_ref != NO_REFERENCE:  # kept unless another separates better by hyst
        p_sep = -np.inf
        if prev_ref >= EDGE_REF:
            pa = (prev_ref - EDGE_REF) // EDGE_BASE
            pb = (prev_ref - EDGE_REF) % EDGE_BASE
            if pa < eicount and pb < ejcount:
                p_sep = _edge_axis(wverts, wfnormals, edges, edge_faces, ei0 + pa, ej0 + pb,
                                   cix, ciy, ciz)[0]
        elif prev_ref >= REF_BASE:
            pf = prev_ref - REF_BASE
            if pf < fjcount:
                p_sep = _face_separation(wverts, wfnormals, face_vstart, face_verts, fj0 + pf,
                                         vi0, vicount)
        elif prev_ref < ficount:
            p_sep = _face_separation(wverts, wfnormals, face_vstart, face_verts,
                                     fi0 + prev_ref, vj0, vjcount)
        if p_sep >= low - hyst:
            code = prev_ref
            best = p_sep
    if code >= EDGE_REF:
        ea = ei0 + (code - EDGE_REF) // EDGE_BASE
        eb = ej0 + (code - EDGE_REF) % EDGE_BASE
        sep, nx, ny, nz = _edge_axis(wverts, wfnormals, edges, edge_faces, ea, eb, cix, ciy,
                                     ciz)
        x, y, z = _edge_points(wverts, edges, ea, eb)
        out[0, 0] = x
        out[0, 1] = y
        out[0, 2] = z
        out[0, 3] = sep
        out[0, 4] = code
        return 1, code, nx, ny, nz, low
    if code >= REF_BASE:
        ref_f = fj0 + code - REF_BASE
        ref0 = fj0
        ref_count = fjcount
        inc0 = fi0
        inc_count = ficount
        inc_v0 = vi0
        inc_vcount = vicount
        sign = -1.0
    else:
        ref_f = fi0 + code
        ref0 = fi0
        ref_count = ficount
        inc0 = fj0
        inc_count = fjcount
        inc_v0 = vj0
        inc_vcount = vjcount
        sign = 1.0
    nx = wfnormals[ref_f, 0]
    ny = wfnormals[ref_f, 1]
    nz = wfnormals[ref_f, 2]
    # The incident body's deepest vertex along the reference normal (its support point).
    d = _face_offset(wverts, face_vstart, face_verts, wfnormals, ref_f)
    kb = inc_v0
    gb = np.inf
    for k in range(inc_v0, inc_v0 + inc_vcount):
        g = nx * wverts[k, 0] + ny * wverts[k, 1] + nz * wverts[k, 2] - d
        if g < gb:
            gb = g
            kb = k
    # The incident face: the most anti-parallel face among those holding the deepest
    # vertex. (The most anti-parallel face of the whole body need not hold it: on random
    # hulls its clipped points then missed the overlap, which grew to 0.02-0.1 d in a
    # settling pile while the patch's gaps stayed positive; found 2026-12-24.)
    inc_f = inc0
    dmin = np.inf
    for f in range(inc0, inc0 + inc_count):
        holds = False
        for q in range(face_vstart[f], face_vstart[f] + face_vcount[f]):
            if face_verts[q] == kb:
                holds = True
                break
        if not holds:
            continue
        dd = nx * wfnormals[f, 0] + ny * wfnormals[f, 1] + nz * wfnormals[f, 2]
        if dd < dmin:
            dmin = dd
            inc_f = f
    count = _clip_patch(wverts, wfnormals, face_vstart, face_vcount, face_verts, ref_f, inc_f,
                        code, scale, alert, scratch, poly, labels)
    shallowest = np.inf
    for k in range(count):
        shallowest = min(shallowest, scratch[k, 3])
    if count == 0 or (shallowest > gb + CLIP_RTOL * scale and count < scratch.shape[0]
                      and _within(wverts, wfnormals, face_vstart, face_verts, ref0,
                                  ref_count, kb, alert)):
        # The incident face lies beside the reference face (corner against corner), or
        # the deepest vertex was clipped away (it lies beyond a side plane of the
        # reference face) and is within the alert distance of every face plane of the
        # reference body (it touches or enters it): the deepest vertex of the incident
        # body is a point too, or it sinks unconstrained about the clipped points (0.025
        # d seen in a settling pile, 2026-12-24). Not a vertex beyond the reference
        # body: a corner past a ledge would be propped in empty space (with it added
        # whatever, a cube did not tip off a cube).
        if gb <= alert:
            scratch[count, 0] = wverts[kb, 0] - 0.5 * gb * nx
            scratch[count, 1] = wverts[kb, 1] - 0.5 * gb * ny
            scratch[count, 2] = wverts[kb, 2] - 0.5 * gb * nz
            scratch[count, 3] = gb
            scratch[count, 4] = -(code * LABEL_BASE + (kb - inc_v0)) - 1
            count += 1
    count = reduce_patch(scratch, count)
    for k in range(count):
        for c in range(5):
            out[k, c] = scratch[k, c]
    return count, code, sign * nx, sign * ny, sign * nz, low
