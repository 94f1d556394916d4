"""Narrow phase: contact points between two convex bodies (2D).

Every function writes at most two contact points into caller-owned scratch
arrays and returns how many it wrote:

- ``pts[k, 0:2]``: contact point (world frame), midway between the surfaces;
- ``gap[k]``: signed distance along the normal (negative = overlap);
- ``feat[k]``: integer feature id, stable while the same features touch, used to
  match points from step to step for the warm start;
- ``normal[0:2]``: unit normal from body ``i`` towards body ``j`` (one per pair).

For the caller's skip test: the disc functions leave in ``gap[0]`` the signed
distance of the two bodies (or a lower bound of it) even when it exceeds the
alert distance and no point is returned; ``polygon_polygon`` returns a
separation that bounds its points' gaps (see there).

Polygons use the separating-axis test with a reference face and a clipped
incident edge (the edge-to-edge manifold of Box2D-style engines); the reference
face is kept from the previous step unless another face separates clearly
better, so normals do not flip between nearly equal faces. Vertices are
counter-clockwise; edge ``k`` joins vertex ``k`` to ``k + 1`` and its outward
normal is stored as ``normals[k]``.
"""

import numpy as np
from numba import njit

# Feature ids pack (reference side, reference edge, incident edge, end) into one int.
FEATURE_BASE = 1 << 16
NO_REFERENCE = -1
# A face replaces the previous step's reference face only if it separates better
# by more than this fraction of the smaller body's bounding radius.
REFERENCE_HYSTERESIS = 1e-3


@njit(cache=True, error_model="numpy")
def _edge_separation(verts, normals, a0, k, b0, nb_count):
    """Smallest distance of a vertex of B from the line of face ``k`` of A."""
    ax = verts[a0 + k, 0]
    ay = verts[a0 + k, 1]
    nx = normals[a0 + k, 0]
    ny = normals[a0 + k, 1]
    sep = np.inf
    for m in range(nb_count):
        d = nx * (verts[b0 + m, 0] - ax) + ny * (verts[b0 + m, 1] - ay)
        if d < sep:
            sep = d
    return sep


@njit(cache=True, error_model="numpy")
def _max_separation(verts, normals, a0, na_count, b0, nb_count):
    """Largest separation of B from a face of A, and that face."""
    best = -np.inf
    best_k = 0
    for k in range(na_count):
        sep = _edge_separation(verts, normals, a0, k, b0, nb_count)
        if sep > best:
            best = sep
            best_k = k
    return best, best_k


@njit(cache=True, error_model="numpy")
def _vertex_edge_distance(verts, a0, na_count, b0, nb_count):
    """Smallest distance from a vertex of B to an edge of A (slow, exact path)."""
    best = np.inf
    for k in range(na_count):
        k2 = k + 1 if k + 1 < na_count else 0
        x1 = verts[a0 + k, 0]
        y1 = verts[a0 + k, 1]
        ex = verts[a0 + k2, 0] - x1
        ey = verts[a0 + k2, 1] - y1
        inv = 1.0 / (ex * ex + ey * ey)
        for m in range(nb_count):
            px = verts[b0 + m, 0] - x1
            py = verts[b0 + m, 1] - y1
            u = min(max((px * ex + py * ey) * inv, 0.0), 1.0)
            d2 = (px - u * ex) ** 2 + (py - u * ey) ** 2
            if d2 < best:
                best = d2
    return np.sqrt(best)


