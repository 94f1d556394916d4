"""Contact detection in 3D at the predicted configuration: world geometry, the Verlet
list (:mod:`.broadphase3d`, rebuilt past half the skin, the warm start carried over and
the pairs put in the parallel Gauss-Seidel's three groups as in 2D), the narrow phase of
each candidate pair (:mod:`.narrowphase3d`) and the step's contact rows.

Rows (``docs/engine.md``, "Which contacts are constrained", the same law as 2D through
``laws.contact.row_target``): every point within the alert distance, except an elastic
pair's points that do not touch yet. The contact frame is the normal and
``laws.contact3d.tangents``; the warm start takes the previous step's impulse of the same
point feature of the pair, kept as a world vector and read in the new frame.
"""

import numpy as np
from numba import njit, prange

from cdem.engine.detect.broadphase3d import build_pairs3, max_displacement3
from cdem.engine.detect.narrowphase import NO_REFERENCE
from cdem.engine.detect.narrowphase3d import (
    MAX_CLIP,
    polyhedron_plane,
    polyhedron_polyhedron,
    sphere_plane,
    sphere_polyhedron,
    sphere_sphere,
)
from cdem.engine.laws.contact import row_target
from cdem.engine.laws.contact3d import fill_row3, local_velocity3
from cdem.engine.layout import (
    KIND_PLANE,
    KIND_POLYHEDRON,
    KIND_SPHERE,
    MAX_PATCH,
    N3,
    P_ALERT,
    P_DT,
    P_REC_RATE,
    P_REC_SPEED,
    P_SKIN,
    P_THETA,
    R13,
    R23,
    RN3,
    S_NCONTACTS,
    S_NEEDED,
    S_NPAIRS,
    S_PAIR1,
    S_PAIR2,
    S_REBUILDS,
    STATUS_OK,
    STATUS_PAIR_OVERFLOW,
    T13,
    T23,
    TARGET3,
)
from cdem.engine.order import group_block_order
from cdem.engine.rigid3d import quat_matrix
from cdem.engine.twins import njit_twin


def _make_world_geometry3(parallel):
    @njit_twin(parallel)
    def world_geometry3(pos_m, quat_m, kind, vstart, vcount, fstart, fcount, verts, fnormals,
                        wverts, wfnormals):
        """World-frame vertices and face normals of every polyhedron at q_m."""
        for b in prange(pos_m.shape[0]):
            if kind[b] != KIND_POLYHEDRON:
                continue
            m = quat_matrix(quat_m[b, 0], quat_m[b, 1], quat_m[b, 2], quat_m[b, 3])
            for k in range(vstart[b], vstart[b] + vcount[b]):
                x = verts[k, 0]
                y = verts[k, 1]
                z = verts[k, 2]
                wverts[k, 0] = pos_m[b, 0] + m[0] * x + m[1] * y + m[2] * z
                wverts[k, 1] = pos_m[b, 1] + m[3] * x + m[4] * y + m[5] * z
                wverts[k, 2] = pos_m[b, 2] + m[6] * x + m[7] * y + m[8] * z
            for f in range(fstart[b], fstart[b] + fcount[b]):
                x = fnormals[f, 0]
                y = fnormals[f, 1]
                z = fnormals[f, 2]
                wfnormals[f, 0] = m[0] * x + m[1] * y + m[2] * z
                wfnormals[f, 1] = m[3] * x + m[4] * y + m[5] * z
                wfnormals[f, 2] = m[6] * x + m[7] * y + m[8] * z
    return world_geometry3


world_geometry3 = _make_world_geometry3(False)
world_geometry3_parallel = _make_world_geometry3(True)


@njit(cache=True)
def carry_pairs3(old_pairs, old_ref, old_npts, old_feat, old_r, pairs, n_new, n_bodies,
                 pair_ref, pair_npts, pair_feat, pair_r):
    """The warm-start memory of the pairs that survive a rebuild (both lists sorted)."""
    q = 0
    n_old = old_pairs.shape[0]
    for p in range(n_new):
        key = pairs[p, 0] * n_bodies + pairs[p, 1]
        while q < n_old and old_pairs[q, 0] * n_bodies + old_pairs[q, 1] < key:
            q += 1
        if q < n_old and old_pairs[q, 0] * n_bodies + old_pairs[q, 1] == key:
            pair_ref[p] = old_ref[q]
            pair_npts[p] = old_npts[q]
            pair_feat[p, :] = old_feat[q, :]
            pair_r[p, :, :] = old_r[q, :, :]
        else:
            pair_ref[p] = NO_REFERENCE
            pair_npts[p] = 0


