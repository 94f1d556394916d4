"""Broad phase: a Verlet list of candidate pairs built with a cell list.

Pairs are kept while no body has moved more than half the skin since the list
was built, so every pair that comes within the alert distance between two
rebuilds is already in the list. Bodies much larger than the typical grain
(walls, platens) are kept out of the cell grid and tested against every grain
with their exact polygon-to-circle separation, which is linear in the number of
grains per large body.
"""

import numpy as np
from numba import njit

from cdem.engine.layout import KIND_POLYGON

# Cell grids with more cells than this factor times the number of grains are
# coarsened (a lost particle far away must not allocate a huge grid).
MAX_CELLS_PER_BODY = 4


@njit(cache=True)
def max_displacement(pos, ang, ref_pos, ref_ang, radius):
    """Largest bound on a body point's displacement since the last rebuild."""
    worst = 0.0
    for b in range(pos.shape[0]):
        dx = pos[b, 0] - ref_pos[b, 0]
        dy = pos[b, 1] - ref_pos[b, 1]
        d = np.sqrt(dx * dx + dy * dy) + radius[b] * abs(ang[b] - ref_ang[b])
        if d > worst:
            worst = d
    return worst


@njit(cache=True)
def _circle_polygon_separation(verts, normals, v0, count, cx, cy, r):
    best = -np.inf
    for k in range(count):
        s = (normals[v0 + k, 0] * (cx - verts[v0 + k, 0])
             + normals[v0 + k, 1] * (cy - verts[v0 + k, 1]))
        if s > best:
            best = s
    return best - r


@njit(cache=True, inline="always")
def _pair_separation(b, c, pos, radius, is_large, kind, vstart, vcount, wverts, wnormals):
    """Bounding-circle separation of two bodies (exact for a large polygon)."""
    if is_large[b] and kind[b] == KIND_POLYGON and not is_large[c]:
        return _circle_polygon_separation(wverts, wnormals, vstart[b], vcount[b], pos[c, 0],
                                          pos[c, 1], radius[c])
    if is_large[c] and kind[c] == KIND_POLYGON and not is_large[b]:
        return _circle_polygon_separation(wverts, wnormals, vstart[c], vcount[c], pos[b, 0],
                                          pos[b, 1], radius[b])
    dx = pos[c, 0] - pos[b, 0]
    dy = pos[c, 1] - pos[b, 1]
    return np.sqrt(dx * dx + dy * dy) - radius[b] - radius[c]


@njit(cache=True)
def build_pairs(pos, radius, is_large, is_fixed, kind, vstart, vcount, wverts, wnormals,
                cutoff, pairs):
    """Fill ``pairs[:, 0:2]`` (i < j) with the bodies closer than ``cutoff``.

    Bounding circles (``radius`` = circumradius) are tested for grain pairs;
    a large polygon uses the separation of each grain's bounding circle from
    the polygon itself. Pairs of two fixed bodies are skipped. Pairs come out
    sorted by ``(i, j)`` because bodies are visited in index order. Returns
    the number of pairs, or minus the number needed when ``pairs`` is too
    small (the pairs written are then meaningless).
    """
    n = pos.shape[0]
    cap = pairs.shape[0]
    small = np.empty(n, np.int64)
    large = np.empty(n, np.int64)
    n_small = 0
    n_large = 0
    rmax = 0.0
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    for b in range(n):
        if is_large[b]:
            large[n_large] = b
            n_large += 1
        else:
            small[n_small] = b
            n_small += 1
            rmax = max(rmax, radius[b])
            xmin = min(xmin, pos[b, 0])
            xmax = max(xmax, pos[b, 0])
            ymin = min(ymin, pos[b, 1])
            ymax = max(ymax, pos[b, 1])
    nx = 1
    ny = 1
    cs = 1.0
    cell_of = np.zeros(n, np.int64)
    start = np.zeros(2, np.int64)
    members = np.empty(max(n_small, 1), np.int64)
    if n_small > 0:
        cs = 2.0 * rmax + cutoff
        # Coarsen in floating point, so a far-away body cannot overflow the counts.
        while ((xmax - xmin) / cs + 1.0) * ((ymax - ymin) / cs + 1.0) > (
                MAX_CELLS_PER_BODY * n_small + 16):
            cs *= 2.0
        nx = int((xmax - xmin) / cs) + 1
        ny = int((ymax - ymin) / cs) + 1
        n_cells = nx * ny
        start = np.zeros(n_cells + 1, np.int64)
        for s in range(n_small):
            b = small[s]
            c = int((pos[b, 1] - ymin) / cs) * nx + int((pos[b, 0] - xmin) / cs)
            cell_of[b] = c
            start[c + 1] += 1
        for c in range(n_cells):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        for s in range(n_small):  # members of a cell in increasing body index
            c = cell_of[small[s]]
            members[fill[c]] = small[s]
            fill[c] += 1
    buf = np.empty(max(n, 16), np.int64)
    count = 0
    for bi in range(n):
        nb = 0
        if is_large[bi]:
            for s in range(n_small):
                bj = small[s]
                if bj > bi and not (is_fixed[bi] and is_fixed[bj]):
                    if _pair_separation(bi, bj, pos, radius, is_large, kind, vstart, vcount,
                                        wverts, wnormals) < cutoff:
                        buf[nb] = bj
                        nb += 1
        else:
            c = cell_of[bi]
            cx = c % nx
            cy = c // nx
            for yy in range(max(cy - 1, 0), min(cy + 2, ny)):
                for xx in range(max(cx - 1, 0), min(cx + 2, nx)):
                    cc = yy * nx + xx
                    for m in range(start[cc], start[cc + 1]):
                        bj = members[m]
                        if bj <= bi or (is_fixed[bi] and is_fixed[bj]):
                            continue
                        dx = pos[bj, 0] - pos[bi, 0]
                        dy = pos[bj, 1] - pos[bi, 1]
                        reach = radius[bi] + radius[bj] + cutoff
                        if dx * dx + dy * dy < reach * reach:
                            buf[nb] = bj
                            nb += 1
        for a in range(n_large):
            bj = large[a]
            if bj > bi and not (is_fixed[bi] and is_fixed[bj]):
                if _pair_separation(bi, bj, pos, radius, is_large, kind, vstart, vcount,
                                    wverts, wnormals) < cutoff:
                    buf[nb] = bj
                    nb += 1
        # Insertion sort of this body's few partners keeps the list sorted by (i, j).
        for u in range(1, nb):
            v = buf[u]
            w = u - 1
            while w >= 0 and buf[w] > v:
                buf[w + 1] = buf[w]
                w -= 1
            buf[w + 1] = v
        for u in range(nb):
            if count < cap:
                pairs[count, 0] = bi
                pairs[count, 1] = buf[u]
            count += 1
    if count > cap:
        return -count
    return count