@njit(cache=True, error_model="numpy")
def polygon_polygon(verts, normals, a0, na_count, b0, nb_count, scale, alert, prev_ref,
                    pts, gap, feat, normal):
    """Contact manifold of polygons A (body i) and B (body j).

    ``verts``/``normals`` hold world-frame vertices and outward edge normals;
    A occupies rows ``a0 .. a0 + na_count`` and B rows ``b0 .. b0 + nb_count``.
    ``prev_ref`` is the previous step's reference face code (side * FEATURE_BASE
    + edge, or NO_REFERENCE). Returns (count, reference face code, separation):
    with no point, the separating-axis distance that exceeded ``alert`` (a later
    call with no reference face may pick a face that separates less by up to the
    hysteresis ``REFERENCE_HYSTERESIS * scale``); with points, the separation of
    the reference face, which no point's gap undercuts, and which a later call
    given this reference face cannot undercut by more than the bodies' motion
    (it keeps the face, or takes one that separates better by the hysteresis).
    """
    r = polygon_polygon_full(verts, normals, a0, na_count, b0, nb_count, scale, alert,
                             prev_ref)
    g0, g1 = r[11], r[15]
    if r[6]:
        g0, g1 = separated_corners(verts, a0, na_count, b0, nb_count, r[0], g0, g1)
    store_manifold(r[0], r[7], r[8], r[9], r[10], g0, r[12], r[13], r[14], g1, r[16],
                   pts, gap, feat, normal)
    return r[0], r[1], r[2]


@njit(cache=True, error_model="numpy")
def store_manifold(count, nx, ny, x0, y0, g0, f0, x1, y1, g1, f1, pts, gap, feat, normal):
    """Write a manifold returned as scalars into the scratch arrays."""
    normal[0] = nx
    normal[1] = ny
    if count > 0:
        pts[0, 0] = x0
        pts[0, 1] = y0
        gap[0] = g0
        feat[0] = f0
    if count > 1:
        pts[1, 0] = x1
        pts[1, 1] = y1
        gap[1] = g1
        feat[1] = f1


# Float rounding allowance of the cached path's decisions (the world coordinates are
# O(100) with rounding O(1e-14); the decisions it stands in for have margins O(1e-4)).
CACHE_ROUNDING = 1e-10

# The polygon kernels return their manifold as scalars, (count, ..., nx, ny, x0, y0,
# g0, f0, x1, y1, g1, f1), and read the world arrays only: a Numba function that
# writes into array arguments in loops with several exits keeps reference counts on
# them, about 50-150 ns a call (measured), which is more than the geometry costs.


@njit(cache=True, error_model="numpy")
def polygon_polygon_full(verts, normals, a0, na_count, b0, nb_count, scale, alert, prev_ref):
    """The separating-axis manifold of :func:`polygon_polygon`, as scalars.

    Returns (count, reference face code, separation, largest separation of any face of
    either polygon, incident edge (-1: returned before choosing one), its margin,
    separated corners (the caller then corrects the gaps with
    :func:`separated_corners`), nx, ny, x0, y0, g0, f0, x1, y1, g1, f1). The margin
    is how much nearer anti-parallel the incident edge is than the next one
    (``n_ref . n_m``, next smallest less smallest); the largest separation, the
    incident edge and its margin are what :func:`polygon_polygon_cached` needs to
    stand in for the next call.
    """
    ref_code = NO_REFERENCE
    max_sep = 0.0
    # Every call below is unconditional (their results unused when the pair returned
    # early): a call with array arguments made on one branch only costs Numba's
    # reference counts at each entry of this function (about 35 ns, measured).
    sep_a, edge_a = _max_separation(verts, normals, a0, na_count, b0, nb_count)
    sep_b, edge_b = _max_separation(verts, normals, b0, nb_count, a0, na_count)
    apart = sep_a > alert or sep_b > alert
    ret_sep = sep_a if sep_a > alert else sep_b
    hyst = REFERENCE_HYSTERESIS * scale
    # Prefer A as reference unless B separates clearly better (tie-break bias).
    if sep_b > sep_a + hyst:
        side = 1
        ref_edge = edge_b
        best = sep_b
    else:
        side = 0
        ref_edge = edge_a
        best = sep_a
    p_side = prev_ref // FEATURE_BASE if prev_ref != NO_REFERENCE else 0
    p_edge = prev_ref % FEATURE_BASE if prev_ref != NO_REFERENCE else 0
    p_valid = prev_ref != NO_REFERENCE and p_edge < (na_count if p_side == 0 else nb_count)
    if not p_valid:
        p_side = 0
        p_edge = 0
    p_sep = _edge_separation(verts, normals, a0 if p_side == 0 else b0, p_edge,
                             b0 if p_side == 0 else a0, nb_count if p_side == 0 else na_count)
    if not apart:
        ret_sep = best
        if p_valid and p_sep >= best - hyst:
            side = p_side
            ref_edge = p_edge
            ret_sep = p_sep
    inc, margin = _incident_edge(normals, side, ref_edge, na_count, nb_count, a0, b0)
    (count, nx, ny, x0, y0, g0, f0, x1, y1, g1,
     f1) = _manifold(verts, normals, side, ref_edge, na_count, nb_count, a0, b0, inc, alert)
    # Separated corners: if the least gap exceeds the largest separation, the deepest
    # vertex was clipped away and the clipped gap exceeds the true distance; report the
    # true distance instead (clipped points only, not the fallback).
    # The caller then calls separated_corners (a call here on that branch only would
    # cost the reference counts of every call).
    low = g1 if count == 2 and g1 < g0 else g0
    corner = (not apart and count > 0 and f0 >= 0 and best > 0.0
              and low > best + REFERENCE_HYSTERESIS * hyst)
    if apart:
        count = 0
        inc = -1
        margin = 0.0
    else:
        max_sep = max(sep_a, sep_b)
        ref_code = side * FEATURE_BASE + ref_edge
    return (count, ref_code, ret_sep, max_sep, inc, margin, corner, nx, ny, x0, y0, g0, f0, x1,
            y1, g1, f1)