@njit(cache=True)
def group_pairs3(pos_m, invm, iinv, pairs, n_pairs, pair_ref, pair_npts, pair_feat, pair_r,
                 istate):
    """The pairs in the three groups of the parallel Gauss-Seidel (``detect.pairs.
    group_pairs``): the moving bodies split at the median of their widest coordinate;
    pairs within the first half, within the second, then the rest. Stable order."""
    n = pos_m.shape[0]
    side = np.full(n, 2, np.int64)
    moving = np.empty(n, np.bool_)
    count = 0
    for b in range(n):
        moving[b] = invm[b] > 0.0 or iinv[b, 0] > 0.0 or iinv[b, 1] > 0.0 or iinv[b, 2] > 0.0
        if moving[b]:
            count += 1
    if count > 0:
        xs = np.empty((count, 3))
        c = 0
        for b in range(n):
            if moving[b]:
                xs[c, :] = pos_m[b, :]
                c += 1
        axis = 0
        widest = -1.0
        for d in range(3):
            w = xs[:, d].max() - xs[:, d].min()
            if w > widest:
                widest = w
                axis = d
        split = np.median(xs[:, axis])
        for b in range(n):
            if moving[b]:
                side[b] = 0 if pos_m[b, axis] < split else 1
    group = np.empty(n_pairs, np.int64)
    counts = np.zeros(3, np.int64)
    for p in range(n_pairs):
        si = side[pairs[p, 0]]
        g = si if si == side[pairs[p, 1]] else 2
        group[p] = g
        counts[g] += 1
    start = np.array([0, counts[0], counts[0] + counts[1]])
    old_pairs = pairs[:n_pairs].copy()
    old_ref = pair_ref[:n_pairs].copy()
    old_npts = pair_npts[:n_pairs].copy()
    old_feat = pair_feat[:n_pairs].copy()
    old_r = pair_r[:n_pairs].copy()
    for p in range(n_pairs):
        d = start[group[p]]
        start[group[p]] += 1
        pairs[d, 0] = old_pairs[p, 0]
        pairs[d, 1] = old_pairs[p, 1]
        pair_ref[d] = old_ref[p]
        pair_npts[d] = old_npts[p]
        pair_feat[d, :] = old_feat[p, :]
        pair_r[d, :, :] = old_r[p, :, :]
    istate[S_PAIR1] = counts[0]
    istate[S_PAIR2] = counts[0] + counts[1]


@njit(cache=True)
def rebuild_pairs3(bodies, shapes, pairs_state, cutoff, istate, pos_m, quat_m):
    """A new Verlet list at q_m, the surviving pairs' memory carried over, in the three
    groups. Returns STATUS_OK or STATUS_PAIR_OVERFLOW (``istate[S_NEEDED]``; the old list
    kept)."""
    pairs = pairs_state.pairs
    n = pos_m.shape[0]
    n_pairs = max(istate[S_NPAIRS], 0)
    keep = np.argsort(pairs[:n_pairs, 0] * n + pairs[:n_pairs, 1])
    old_pairs = pairs[keep]
    old_ref = pairs_state.pair_ref[keep]
    old_npts = pairs_state.pair_npts[keep]
    old_feat = pairs_state.pair_feat[keep]
    old_r = pairs_state.pair_r[keep]
    got = build_pairs3(pos_m, quat_m, bodies.radius, bodies.is_large, bodies.is_fixed,
                       bodies.kind, bodies.fstart, bodies.fcount, shapes.face_vstart,
                       shapes.face_verts, shapes.wverts, shapes.wfnormals, cutoff, pairs)
    if got < 0:
        for m in range(keep.shape[0]):
            pairs[keep[m], 0] = old_pairs[m, 0]
            pairs[keep[m], 1] = old_pairs[m, 1]
        istate[S_NEEDED] = -got
        return STATUS_PAIR_OVERFLOW
    carry_pairs3(old_pairs, old_ref, old_npts, old_feat, old_r, pairs, got, n,
                 pairs_state.pair_ref, pairs_state.pair_npts, pairs_state.pair_feat,
                 pairs_state.pair_r)
    group_pairs3(pos_m, bodies.invm, bodies.iinv, pairs, got, pairs_state.pair_ref,
                 pairs_state.pair_npts, pairs_state.pair_feat, pairs_state.pair_r, istate)
    istate[S_NPAIRS] = got
    istate[S_REBUILDS] += 1
    pairs_state.ref_pos[:, :] = pos_m
    pairs_state.ref_quat[:, :] = quat_m
    return STATUS_OK


