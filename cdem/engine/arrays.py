"""The engine's state arrays, allocated in the layouts of :mod:`cdem.engine.layout`."""

from __future__ import annotations

import numpy as np

from cdem.engine.layout import (
    AIX,
    AIY,
    AJX,
    AJY,
    COHESION_PARTS,
    FULL_INCIDENT,
    N_BOND_FIELDS,
    N_BOND_OUT,
    N_BPK,
    N_CLOCK,
    N_CONTACT_FIELDS,
    N_SKIP_FIELDS,
    SKIP_SEP,
    Bonds,
    Contacts,
    Pairs,
)
from cdem.engine.order import GS_BLOCK


def empty_pairs(capacity: int, n_bodies: int) -> Pairs:
    """Verlet-list arrays for ``capacity`` candidate pairs (warm-start memory).

    ``pair_skip[p]`` (columns ``SKIP_*``, ``FULL_*`` of the layout): the separation
    and the summed odometers of the two bodies (travel, rotation) when the narrow
    phase last found the pair apart (separation -inf: evaluate it), then what the last
    full polygon-polygon call left for the cached one (its largest separation,
    incident-edge margin, the summed odometers then, and its incident edge, -1: none,
    make a full call); ``odometer[b]`` = total travel and rotation of body ``b`` at
    the predicted configurations; ``prev_m[b]`` = its last predicted position and
    angle; ``watch[k]``, ``watch_gap[k]`` the step's watched pairs and the least gap
    their rows could have; ``wake[p]``, ``floor[p]`` a sleeping pair's wake-up and
    floor clocks (-inf, inf: awake; ``detect.pairs``), ``clock`` the motion clock.
    """
    skip = np.zeros((capacity, N_SKIP_FIELDS))
    skip[:, SKIP_SEP] = -np.inf
    skip[:, FULL_INCIDENT] = -1.0
    return Pairs(pairs=np.zeros((capacity, 2), np.int64),
                 pair_ref=np.full(capacity, -1, np.int64),
                 pair_npts=np.zeros(capacity, np.int64),
                 pair_feat=np.zeros((capacity, 2), np.int64),
                 pair_r=np.zeros((capacity, 2, 2)), ref_pos=np.zeros((n_bodies, 2)),
                 ref_ang=np.zeros(n_bodies), pair_skip=skip,
                 odometer=np.zeros((n_bodies, 2)), prev_m=np.zeros((n_bodies, 3)),
                 watch=np.zeros(capacity, np.int64), watch_gap=np.zeros(capacity),
                 wake=np.full(capacity, -np.inf), floor=np.full(capacity, np.inf),
                 clock=np.zeros(N_CLOCK))