@njit(cache=True, error_model="numpy")
def polygon_polygon_cached(verts, normals, a0, na_count, b0, nb_count, scale, alert, prev_ref,
                           inc, max_sep, margin, moved, turned):
    """:func:`polygon_polygon_full` from a previous call's choices, when they provably
    hold.

    ``max_sep``, ``inc`` and ``margin`` are what the last full call on the pair
    returned (with the reference face ``prev_ref``); ``moved`` bounds how much any
    face's separation can have changed since (travel plus rotation times the lever,
    as in the narrow-phase skip) and ``turned`` the relative rotation. Every face's
    separation is then within ``moved`` of its value then, so the largest is at most
    ``max_sep + moved``, and every ``n_ref . n_m`` within ``turned``. If the previous
    reference face still separates by at least that largest less the hysteresis, a
    full call would keep it (and not return early); if ``2 turned`` is below the
    incident edge's margin, it would take the same incident edge. The manifold is
    then computed by the same code from the same choices: the result is the full
    call's, bit for bit. Returns (count, separation, nx, ny, x0, y0, g0, f0, x1, y1,
    g1, f1) with count -1 where that cannot be shown (the caller makes the full call).
    """
    # The calls are unconditional, with valid indices, as in polygon_polygon_full.
    hyst = REFERENCE_HYSTERESIS * scale
    best_bound = max_sep + moved + CACHE_ROUNDING
    side = prev_ref // FEATURE_BASE if prev_ref != NO_REFERENCE else 0
    ref_edge = prev_ref % FEATURE_BASE if prev_ref != NO_REFERENCE else 0
    usable = (prev_ref != NO_REFERENCE and inc >= 0 and best_bound <= alert
              and 2.0 * turned + CACHE_ROUNDING < margin
              and ref_edge < (na_count if side == 0 else nb_count)
              and inc < (nb_count if side == 0 else na_count))
    if not usable:
        side = 0
        ref_edge = 0
        inc = 0
    p_sep = _edge_separation(verts, normals, a0 if side == 0 else b0, ref_edge,
                             b0 if side == 0 else a0, nb_count if side == 0 else na_count)
    (count, nx, ny, x0, y0, g0, f0, x1, y1, g1,
     f1) = _manifold(verts, normals, side, ref_edge, na_count, nb_count, a0, b0, inc, alert)
    if not usable or p_sep < best_bound - hyst:
        count = -1
    elif count > 0 and f0 >= 0 and best_bound > 0.0:
        # The full call corrects separated corners when its largest separation
        # ``best`` is positive and the least gap exceeds best + hyst / 1000. Here
        # best >= p_sep (less the hysteresis if the reference face is on B), so a
        # positive best is at least max(that, 0): with the least gap not beyond that
        # plus hyst / 1000, no full call corrects; beyond it, make the full call.
        low = g1 if count == 2 and g1 < g0 else g0
        least_best = max(p_sep if side == 0 else p_sep - hyst, 0.0)
        if low > least_best + REFERENCE_HYSTERESIS * hyst - CACHE_ROUNDING:
            count = -1
    return count, p_sep, nx, ny, x0, y0, g0, f0, x1, y1, g1, f1