@njit(cache=True)
def detect_range3(p0, p1, nc, bodies, shapes, pairs_state, contacts, mu_table, e_table,
                  fparams, pos_m, quat_m):
    """The narrow phase of pairs ``p0 .. p1`` and their rows from row ``nc``; returns the
    row end and the narrow tests made."""
    pairs = pairs_state.pairs
    pair_ref = pairs_state.pair_ref
    pair_npts = pairs_state.pair_npts
    pair_feat = pairs_state.pair_feat
    pair_r = pairs_state.pair_r
    kind = bodies.kind
    radius = bodies.radius
    material = bodies.material
    vel = bodies.vel
    wverts = shapes.wverts
    wfnormals = shapes.wfnormals
    face_vstart = shapes.face_vstart
    face_vcount = shapes.face_vcount
    face_verts = shapes.face_verts
    edges = shapes.edges
    edge_faces = shapes.edge_faces
    cf = contacts.cf
    cb = contacts.cb
    h = fparams[P_DT]
    theta = fparams[P_THETA]
    alert = fparams[P_ALERT]
    rec_rate = fparams[P_REC_RATE]
    rec_speed = fparams[P_REC_SPEED]
    out = np.empty((MAX_PATCH, 5))
    scratch = np.empty((MAX_CLIP, 5))
    poly = np.empty((2, MAX_CLIP, 3))
    labels = np.empty((2, MAX_CLIP, 2), np.int64)
    tests = 0
    for p in range(p0, p1):
        bi = pairs[p, 0]
        bj = pairs[p, 1]
        ki = kind[bi]
        kj = kind[bj]
        count = 0
        nx = ny = 0.0
        nz = 1.0
        dx = pos_m[bj, 0] - pos_m[bi, 0]
        dy = pos_m[bj, 1] - pos_m[bi, 1]
        dz = pos_m[bj, 2] - pos_m[bi, 2]
        reach = radius[bi] + radius[bj] + alert
        near = ki == KIND_PLANE or kj == KIND_PLANE or dx * dx + dy * dy + dz * dz <= reach ** 2
        if near:
            tests += 1
        if not near:
            pair_ref[p] = NO_REFERENCE
        elif ki == KIND_SPHERE and kj == KIND_SPHERE:
            count, nx, ny, nz, low = sphere_sphere(
                pos_m[bi, 0], pos_m[bi, 1], pos_m[bi, 2], radius[bi], pos_m[bj, 0],
                pos_m[bj, 1], pos_m[bj, 2], radius[bj], alert, out)
        elif ki == KIND_PLANE or kj == KIND_PLANE:
            pl = bi if ki == KIND_PLANE else bj
            ot = bj if ki == KIND_PLANE else bi
            m = quat_matrix(quat_m[pl, 0], quat_m[pl, 1], quat_m[pl, 2], quat_m[pl, 3])
            if kind[ot] == KIND_SPHERE:
                count, nx, ny, nz, low = sphere_plane(
                    pos_m[ot, 0], pos_m[ot, 1], pos_m[ot, 2], radius[ot], pos_m[pl, 0],
                    pos_m[pl, 1], pos_m[pl, 2], m[2], m[5], m[8], alert, out)
            else:
                count, nx, ny, nz, low = polyhedron_plane(
                    wverts, bodies.vstart[ot], bodies.vcount[ot], pos_m[pl, 0], pos_m[pl, 1],
                    pos_m[pl, 2], m[2], m[5], m[8], alert, out, scratch)
            if pl == bj:  # the normal from i to j
                nx, ny, nz = -nx, -ny, -nz
        elif ki == KIND_SPHERE or kj == KIND_SPHERE:
            sp = bi if ki == KIND_SPHERE else bj
            ph = bj if ki == KIND_SPHERE else bi
            count, nx, ny, nz, low = sphere_polyhedron(
                wverts, wfnormals, face_vstart, face_vcount, face_verts, bodies.fstart[ph],
                bodies.fcount[ph], pos_m[sp, 0], pos_m[sp, 1], pos_m[sp, 2], radius[sp],
                alert, out)
            if sp == bi:
                nx, ny, nz = -nx, -ny, -nz
        else:
            scale = min(radius[bi], radius[bj])
            count, ref, nx, ny, nz, low = polyhedron_polyhedron(
                wverts, wfnormals, face_vstart, face_vcount, face_verts, edges, edge_faces,
                bodies.vstart[bi], bodies.vcount[bi], bodies.fstart[bi], bodies.fcount[bi],
                bodies.estart[bi], bodies.ecount[bi], bodies.vstart[bj], bodies.vcount[bj],
                bodies.fstart[bj], bodies.fcount[bj], bodies.estart[bj], bodies.ecount[bj],
                pos_m[bi, 0], pos_m[bi, 1], pos_m[bi, 2], scale, alert, pair_ref[p], out,
                scratch, poly, labels)
            pair_ref[p] = ref
        e = e_table[material[bi], material[bj]]
        mu = mu_table[material[bi], material[bj]]
        kept = 0
        for s in range(count):
            g = out[s, 3]
            if g > 0.0 and e > 0.0:
                continue  # an elastic impact is resolved once the surfaces meet
            feat = np.int64(out[s, 4])
            row = nc
            fill_row3(cf, row, out[s, 0], out[s, 1], out[s, 2], g, nx, ny, nz, pos_m, bi, bj,
                      mu)
            # The warm start: the same feature's impulse of the last step (a world vector).
            rx = ry = rz = 0.0
            for q in range(pair_npts[p]):
                if pair_feat[p, q] == feat:
                    rx = pair_r[p, q, 0]
                    ry = pair_r[p, q, 1]
                    rz = pair_r[p, q, 2]
            rn0 = rx * cf[row, N3] + ry * cf[row, N3 + 1] + rz * cf[row, N3 + 2]
            un_minus = local_velocity3(cf, row, vel, bi, bj)[0]
            cf[row, TARGET3] = row_target(g, e, rn0 > 0.0, un_minus, theta, h, rec_rate,
                                          rec_speed)
            if rn0 > 0.0:
                cf[row, RN3] = rn0
                if mu > 0.0:
                    cf[row, R13] = rx * cf[row, T13] + ry * cf[row, T13 + 1] + rz * cf[row, T13 + 2]
                    cf[row, R23] = rx * cf[row, T23] + ry * cf[row, T23 + 1] + rz * cf[row, T23 + 2]
                else:
                    cf[row, R13] = 0.0
                    cf[row, R23] = 0.0
            else:
                cf[row, RN3] = 0.0
                cf[row, R13] = 0.0
                cf[row, R23] = 0.0
            cb[row, 0] = bi
            cb[row, 1] = bj
            contacts.c_pair[row] = p
            contacts.c_slot[row] = kept
            contacts.c_feat[row] = feat
            kept += 1
            nc += 1
        pair_npts[p] = 0  # refilled with this step's impulses after the solve
    return nc, tests


