"""The time loop: Moreau-Jean steps run in compiled chunks.

One step (docs/model.md section 3), as :func:`run_chunk` runs it::

    q_m    = q_n + (1 - theta) h v_n                  predict        (predict)
    F_coh  = cohesive forces at q_m with v_n; breakage              (laws.cohesion)
    world vertices and normals at q_m                                 (detect)
    if a body moved more than skin / 2 since the last list: rebuild the
        Verlet list of candidate pairs (cell list), carry the warm start over
    narrow phase at q_m on every candidate pair -> contact rows with
        gap, normal, lever arms, feature id, warm-start impulse, target
    shuffle the row blocks (seeded) -> Gauss-Seidel order
    v_free = v_n + h M^-1 (F_ext + F_coh)                             (solve)
    v      = v_free + M^-1 H r_warm                   warm start
    Gauss-Seidel sweeps until the relative impulse change < tol
    Coulomb projection residual at the final velocities
    watched pairs that could close at v: rows, solve again  (solve.settle_watch)
    q_{n+1} = q_m + theta h v_{n+1}                                   (update)
    store impulses per pair feature, reactions per body

Python sees the state only between chunks. The state is the named tuple
:class:`cdem.engine.layout.Engine` of the groups of :mod:`cdem.engine.layout`.
"""

import numpy as np
from numba import njit

from cdem.engine.detect import DETECTS, detect
from cdem.engine.laws.cohesion import COHESION_STEPS, cohesion_step
from cdem.engine.layout import (
    I_LAZY_WORLD,
    I_NARROW_SKIP,
    I_SLEEP,
    I_THREADS,
    NX,
    NY,
    P_DT,
    P_THETA,
    RIN,
    RIT,
    RJN,
    RJT,
    RN,
    RT,
    S_NCONTACTS,
    S_NPAIRS,
    S_REBUILDS,
    S_STEP,
    S_WATCH_ROWS,
    ST_ACTIVE,
    ST_BROKEN,
    ST_CHANGE,
    ST_ITER,
    ST_PAIRS,
    ST_REBUILT,
    ST_RESIDUAL,
    ST_ROWS,
    STATUS_NONFINITE,
    STATUS_OK,
)
from cdem.engine.solve import SETTLE_WATCHES, SOLVES, settle_watch, solve

# A state value beyond this magnitude counts as a blow-up (stops the run before the
# broad phase meets overflowing coordinates).
RUNAWAY = 1e100


@njit(cache=True)
def predict(pos, ang, vel, h, theta, pos_m, ang_m):
    c = (1.0 - theta) * h
    for b in range(pos.shape[0]):
        pos_m[b, 0] = pos[b, 0] + c * vel[b, 0]
        pos_m[b, 1] = pos[b, 1] + c * vel[b, 1]
        ang_m[b] = ang[b] + c * vel[b, 2]


@njit(cache=True)
def update(bodies, pairs_state, contacts, bonds, fparams, istate, pos_m, ang_m):
    """New configuration, per-pair impulse memory and reactions (contacts + bonds)."""
    pos = bodies.pos
    ang = bodies.ang
    vel = bodies.vel
    reaction = bodies.reaction
    pair_npts = pairs_state.pair_npts
    pair_feat = pairs_state.pair_feat
    pair_r = pairs_state.pair_r
    cf = contacts.cf
    cb = contacts.cb
    c_pair = contacts.c_pair
    c_slot = contacts.c_slot
    c_feat = contacts.c_feat
    h = fparams[P_DT]
    c = fparams[P_THETA] * h
    for b in range(pos.shape[0]):
        pos[b, 0] = pos_m[b, 0] + c * vel[b, 0]
        pos[b, 1] = pos_m[b, 1] + c * vel[b, 1]
        ang[b] = ang_m[b] + c * vel[b, 2]
    fcoh = bonds.fcoh
    for b in range(pos.shape[0]):  # a loop, not an array copy (no shape-error path to compile)
        for d in range(3):
            reaction[b, d] = fcoh[b, d]
    active = 0
    nc = istate[S_NCONTACTS]
    for k in range(nc):
        p = c_pair[k]
        s = c_slot[k]
        rn = cf[k, RN]
        rt = cf[k, RT]
        pair_feat[p, s] = c_feat[k]
        pair_r[p, s, 0] = rn
        pair_r[p, s, 1] = rt
        if s + 1 > pair_npts[p]:
            pair_npts[p] = s + 1
        if rn > 0.0:
            active += 1
            nx = cf[k, NX]
            ny = cf[k, NY]
            fx = (rn * nx - rt * ny) / h
            fy = (rn * ny + rt * nx) / h
            i = cb[k, 0]
            j = cb[k, 1]
            reaction[j, 0] += fx
            reaction[j, 1] += fy
            reaction[j, 2] += (rn * cf[k, RJN] + rt * cf[k, RJT]) / h
            reaction[i, 0] -= fx
            reaction[i, 1] -= fy
            reaction[i, 2] -= (rn * cf[k, RIN] + rt * cf[k, RIT]) / h
    return active


