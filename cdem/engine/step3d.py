"""The 3D time loop: Moreau-Jean steps run in compiled chunks, in the order of the 2D
loop (:mod:`.step`)::

    q_m    = q_n + (1 - theta) h v_n  (rotation exact)      predict    (rigid3d)
    world vertices and face normals at q_m; Verlet list rebuilt past half the skin;
        narrow phase of every candidate pair -> contact rows (up to MAX_PATCH a pair),
        gap, frame, lever arms, feature, warm start, target             (detect3d)
    cohesive forces and torques at q_m with v_n; breakage   (laws.cohesion, 3D pass)
    I(q_m)^-1 of every body (effective, (I + h D)^-1, with implicit damping) (rigid3d)
    shuffle the row blocks (seeded) -> Gauss-Seidel order
    v_free = v_n + h f / m, w_free = I(q_m)^-1 (I(q_n) w_n + h torque)   (solve3d)
        (f and the torque: external plus cohesive)
    v      = v_free + M^-1 H r_warm                   warm start
    Gauss-Seidel sweeps until the relative impulse change < tol
    Coulomb projection residual at the final velocities
    q_{n+1} = q_m + theta h v_{n+1}  (rotation exact)                   (update3)
    store impulses per pair feature, reactions per body (contacts and bonds)

Not in 3D (yet): the narrow-phase skip and its cache,
sleeping pairs, the watch distance and relaxation (``docs/engine.md``).
"""

import numpy as np
from numba import njit

from cdem.engine.detect.detect3d import DETECTS3, detect3
from cdem.engine.laws.cohesion import COHESION_STEPS3
from cdem.engine.layout import (
    CI3,
    CJ3,
    I_THREADS,
    N3,
    P_DT,
    P_THETA,
    R13,
    R23,
    RN3,
    S_NCONTACTS,
    S_REBUILDS,
    S_STEP,
    STATUS_NONFINITE,
    STATUS_OK,
)
from cdem.engine.rigid3d import advance3, predict3, world_inverse_inertia
from cdem.engine.solve3d import SOLVES3, solve3
from cdem.engine.step import RUNAWAY, record_step


@njit(cache=True)
def update3(bodies, pairs_state, contacts, fcoh, fparams, istate, pos_m, quat_m):
    """New configuration, per-pair impulse memory (world vectors) and reactions (force,
    and torque about the centroid, of the contacts and of the bonds ``fcoh``). Returns the
    active contacts."""
    h = fparams[P_DT]
    advance3(bodies.pos, bodies.quat, bodies.vel, h, fparams[P_THETA], pos_m, quat_m)
    reaction = bodies.reaction
    pair_npts = pairs_state.pair_npts
    pair_feat = pairs_state.pair_feat
    pair_r = pairs_state.pair_r
    cf = contacts.cf
    cb = contacts.cb
    reaction[:, :] = 0.0
    active = 0
    for k in range(istate[S_NCONTACTS]):
        p = contacts.c_pair[k]
        s = contacts.c_slot[k]
        rn = cf[k, RN3]
        r1 = cf[k, R13]
        r2 = cf[k, R23]
        pair_feat[p, s] = contacts.c_feat[k]
        for c in range(3):
            pair_r[p, s, c] = rn * cf[k, N3 + c] + r1 * cf[k, N3 + 3 + c] + r2 * cf[k, N3 + 6 + c]
        if s + 1 > pair_npts[p]:
            pair_npts[p] = s + 1
        if rn > 0.0:
            active += 1
            i = cb[k, 0]
            j = cb[k, 1]
            for c in range(3):
                f = pair_r[p, s, c] / h
                reaction[j, c] += f
                reaction[i, c] -= f
                # the torque (r x F) of the impulse: sum over the frame of r_a (r x e_a)
                reaction[j, 3 + c] += (rn * cf[k, CJ3 + c] + r1 * cf[k, CJ3 + 3 + c]
                                       + r2 * cf[k, CJ3 + 6 + c]) / h
                reaction[i, 3 + c] -= (rn * cf[k, CI3 + c] + r1 * cf[k, CI3 + 3 + c]
                                       + r2 * cf[k, CI3 + 6 + c]) / h
    for b in range(fcoh.shape[0]):
        for d in range(6):
            reaction[b, d] += fcoh[b, d]
    return active


@njit(cache=True)
def _finite3(pos, quat, vel):
    for b in range(pos.shape[0]):
        for d in range(3):
            if not abs(pos[b, d]) < RUNAWAY:
                return False
        for d in range(4):
            if not abs(quat[b, d]) < RUNAWAY:
                return False
        for d in range(6):
            if not abs(vel[b, d]) < RUNAWAY:
                return False
    return True


