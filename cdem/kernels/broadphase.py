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

KIND_DISC = 0
KIND_POLYGON = 1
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
        s = normals[v0 + k, 0] * (cx - verts[v0 + k, 0]) + normals[v0 + k, 1] * (cy - verts[v0 + k, 1])
        if s > best:
            best = s
    return best - r


@njit(cache=True)
def build_pairs(pos, radius, is_large, is_fixed, kind, vstart, vcount, wverts, wnormals,
                cutoff, pairs):
    """Fill ``pairs[:, 0:2]`` (i < j) with the bodies closer than ``cutoff``.

    Bounding circles (``radius`` = circumradius) are tested for grain pairs;
    large polygons use the separation of each grain's bounding circle from the
    polygon. Pairs of two fixed bodies are skipped. Returns the number of
    pairs, or minus the number needed when ``pairs`` is too small (nothing
    else is changed then). Pairs are sorted by ``i * n + j``.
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
            if radius[b] > rmax:
                rmax = radius[b]
            xmin = min(xmin, pos[b, 0])
            xmax = max(xmax, pos[b, 0])
            ymin = min(ymin, pos[b, 1])
            ymax = max(ymax, pos[b, 1])
    count = 0
    keys = np.empty(0, np.int64)
    found_i = np.empty(max(cap, 16), np.int64)
    found_j = np.empty(max(cap, 16), np.int64)
    needed = 0
    if n_small > 0:
        cs = 2.0 * rmax + cutoff
        nx = int((xmax - xmin) / cs) + 1
        ny = int((ymax - ymin) / cs) + 1
        while nx * ny > MAX_CELLS_PER_BODY * n_small + 16:
            cs *= 2.0
            nx = int((xmax - xmin) / cs) + 1
            ny = int((ymax - ymin) / cs) + 1
        n_cells = nx * ny
        cell_of = np.empty(n_small, np.int64)
        start = np.zeros(n_cells + 1, np.int64)
        for s in range(n_small):
            b = small[s]
            cx = int((pos[b, 0] - xmin) / cs)
            cy = int((pos[b, 1] - ymin) / cs)
            c = cy * nx + cx
            cell_of[s] = c
            start[c + 1] += 1
        for c in range(n_cells):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        members = np.empty(n_small, np.int64)
        for s in range(n_small):
            c = cell_of[s]
            members[fill[c]] = small[s]
            fill[c] += 1
        for s in range(n_small):
            bi = small[s]
            c = cell_of[s]
            cx = c % nx
            cy = c // nx
            for oy in range(-1, 2):
                yy = cy + oy
                if yy < 0 or yy >= ny:
                    continue
                for ox in range(-1, 2):
                    xx = cx + ox
                    if xx < 0 or xx >= nx:
                        continue
                    cc = yy * nx + xx
                    for m in range(start[cc], start[cc + 1]):
                        bj = members[m]
                        if bj <= bi:
                            continue
                        if is_fixed[bi] and is_fixed[bj]:
                            continue
                        dx = pos[bj, 0] - pos[bi, 0]
                        dy = pos[bj, 1] - pos[bi, 1]
                        reach = radius[bi] + radius[bj] + cutoff
                        if dx * dx + dy * dy < reach * reach:
                            if needed < found_i.shape[0]:
                                found_i[needed] = bi
                                found_j[needed] = bj
                            needed += 1
    for a in range(n_large):
        bl = large[a]
        for s in range(n_small):
            bs = small[s]
            if is_fixed[bl] and is_fixed[bs]:
                continue
            if kind[bl] == KIND_POLYGON:
                sep = _circle_polygon_separation(wverts, wnormals, vstart[bl], vcount[bl],
                                                 pos[bs, 0], pos[bs, 1], radius[bs])
            else:
                dx = pos[bs, 0] - pos[bl, 0]
                dy = pos[bs, 1] - pos[bl, 1]
                sep = np.sqrt(dx * dx + dy * dy) - radius[bl] - radius[bs]
            if sep < cutoff:
                if needed < found_i.shape[0]:
                    found_i[needed] = min(bl, bs)
                    found_j[needed] = max(bl, bs)
                needed += 1
        for a2 in range(a + 1, n_large):
            bm = large[a2]
            if is_fixed[bl] and is_fixed[bm]:
                continue
            dx = pos[bm, 0] - pos[bl, 0]
            dy = pos[bm, 1] - pos[bl, 1]
            reach = radius[bl] + radius[bm] + cutoff
            if dx * dx + dy * dy < reach * reach:
                if needed < found_i.shape[0]:
                    found_i[needed] = min(bl, bm)
                    found_j[needed] = max(bl, bm)
                needed += 1
    if needed > cap:
        return -needed
    count = needed
    keys = np.empty(count, np.int64)
    for p in range(count):
        keys[p] = found_i[p] * n + found_j[p]
    order = np.argsort(keys)
    for p in range(count):
        q = order[p]
        pairs[p, 0] = found_i[q]
        pairs[p, 1] = found_j[q]
    return count