@njit(cache=True, inline="always")
def record_step(stats, s, row, istate, active, rebuilds, broke):
    """Row ``s`` of a chunk's statistics (``layout.STAT_NAMES``): the solver's row (sweeps,
    relative change, residual), the contact rows, the active contacts, the candidate
    pairs, whether the pair list was rebuilt (``rebuilds``: the count before the step)
    and the interactions broken. The 2D and 3D loops share it."""
    stats[s, ST_ITER] = row[0]
    stats[s, ST_CHANGE] = row[1]
    stats[s, ST_RESIDUAL] = row[2]
    stats[s, ST_ROWS] = istate[S_NCONTACTS]
    stats[s, ST_ACTIVE] = active
    stats[s, ST_PAIRS] = istate[S_NPAIRS]
    stats[s, ST_REBUILT] = istate[S_REBUILDS] - rebuilds
    stats[s, ST_BROKEN] = broke


@njit(cache=True)
def _finite(pos, ang, vel):
    """False once any state value is non-finite or beyond ``RUNAWAY`` (a blow-up)."""
    for b in range(pos.shape[0]):
        for x in (pos[b, 0], pos[b, 1], ang[b], vel[b, 0], vel[b, 1], vel[b, 2]):
            if not abs(x) < RUNAWAY:
                return False
    return True


# The kernels run_chunk's variants call, each a global name: a variant captures only
# integers and picks its kernels in branches on them, which numba prunes before typing
# (a variant compiles only the kernels it calls). Not the kernels themselves: numba keys
# a closure's cache on what it captures, pickled, and a kernel pickles with a uuid of its
# process, so a variant capturing kernels compiled again in every process. Not a tuple of
# kernels indexed by the integer either: numba then calls them through first-class
# function pointers, which its cache keeps from the process that compiled them (wrong
# kernels called in the next process: a sweep's runs gave other numbers than main's).
_COHESION_1 = COHESION_STEPS[False, False]
_COHESION_2 = COHESION_STEPS[False, True]
_COHESION_3 = COHESION_STEPS[True, False]
_COHESION_4 = COHESION_STEPS[True, True]
_DETECT_1 = DETECTS[False]
_DETECT_2 = DETECTS[True]
_SOLVE_1 = SOLVES[False, False]
_SOLVE_2 = SOLVES[False, True]
_SOLVE_3 = SOLVES[True, False]
_SOLVE_4 = SOLVES[True, True]
_SETTLE_1 = SETTLE_WATCHES[False, False]
_SETTLE_2 = SETTLE_WATCHES[False, True]
_SETTLE_3 = SETTLE_WATCHES[True, False]
_SETTLE_4 = SETTLE_WATCHES[True, True]