@njit(cache=True, error_model="numpy")
def separated_corners(verts, a0, na_count, b0, nb_count, count, g0, g1):
    """The gaps of a manifold whose full call flagged separated corners: the least
    one replaced by the true distance of the two polygons (vertex to edge, both ways)
    if that is smaller. Returns (g0, g1)."""
    true = min(_vertex_edge_distance(verts, a0, na_count, b0, nb_count),
               _vertex_edge_distance(verts, b0, nb_count, a0, na_count))
    if count == 2 and g1 < g0:
        g1 = min(g1, true)
    else:
        g0 = min(g0, true)
    return g0, g1


@njit(cache=True, error_model="numpy")
def _incident_edge(normals, side, ref_edge, na_count, nb_count, a0, b0):
    """The most anti-parallel edge of the other polygon to the reference face, and
    its margin (next smallest ``n_ref . n_m`` less the smallest)."""
    r0 = a0 if side == 0 else b0
    i0 = b0 if side == 0 else a0
    i_count = nb_count if side == 0 else na_count
    nx = normals[r0 + ref_edge, 0]
    ny = normals[r0 + ref_edge, 1]
    inc = 0
    dmin = np.inf
    dnext = np.inf
    for m in range(i_count):
        d = nx * normals[i0 + m, 0] + ny * normals[i0 + m, 1]
        if d < dmin:
            dnext = dmin
            dmin = d
            inc = m
        elif d < dnext:
            dnext = d
    return inc, dnext - dmin


@njit(cache=True, inline="always", error_model="numpy")
def _clip_end(qx, qy, sq, s_other, s_lo, s_hi, s1, ds, px1, py1, px2, py2, nx, ny, rx1, ry1,
              alert):
    """One end ``q`` of the incident edge clipped to the reference slab [s_lo, s_hi]
    (``s_other``: the other end's coordinate). Returns (kept, x, y, gap)."""
    keep = True
    if sq < s_lo:
        if s_other < s_lo:
            keep = False
        else:
            u = (s_lo - s1) / ds
            qx = px1 + u * (px2 - px1)
            qy = py1 + u * (py2 - py1)
    elif sq > s_hi:
        if s_other > s_hi:
            keep = False
        else:
            u = (s_hi - s1) / ds
            qx = px1 + u * (px2 - px1)
            qy = py1 + u * (py2 - py1)
    g = nx * (qx - rx1) + ny * (qy - ry1)
    if g > alert:
        keep = False
    return keep, qx - 0.5 * g * nx, qy - 0.5 * g * ny, g


