"""Broad phase in 3D: a Verlet list of candidate pairs built with a cell list, as in 2D
(:mod:`.broadphase`): bounding spheres within the cut-off, bodies kept out of the grid
(planes, and polyhedra much larger than the grains) tested against every grain with
their exact separation (a plane's signed distance, a large polyhedron's face planes).
"""

import numpy as np
from numba import njit

from cdem.engine.detect.broadphase import MAX_CELLS_PER_BODY
from cdem.engine.layout import KIND_PLANE, KIND_POLYHEDRON
from cdem.engine.rigid3d import quat_matrix, rotation_angle


@njit(cache=True)
def max_displacement3(pos, quat, ref_pos, ref_quat, radius):
    """Largest bound on a body point's displacement since the last rebuild: travel plus
    bounding radius times the angle turned."""
    worst = 0.0
    for b in range(pos.shape[0]):
        dx = pos[b, 0] - ref_pos[b, 0]
        dy = pos[b, 1] - ref_pos[b, 1]
        dz = pos[b, 2] - ref_pos[b, 2]
        d = np.sqrt(dx * dx + dy * dy + dz * dz) + radius[b] * rotation_angle(ref_quat, quat, b)
        if d > worst:
            worst = d
    return worst


@njit(cache=True)
def _large_separation(b, c, pos, quat, radius, kind, fstart, fcount, face_vstart, face_verts,
                      wverts, wfnormals):
    """Separation of body ``c``'s bounding sphere from the large body ``b``: a plane's
    signed distance, a polyhedron's largest face-plane distance, else the bounding
    spheres'."""
    cx = pos[c, 0]
    cy = pos[c, 1]
    cz = pos[c, 2]
    if kind[b] == KIND_PLANE:
        m = quat_matrix(quat[b, 0], quat[b, 1], quat[b, 2], quat[b, 3])
        return (m[2] * (cx - pos[b, 0]) + m[5] * (cy - pos[b, 1]) + m[8] * (cz - pos[b, 2])
                - radius[c])
    if kind[b] == KIND_POLYHEDRON:
        best = -np.inf
        for f in range(fstart[b], fstart[b] + fcount[b]):
            a = face_verts[face_vstart[f]]
            s = (wfnormals[f, 0] * (cx - wverts[a, 0]) + wfnormals[f, 1] * (cy - wverts[a, 1])
                 + wfnormals[f, 2] * (cz - wverts[a, 2]))
            if s > best:
                best = s
        return best - radius[c]
    dx = cx - pos[b, 0]
    dy = cy - pos[b, 1]
    dz = cz - pos[b, 2]
    return np.sqrt(dx * dx + dy * dy + dz * dz) - radius[b] - radius[c]


@njit(cache=True)
def build_pairs3(pos, quat, radius, is_large, is_fixed, kind, fstart, fcount, face_vstart,
                 face_verts, wverts, wfnormals, cutoff, pairs):
    """Fill ``pairs[:, 0:2]`` (i < j, sorted) with the bodies closer than ``cutoff``.
    Pairs of two fixed bodies, and of two planes, are skipped. Returns the number of pairs,
    or minus the number needed when ``pairs`` is too small."""
    n = pos.shape[0]
    cap = pairs.shape[0]
    small = np.empty(n, np.int64)
    large = np.empty(n, np.int64)
    n_small = 0
    n_large = 0
    rmax = 0.0
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for b in range(n):
        if is_large[b]:
            large[n_large] = b
            n_large += 1
        else:
            small[n_small] = b
            n_small += 1
            rmax = max(rmax, radius[b])
            for d in range(3):
                lo[d] = min(lo[d], pos[b, d])
                hi[d] = max(hi[d], pos[b, d])
    dims = np.ones(3, np.int64)
    cs = 1.0
    cell_of = np.zeros(n, np.int64)
    start = np.zeros(2, np.int64)
    members = np.empty(max(n_small, 1), np.int64)
    if n_small > 0:
        cs = 2.0 * rmax + cutoff
        while (((hi[0] - lo[0]) / cs + 1.0) * ((hi[1] - lo[1]) / cs + 1.0)
               * ((hi[2] - lo[2]) / cs + 1.0) > MAX_CELLS_PER_BODY * n_small + 64):
            cs *= 2.0
        for d in range(3):
            dims[d] = int((hi[d] - lo[d]) / cs) + 1
        n_cells = dims[0] * dims[1] * dims[2]
        start = np.zeros(n_cells + 1, np.int64)
        for s in range(n_small):
            b = small[s]
            c = ((int((pos[b, 2] - lo[2]) / cs) * dims[1] + int((pos[b, 1] - lo[1]) / cs))
                 * dims[0] + int((pos[b, 0] - lo[0]) / cs))
            cell_of[b] = c
            start[c + 1] += 1
        for c in range(n_cells):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        for s in range(n_small):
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
                    if _large_separation(bi, bj, pos, quat, radius, kind, fstart, fcount,
                                         face_vstart, face_verts, wverts, wfnormals) < cutoff:
                        buf[nb] = bj
                        nb += 1
        else:
            c = cell_of[bi]
            cx = c % dims[0]
            cy = (c // dims[0]) % dims[1]
            cz = c // (dims[0] * dims[1])
            for zz in range(max(cz - 1, 0), min(cz + 2, dims[2])):
                for yy in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                    for xx in range(max(cx - 1, 0), min(cx + 2, dims[0])):
                        cc = (zz * dims[1] + yy) * dims[0] + xx
                        for m in range(start[cc], start[cc + 1]):
                            bj = members[m]
                            if bj <= bi or (is_fixed[bi] and is_fixed[bj]):
                                continue
                            dx = pos[bj, 0] - pos[bi, 0]
                            dy = pos[bj, 1] - pos[bi, 1]
                            dz = pos[bj, 2] - pos[bi, 2]
                            reach = radius[bi] + radius[bj] + cutoff
                            if dx * dx + dy * dy + dz * dz < reach * reach:
                                buf[nb] = bj
                                nb += 1
        for a in range(n_large):
            bj = large[a]
            if bj <= bi or (is_fixed[bi] and is_fixed[bj]):
                continue
            if kind[bi] == KIND_PLANE and kind[bj] == KIND_PLANE:
                continue
            if is_large[bi]:  # two large bodies: through the plane or bounding spheres
                if kind[bj] == KIND_PLANE:
                    sep = _large_separation(bj, bi, pos, quat, radius, kind, fstart, fcount,
                                            face_vstart, face_verts, wverts, wfnormals)
                elif kind[bi] == KIND_PLANE:
                    sep = _large_separation(bi, bj, pos, quat, radius, kind, fstart, fcount,
                                            face_vstart, face_verts, wverts, wfnormals)
                else:
                    dx = pos[bj, 0] - pos[bi, 0]
                    dy = pos[bj, 1] - pos[bi, 1]
                    dz = pos[bj, 2] - pos[bi, 2]
                    sep = np.sqrt(dx * dx + dy * dy + dz * dz) - radius[bi] - radius[bj]
            else:
                sep = _large_separation(bj, bi, pos, quat, radius, kind, fstart, fcount,
                                        face_vstart, face_verts, wverts, wfnormals)
            if sep < cutoff:
                buf[nb] = bj
                nb += 1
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