def _make_run_chunk(threaded, relaxed, objective):
    """:func:`run_chunk` for one thread or more (``threaded``), plain or relaxed
    Gauss-Seidel (``relaxed``) and the objective or the paper's relative displacement
    (``objective``), each a constant: only the kernels these name compile (a
    single-threaded objective run compiles no parallel kernel, no relaxed sweep and no
    paper-form pass). None: chosen at each step from ``iparams`` and ``fparams`` (every
    kernel compiles)."""
    if threaded is None or relaxed is None or objective is None:
        kc = kd = ks = 0
    else:
        kc = 1 + 2 * int(threaded) + int(objective)
        kd = 1 + int(threaded)
        ks = 1 + 2 * int(threaded) + int(relaxed)

    @njit(cache=True)
    def run_chunk(n_steps, engine, stats, tracked, rsum):
        """Run up to ``n_steps`` steps of the :class:`~cdem.engine.layout.Engine` state;
        returns (steps done, status).

        ``rsum[k]`` adds the reaction of body ``tracked[k]`` at every step done (for the
        mean force on a platen over a recording interval; empty arrays track nothing).

        Stops early with STATUS_PAIR_OVERFLOW (the step is not done; grow the pair
        arrays and call again) or STATUS_NONFINITE (after the step whose state
        became non-finite).

        ``stats[s]`` receives the step's iterations, relative impulse change,
        Coulomb residual, contact rows, active contacts, candidate pairs, whether
        the pair list was rebuilt and the interactions broken (``layout.STAT_NAMES``).
        """
        bodies = engine.bodies
        shapes = engine.shapes
        pairs_state = engine.pairs
        contacts = engine.contacts
        bonds = engine.bonds
        fparams = engine.fparams
        iparams = engine.iparams
        istate = engine.istate
        pos_m = engine.pos_m
        ang_m = engine.ang_m
        pos = bodies.pos
        ang = bodies.ang
        vel = bodies.vel
        h = fparams[P_DT]
        theta = fparams[P_THETA]
        row = np.empty(3)
        for s in range(n_steps):
            predict(pos, ang, vel, h, theta, pos_m, ang_m)
            rebuilds = istate[S_REBUILDS]
            invm = bodies.invm
            if kc == 1:
                broke = _COHESION_1(bonds, invm, fparams, iparams, istate, pos_m, ang_m, vel)
            elif kc == 2:
                broke = _COHESION_2(bonds, invm, fparams, iparams, istate, pos_m, ang_m, vel)
            elif kc == 3:
                broke = _COHESION_3(bonds, invm, fparams, iparams, istate, pos_m, ang_m, vel)
            elif kc == 4:
                broke = _COHESION_4(bonds, invm, fparams, iparams, istate, pos_m, ang_m, vel)
            else:
                broke = cohesion_step(bonds, invm, fparams, iparams, istate, pos_m, ang_m, vel)
            skip = iparams[I_NARROW_SKIP]
            threads = iparams[I_THREADS]
            sleep = iparams[I_SLEEP]
            lazy = iparams[I_LAZY_WORLD]
            mu = engine.mu
            e = engine.e
            if kd == 1:
                status = _DETECT_1(bodies, shapes, pairs_state, contacts, mu, e, fparams, istate,
                                   pos_m, ang_m, skip, threads, sleep, lazy)
            elif kd == 2:
                status = _DETECT_2(bodies, shapes, pairs_state, contacts, mu, e, fparams, istate,
                                   pos_m, ang_m, skip, threads, sleep, lazy)
            else:
                status = detect(bodies, shapes, pairs_state, contacts, mu, e, fparams, istate,
                                pos_m, ang_m, skip, threads, sleep, lazy)
            if status != STATUS_OK:
                return s, status
            if ks == 1:
                _SOLVE_1(bodies, contacts, bonds, fparams, iparams, istate, row)
                watched = _SETTLE_1(bodies, shapes, pairs_state, contacts, bonds, mu, e, fparams,
                                    iparams, istate, pos_m, ang_m, row)
            elif ks == 2:
                _SOLVE_2(bodies, contacts, bonds, fparams, iparams, istate, row)
                watched = _SETTLE_2(bodies, shapes, pairs_state, contacts, bonds, mu, e, fparams,
                                    iparams, istate, pos_m, ang_m, row)
            elif ks == 3:
                _SOLVE_3(bodies, contacts, bonds, fparams, iparams, istate, row)
                watched = _SETTLE_3(bodies, shapes, pairs_state, contacts, bonds, mu, e, fparams,
                                    iparams, istate, pos_m, ang_m, row)
            elif ks == 4:
                _SOLVE_4(bodies, contacts, bonds, fparams, iparams, istate, row)
                watched = _SETTLE_4(bodies, shapes, pairs_state, contacts, bonds, mu, e, fparams,
                                    iparams, istate, pos_m, ang_m, row)
            else:
                solve(bodies, contacts, bonds, fparams, iparams, istate, row)
                watched = settle_watch(bodies, shapes, pairs_state, contacts, bonds, mu, e,
                                       fparams, iparams, istate, pos_m, ang_m, row)
            istate[S_WATCH_ROWS] += watched
            active = update(bodies, pairs_state, contacts, bonds, fparams, istate, pos_m, ang_m)
            istate[S_STEP] += 1
            reaction = bodies.reaction
            for k in range(tracked.shape[0]):
                for d in range(3):
                    rsum[k, d] += reaction[tracked[k], d]
            record_step(stats, s, row, istate, active, rebuilds, broke)
            if not _finite(pos, ang, vel):
                return s + 1, STATUS_NONFINITE
        return n_steps, STATUS_OK
    return run_chunk


run_chunk = _make_run_chunk(None, None, None)
_RUN_CHUNKS = {}


def run_chunk_for(threaded: bool, relaxed: bool, objective: bool):
    """The :func:`run_chunk` variant of one thread or more, plain or relaxed sweeps and
    the objective or the paper's form (``Scene.step`` takes the one its parameters
    ask for)."""
    key = (bool(threaded), bool(relaxed), bool(objective))
    if key not in _RUN_CHUNKS:
        _RUN_CHUNKS[key] = _make_run_chunk(*key)
    return _RUN_CHUNKS[key]


def kernels_state() -> str:
    """Where the :func:`run_chunk` a scene of this process steps with by default (the
    threads set, plain sweeps, the objective form) stands: ``"compiled"`` (compiled here,
    the cache missing or stale), ``"loaded"`` (loaded from numba's cache), ``"cached"``
    (not called yet; the cache holds an index for it: the first call loads it, or
    recompiles it if the source changed) or ``"compile"`` (not called yet, no cache)."""
    from pathlib import Path

    import numba

    chunk = run_chunk_for(numba.get_num_threads() > 1, False, True)
    if chunk.signatures:
        return "compiled" if chunk.stats.cache_misses else "loaded"
    module = __name__.rsplit(".", 1)[-1]
    index = Path(chunk.stats.cache_path).glob(f"{module}._make_run_chunk.locals.run_chunk-*.nbi")
    return "cached" if any(index) else "compile"