def aligned_zeros(shape, alignment=64) -> np.ndarray:
    """Zeroed float64 array whose data starts on an ``alignment``-byte boundary."""
    count = int(np.prod(shape))
    raw = np.zeros(count + alignment // 8)
    offset = (-raw.ctypes.data % alignment) // 8
    return raw[offset:offset + count].reshape(shape)


def empty_contacts(capacity: int) -> Contacts:
    """Contact-row arrays for ``capacity`` contact points (rows cache-line aligned)."""
    return Contacts(cf=aligned_zeros((capacity, N_CONTACT_FIELDS)),
                    cb=np.zeros((capacity, 2), np.int64), c_pair=np.zeros(capacity, np.int64),
                    c_slot=np.zeros(capacity, np.int64), c_feat=np.zeros(capacity, np.int64),
                    c_order=np.zeros(capacity // GS_BLOCK + 4, np.int64))


def mirror_units(bb, bf):
    """The units of ``laws.cohesion.cohesive_forces_units``: (first interaction,
    count) with count 2 where interaction ``k + 1`` mirrors ``k`` exactly (same
    bodies, negated offsets, equal constants) and ``k`` starts no other unit, else 1;
    and the units' rows (the first interaction's)."""
    nb = len(bb)
    offsets = [AIX, AIY, AJX, AJY]
    rest = [c for c in range(N_BOND_FIELDS) if c not in offsets]
    mirror = np.zeros(nb, bool)  # interaction k + 1 mirrors k
    if nb > 1:
        mirror[:-1] = ((bb[:-1] == bb[1:]).all(axis=1)
                       & (bf[:-1][:, offsets] == -bf[1:][:, offsets]).all(axis=1)
                       & (bf[:-1][:, rest] == bf[1:][:, rest]).all(axis=1))
    mirror = mirror.tolist()
    units = []
    k = 0
    while k < nb:
        count = 2 if mirror[k] else 1
        units.append((k, count))
        k += count
    units = np.array(units, dtype=np.int64).reshape(-1, 2)
    return units, np.ascontiguousarray(bf[units[:, 0]])


def bond_arrays(bodies_ij: np.ndarray, rows: np.ndarray, n_bodies: int, invm: np.ndarray,
                implicit_damping: bool, state=None, events=None, bout=None) -> Bonds:
    """The :class:`~cdem.engine.layout.Bonds` of interactions ``bodies_ij[nb, 2]`` with
    constants ``rows``, and the given state (default: all alive, no event)."""
    nb = len(bodies_ij)
    bb = np.ascontiguousarray(bodies_ij, dtype=np.int64).reshape(nb, 2)
    bf = np.ascontiguousarray(rows, dtype=float).reshape(nb, N_BOND_FIELDS)
    b_state = np.zeros(nb, np.int64) if state is None else np.asarray(state, np.int64).copy()
    b_event = np.full((nb, 3), np.nan) if events is None else np.asarray(events, float).copy()
    # Each body's interactions as 2 k + side (side 1: the body is j).
    codes = np.concatenate((2 * np.arange(nb), 2 * np.arange(nb) + 1)).astype(np.int64)
    owners = np.concatenate((bb[:, 0], bb[:, 1]))
    order = np.argsort(owners, kind="stable")
    adj = codes[order]
    adj_start = np.zeros(n_bodies + 1, np.int64)
    np.add.at(adj_start, owners + 1, 1)
    adj_start = np.cumsum(adj_start)
    units, unit_rows = mirror_units(bb, bf)
    return Bonds(bb=bb, bf=bf, b_state=b_state, b_event=b_event, adj_start=adj_start, adj=adj,
                 fcoh=np.zeros((n_bodies, 3)), damp=np.zeros((n_bodies, 3)),
                 invm_eff=invm.copy() if implicit_damping else invm,
                 bpk=aligned_zeros((n_bodies, N_BPK)),
                 bout=(np.zeros((nb, N_BOND_OUT)) if bout is None
                       else np.asarray(bout, float).copy()),
                 acc=np.zeros((COHESION_PARTS, n_bodies, 3)), units=units, unit_rows=unit_rows)


def empty_pairs3(capacity: int, n_bodies: int):
    """The 3D Verlet-list arrays (:class:`~cdem.engine.layout.Pairs3D`) for ``capacity``
    pairs: the reference feature (-1 none), the warm start of up to ``MAX_PATCH`` point
    features per pair (world impulse vectors), the configuration of the last rebuild."""
    from cdem.engine.layout import MAX_PATCH, Pairs3D

    return Pairs3D(pairs=np.zeros((capacity, 2), np.int64),
                   pair_ref=np.full(capacity, -1, np.int64),
                   pair_npts=np.zeros(capacity, np.int64),
                   pair_feat=np.zeros((capacity, MAX_PATCH), np.int64),
                   pair_r=np.zeros((capacity, MAX_PATCH, 3)), ref_pos=np.zeros((n_bodies, 3)),
                   ref_quat=np.zeros((n_bodies, 4)))


def empty_contacts3(capacity: int) -> Contacts:
    """3D contact-row arrays for ``capacity`` points (rows cache-line aligned)."""
    from cdem.engine.layout import N_CONTACT3_FIELDS, Contacts3D

    return Contacts3D(cf=aligned_zeros((capacity, N_CONTACT3_FIELDS)),
                      cb=np.zeros((capacity, 2), np.int64),
                      c_pair=np.zeros(capacity, np.int64),
                      c_slot=np.zeros(capacity, np.int64), c_feat=np.zeros(capacity, np.int64),
                      c_order=np.zeros(capacity // GS_BLOCK + 4, np.int64))


def bond_arrays3(bodies_ij, rows, n_bodies: int, invm, iinv, implicit_damping: bool,
                 state=None, events=None, bout=None):
    """The :class:`~cdem.engine.layout.Bonds3D` of 3D interactions ``bodies_ij[nb, 2]`` with
    constants ``rows`` and the given state (default: all alive, no event), for bodies of
    inverse masses ``invm`` and principal inverse inertias ``iinv`` (their effective ones
    start as copies with implicit damping, else are the same arrays). Without interactions
    the force array is ``(0, 6)``: the step adds nothing."""
    from cdem.engine.layout import N_BOND3_FIELDS, N_BOND3_OUT, Bonds3D

    nb = len(bodies_ij)
    bb = np.ascontiguousarray(bodies_ij, dtype=np.int64).reshape(nb, 2)
    bf = np.ascontiguousarray(rows, dtype=float).reshape(nb, N_BOND3_FIELDS)
    rows_of = n_bodies if nb else 0
    return Bonds3D(bb=bb, bf=bf,
                   b_state=(np.zeros(nb, np.int64) if state is None
                            else np.asarray(state, np.int64).copy()),
                   b_event=(np.full((nb, 4), np.nan) if events is None
                            else np.asarray(events, float).copy()),
                   fcoh=np.zeros((rows_of, 6)),
                   bout=(np.zeros((nb, N_BOND3_OUT)) if bout is None
                         else np.asarray(bout, float).copy()),
                   acc=np.zeros((COHESION_PARTS, rows_of, 6)), bvel=np.zeros((rows_of, 6)),
                   damp=np.zeros((n_bodies if implicit_damping and nb else 0, 2)),
                   invm_eff=invm.copy() if implicit_damping and nb else invm,
                   iinv_eff=iinv.copy() if implicit_damping and nb else iinv)