@njit(cache=True, inline="always", error_model="numpy")
def _manifold(verts, normals, side, ref_edge, na_count, nb_count, a0, b0, inc, alert):
    """The points of reference face ``ref_edge`` of polygon ``side`` (0: A) against
    incident edge ``inc`` of the other: the incident edge clipped to the reference
    edge's slab (feature ids >= 0), or the deepest incident vertex if the edge lies
    beside it (one point, feature id < 0). Returns (count, nx, ny, x0, y0, g0, f0, x1,
    y1, g1, f1), the normal from A to B."""
    if side == 0:
        r0 = a0
        r_count = na_count
        i0 = b0
        i_count = nb_count
    else:
        r0 = b0
        r_count = nb_count
        i0 = a0
        i_count = na_count
    ref_code = side * FEATURE_BASE + ref_edge
    k2 = ref_edge + 1
    if k2 == r_count:
        k2 = 0
    rx1 = verts[r0 + ref_edge, 0]
    ry1 = verts[r0 + ref_edge, 1]
    rx2 = verts[r0 + k2, 0]
    ry2 = verts[r0 + k2, 1]
    nx = normals[r0 + ref_edge, 0]
    ny = normals[r0 + ref_edge, 1]
    tx = -ny  # counter-clockwise edge direction: normal rotated by +90 degrees
    ty = nx
    m2 = inc + 1
    if m2 == i_count:
        m2 = 0
    px1 = verts[i0 + inc, 0]
    py1 = verts[i0 + inc, 1]
    px2 = verts[i0 + m2, 0]
    py2 = verts[i0 + m2, 1]
    # Clip the incident segment to the slab of the reference edge.
    s_lo = tx * rx1 + ty * ry1
    s_hi = tx * rx2 + ty * ry2
    s1 = tx * px1 + ty * py1
    s2 = tx * px2 + ty * py2
    ds = s2 - s1
    base_feat = ((ref_code * FEATURE_BASE) + inc) * 2
    k0, xa, ya, ga = _clip_end(px1, py1, s1, s2, s_lo, s_hi, s1, ds, px1, py1, px2, py2, nx, ny,
                               rx1, ry1, alert)
    k1, xb, yb, gb = _clip_end(px2, py2, s2, s1, s_lo, s_hi, s1, ds, px1, py1, px2, py2, nx, ny,
                               rx1, ry1, alert)
    count = 0
    x0 = y0 = g0 = x1 = y1 = g1 = 0.0
    f0 = f1 = 0
    if k0:
        x0, y0, g0, f0 = xa, ya, ga, base_feat
        count = 1
        if k1:
            x1, y1, g1, f1 = xb, yb, gb, base_feat + 1
            count = 2
    elif k1:
        x0, y0, g0, f0 = xb, yb, gb, base_feat + 1
        count = 1
    else:
        # Incident edge entirely beside the reference edge (corner against corner):
        # fall back to the deepest vertex of the incident polygon along the normal.
        best_m = 0
        dbest = np.inf
        for m in range(i_count):
            d = nx * (verts[i0 + m, 0] - rx1) + ny * (verts[i0 + m, 1] - ry1)
            if d < dbest:
                dbest = d
                best_m = m
        if dbest <= alert:
            x0 = verts[i0 + best_m, 0] - 0.5 * dbest * nx
            y0 = verts[i0 + best_m, 1] - 0.5 * dbest * ny
            g0 = dbest
            f0 = -(((ref_code * FEATURE_BASE) + best_m) + 1)
            count = 1
    if side != 0:
        nx = -nx
        ny = -ny
    # One last use of verts after the branches: with its last uses inside them, Numba
    # keeps a reference count on it at every call (the manifold's branches above).
    count += verts.shape[0] * 0
    return count, nx, ny, x0, y0, g0, f0, x1, y1, g1, f1


@njit(cache=True, error_model="numpy")
def polygon_disc(verts, normals, a0, na_count, cx, cy, radius, alert, pts, gap, feat, normal):
    """One contact point between polygon A and a disc (centre, radius).

    The normal points from the polygon towards the disc; it is the direction
    from the closest boundary point to the centre (continuous across the
    face/vertex regions), or the face normal of least penetration when the
    centre is inside the polygon. (:func:`polygon_disc_point` into the scratch
    arrays; with no point, ``gap[0]`` the signed distance.)
    """
    count, g, nx, ny, px, py = polygon_disc_point(verts, normals, a0, na_count, cx, cy, radius,
                                                  alert)
    _store_point(count, g, nx, ny, px, py, pts, gap, feat, normal)
    return count