_DETECT3_1 = DETECTS3[False]
_DETECT3_2 = DETECTS3[True]
_SOLVE3_1 = SOLVES3[False]
_SOLVE3_2 = SOLVES3[True]
_COHESION3_1 = COHESION_STEPS3[False]
_COHESION3_2 = COHESION_STEPS3[True]


def _make_run_chunk3(threaded):
    """:func:`run_chunk3` for one thread or more (``threaded``, a constant: a
    single-threaded scene compiles no parallel kernel), or None: as ``iparams[I_THREADS]``
    says (every kernel compiles)."""
    # An int, not the kernels: the closure's cells are part of numba's cache key, and a
    # dispatcher pickles with a per-process id (the key would change with each process).
    kt = 0 if threaded is None else 1 + int(threaded)

    @njit(cache=True)
    def run_chunk3(n_steps, engine, stats, tracked, rsum):
        """Run up to ``n_steps`` steps of the :class:`~cdem.engine.layout.Engine3D` state;
        returns (steps done, status), as :func:`cdem.engine.step.run_chunk` (``rsum[k, 0:6]``
        adds the reaction of body ``tracked[k]`` at every step)."""
        bodies = engine.bodies
        pos_m = engine.pos_m
        quat_m = engine.quat_m
        fparams = engine.fparams
        iparams = engine.iparams
        istate = engine.istate
        h = fparams[P_DT]
        theta = fparams[P_THETA]
        row = np.empty(3)
        for s in range(n_steps):
            predict3(bodies.pos, bodies.quat, bodies.vel, h, theta, pos_m, quat_m)
            rebuilds = istate[S_REBUILDS]
            shapes = engine.shapes
            pairs = engine.pairs
            contacts = engine.contacts
            mu = engine.mu
            e = engine.e
            if kt == 1:
                status = _DETECT3_1(bodies, shapes, pairs, contacts, mu, e, fparams, istate,
                                    pos_m, quat_m, 1)
            elif kt == 2:
                status = _DETECT3_2(bodies, shapes, pairs, contacts, mu, e, fparams, istate,
                                    pos_m, quat_m, iparams[I_THREADS])
            else:
                status = detect3(bodies, shapes, pairs, contacts, mu, e, fparams, istate, pos_m,
                                 quat_m, iparams[I_THREADS])
            if status != STATUS_OK:
                return s, status
            # after the detection: a step retried for a pair overflow breaks nothing twice
            bonds = engine.bonds
            if kt == 2 or (kt == 0 and iparams[I_THREADS] > 1):
                broke = _COHESION3_2(bonds, bodies.invm, bodies.iinv, fparams, iparams, istate,
                                     pos_m, quat_m, bodies.vel)
            else:
                broke = _COHESION3_1(bonds, bodies.invm, bodies.iinv, fparams, iparams, istate,
                                     pos_m, quat_m, bodies.vel)
            # the step's world inverse inertia (the effective one with implicit damping)
            world_inverse_inertia(quat_m, bonds.iinv_eff, bodies.iw)
            if kt == 1:
                _SOLVE3_1(bodies, contacts, bonds, fparams, iparams, istate, row)
            elif kt == 2:
                _SOLVE3_2(bodies, contacts, bonds, fparams, iparams, istate, row)
            else:
                solve3(bodies, contacts, bonds, fparams, iparams, istate, row)
            active = update3(bodies, pairs, contacts, bonds.fcoh, fparams, istate, pos_m,
                             quat_m)
            istate[S_STEP] += 1
            for k in range(tracked.shape[0]):
                for d in range(6):
                    rsum[k, d] += bodies.reaction[tracked[k], d]
            record_step(stats, s, row, istate, active, rebuilds, broke)
            if not _finite3(bodies.pos, bodies.quat, bodies.vel):
                return s + 1, STATUS_NONFINITE
        return n_steps, STATUS_OK
    return run_chunk3


run_chunk3 = _make_run_chunk3(None)
_RUN_CHUNKS3 = {}


def run_chunk3_for(threaded: bool):
    """The :func:`run_chunk3` variant of one thread or more (``Scene3D.step`` takes the one
    of the threads set)."""
    key = bool(threaded)
    if key not in _RUN_CHUNKS3:
        _RUN_CHUNKS3[key] = _make_run_chunk3(key)
    return _RUN_CHUNKS3[key]