@njit(cache=True, parallel=True)
def _narrow_parts3(p1, p2, bodies, shapes, pairs_state, contacts, mu_table, e_table, fparams,
                   pos_m, quat_m, ends):
    """:func:`detect_range3` on pairs ``0 .. p1`` and ``p1 .. p2`` at once, the second
    writing its rows from ``MAX_PATCH p1`` (the state passed on to a call: ``layout``)."""
    for q in prange(2):
        p0 = 0 if q == 0 else p1
        nc, tests = detect_range3(p0, p1 if q == 0 else p2, MAX_PATCH * p0, bodies, shapes,
                                  pairs_state, contacts, mu_table, e_table, fparams, pos_m,
                                  quat_m)
        ends[q, 0] = nc
        ends[q, 1] = tests


@njit(cache=True)
def move_rows3(contacts, src, dst, count):
    """Move rows ``src .. src + count`` down to ``dst`` (``dst <= src``)."""
    cf = contacts.cf
    cb = contacts.cb
    for r in range(count):
        a = src + r
        b = dst + r
        cf[b, :] = cf[a, :]
        cb[b, 0] = cb[a, 0]
        cb[b, 1] = cb[a, 1]
        contacts.c_pair[b] = contacts.c_pair[a]
        contacts.c_slot[b] = contacts.c_slot[a]
        contacts.c_feat[b] = contacts.c_feat[a]