@njit(cache=True, error_model="numpy")
def _store_point(count, g, nx, ny, px, py, pts, gap, feat, normal):
    gap[0] = g
    if count > 0:
        normal[0] = nx
        normal[1] = ny
        pts[0, 0] = px
        pts[0, 1] = py
        feat[0] = 0


@njit(cache=True, error_model="numpy")
def polygon_disc_point(verts, normals, a0, na_count, cx, cy, radius, alert):
    """:func:`polygon_disc` as scalars (no array written, one exit: see
    polygon_polygon_full). Returns (count, gap, nx, ny, x, y); with no point, the
    gap is the signed distance (or a lower bound of it)."""
    best_sep = -np.inf
    best_k = 0
    for k in range(na_count):
        s = (normals[a0 + k, 0] * (cx - verts[a0 + k, 0])
             + normals[a0 + k, 1] * (cy - verts[a0 + k, 1]))
        if s > best_sep:
            best_sep = s
            best_k = k
    count = 1
    g = best_sep - radius
    nx = normals[a0 + best_k, 0]
    ny = normals[a0 + best_k, 1]
    if best_sep - radius > alert:
        count = 0
    elif best_sep > 0.0:
        # Closest point on the boundary.
        dbest = np.inf
        qx = 0.0
        qy = 0.0
        for k in range(na_count):
            k2 = k + 1
            if k2 == na_count:
                k2 = 0
            x1 = verts[a0 + k, 0]
            y1 = verts[a0 + k, 1]
            ex = verts[a0 + k2, 0] - x1
            ey = verts[a0 + k2, 1] - y1
            u = ((cx - x1) * ex + (cy - y1) * ey) / (ex * ex + ey * ey)
            if u < 0.0:
                u = 0.0
            elif u > 1.0:
                u = 1.0
            px = x1 + u * ex
            py = y1 + u * ey
            d2 = (cx - px) ** 2 + (cy - py) ** 2
            if d2 < dbest:
                dbest = d2
                qx = px
                qy = py
        dist = np.sqrt(dbest)
        g = dist - radius
        if dist - radius > alert:
            count = 0
        elif dist > 0.0:
            nx = (cx - qx) / dist
            ny = (cy - qy) / dist
    count += verts.shape[0] * 0  # one last use of verts after the branches (_manifold)
    return (count, g, nx, ny, cx - (radius + 0.5 * g) * nx, cy - (radius + 0.5 * g) * ny)


@njit(cache=True, error_model="numpy")
def disc_disc(xi, yi, ri, xj, yj, rj, alert, pts, gap, feat, normal):
    """One contact point between two discs; normal from i to j (:func:`disc_disc_point`
    into the scratch arrays; with no point, ``gap[0]`` the signed distance)."""
    count, g, nx, ny, px, py = disc_disc_point(xi, yi, ri, xj, yj, rj, alert)
    _store_point(count, g, nx, ny, px, py, pts, gap, feat, normal)
    return count


@njit(cache=True, error_model="numpy")
def disc_disc_point(xi, yi, ri, xj, yj, rj, alert):
    """:func:`disc_disc` as scalars: (count, gap, nx, ny, x, y)."""
    dx = xj - xi
    dy = yj - yi
    dist = np.sqrt(dx * dx + dy * dy)
    g = dist - ri - rj
    nx = 1.0
    ny = 0.0
    if dist > 0.0:
        nx = dx / dist
        ny = dy / dist
    return (0 if g > alert else 1, g, nx, ny, xi + (ri + 0.5 * g) * nx,
            yi + (ri + 0.5 * g) * ny)