def _make_detect3(threaded):
    """:func:`detect3` for one thread or more (``threaded``, a constant: only the kernels
    it names compile, as ``detect._make_detect`` in 2D), or None: as its ``threads``
    argument says."""
    kt = 0 if threaded is None else 1 + int(threaded)

    @njit(cache=True)
    def detect3(bodies, shapes, pairs_state, contacts, mu_table, e_table, fparams, istate,
                pos_m, quat_m, threads=1):
        """Broad and narrow phase at q_m; fills the contact rows (``istate[S_NCONTACTS]``)
        in the Gauss-Seidel groups and block order. Returns STATUS_OK, or
        STATUS_PAIR_OVERFLOW before anything is changed when the pair arrays are too
        small."""
        alert = fparams[P_ALERT]
        skin = fparams[P_SKIN]
        if kt == 2 or (kt == 0 and threads > 1):
            world_geometry3_parallel(pos_m, quat_m, bodies.kind, bodies.vstart, bodies.vcount,
                                     bodies.fstart, bodies.fcount, shapes.verts,
                                     shapes.fnormals, shapes.wverts, shapes.wfnormals)
        else:
            world_geometry3(pos_m, quat_m, bodies.kind, bodies.vstart, bodies.vcount,
                            bodies.fstart, bodies.fcount, shapes.verts, shapes.fnormals,
                            shapes.wverts, shapes.wfnormals)
        n_pairs = istate[S_NPAIRS]
        if n_pairs < 0 or 2.0 * max_displacement3(pos_m, quat_m, pairs_state.ref_pos,
                                                  pairs_state.ref_quat, bodies.radius) > skin:
            status = rebuild_pairs3(bodies, shapes, pairs_state, alert + skin, istate, pos_m,
                                    quat_m)
            if status != STATUS_OK:
                return status
            n_pairs = istate[S_NPAIRS]
        p1 = istate[S_PAIR1]
        p2 = istate[S_PAIR2]
        zero = np.int64(0)  # not a literal: detect_range3 compiles once for every call
        if kt == 2 or (kt == 0 and threads > 1):
            ends = np.empty((2, 2), np.int64)
            _narrow_parts3(p1, p2, bodies, shapes, pairs_state, contacts, mu_table, e_table,
                           fparams, pos_m, quat_m, ends)
            r1 = ends[0, 0]
            count = ends[1, 0] - MAX_PATCH * p1
            if count > 0 and r1 != MAX_PATCH * p1:
                move_rows3(contacts, MAX_PATCH * p1, r1, count)
            r2 = r1 + count
        else:
            r1 = detect_range3(zero, p1, zero, bodies, shapes, pairs_state, contacts, mu_table,
                               e_table, fparams, pos_m, quat_m)[0]
            r2 = detect_range3(p1, p2, r1, bodies, shapes, pairs_state, contacts, mu_table,
                               e_table, fparams, pos_m, quat_m)[0]
        nc = detect_range3(p2, n_pairs, r2, bodies, shapes, pairs_state, contacts, mu_table,
                           e_table, fparams, pos_m, quat_m)[0]
        group_block_order(contacts.c_order, r1, r2, nc, istate)
        istate[S_NCONTACTS] = nc
        return STATUS_OK
    return detect3


detect3 = _make_detect3(None)
DETECTS3 = {threaded: _make_detect3(threaded) for threaded in (False, True)}
