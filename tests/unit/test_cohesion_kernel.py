"""The cohesion pass's per-body sums and its on-demand state, against plain Python.

Reference: the per-interaction forces of ``tests/reference/cohesion.py`` (docs/model.md
section 5 written one interaction at a time in plain Python) summed onto the bodies
with numpy. The compiled pass sums in another order (fixed parts, FMA
contraction), so the two agree to round-off: 1e-12 relative to the largest force
(about 30 additions per body of terms of that size, each exact to 1e-16). The
compiled result must not depend on the number of threads, bit for bit.
"""

import numba
import numpy as np
import pytest

from cdem.engine import layout as L
from cdem.engine.arrays import bond_arrays
from cdem.engine.laws import cohesion as coh
from tests.reference.cohesion import interaction


def _random_bonds(seed, n_bodies=40, nb=300, mirrored=False):
    """Random interactions; ``mirrored``: most of them in mirror pairs (interaction
    ``k + 1`` the same as ``k`` with negated offsets, as bond_rows builds a pair),
    some single, in a random order."""
    rng = np.random.default_rng(seed)
    bb = rng.integers(0, n_bodies, (nb, 2))
    bb[bb[:, 0] == bb[:, 1], 1] = (bb[bb[:, 0] == bb[:, 1], 0] + 1) % n_bodies
    rows = rng.normal(size=(nb, L.N_BOND_FIELDS))
    rows[:, [L.KN, L.KT, L.CN, L.CT, L.L0]] = np.abs(
        rows[:, [L.KN, L.KT, L.CN, L.CT, L.L0]])
    rows[:, [L.DN_MAX, L.DT_MAX]] = 1e9  # nothing breaks unless a test says so
    if mirrored:
        single = rng.random(nb) < 0.2
        bb_list, row_list = [], []
        for k in range(nb):
            bb_list.append(bb[k])
            row_list.append(rows[k])
            if not single[k]:
                mirror = rows[k].copy()
                mirror[[L.AIX, L.AIY, L.AJX, L.AJY]] *= -1.0
                bb_list.append(bb[k])
                row_list.append(mirror)
        bb, rows = np.array(bb_list), np.array(row_list)
    bonds = bond_arrays(bb, rows, n_bodies, np.ones((n_bodies, 3)), False)
    bpk = bonds.bpk
    bpk[:, :2] = rng.normal(size=(n_bodies, 2)) * 3.0
    half = rng.uniform(-np.pi, np.pi, n_bodies)
    bpk[:, 2], bpk[:, 3] = np.cos(half), np.sin(half)
    bpk[:, 4:7] = rng.normal(size=(n_bodies, 3))
    return bonds


def _reference(bonds, mode):
    bb, bf, b_state, bpk = bonds.bb, bonds.bf, bonds.b_state, bonds.bpk
    force = np.zeros((bpk.shape[0], 3))
    for k in range(len(bb)):
        if b_state[k] != L.ALIVE:
            continue
        i, j = bb[k]
        r = interaction(bpk, bf, k, i, j, mode, 1.0)
        fx, fy, tqi, tqj = r[6:10]
        force[i] += (-fx, -fy, tqi)
        force[j] += (fx, fy, tqj)
    return force


def _run(bonds, mode, threads, units=False):
    """The pass the solver runs: by mirror units for the objective form (``units``),
    else per interaction."""
    bb, bf, b_state, b_event, bout = bonds.bb, bonds.bf, bonds.b_state, bonds.b_event, bonds.bout
    fcoh, bpk, acc, unit_ids, unit_rows = (bonds.fcoh, bonds.bpk, bonds.acc, bonds.units,
                                           bonds.unit_rows)
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        if units:
            broke = coh.cohesive_forces_units(bpk, bb, unit_rows, unit_ids, b_state, bout, acc,
                                              1.0, 7, b_event)
        else:
            broke = coh.cohesive_forces(bpk, bb, bf, b_state, bout, acc, mode, 1.0, 7,
                                        b_event)
    finally:
        numba.set_num_threads(old)
    coh.sum_parts(acc, fcoh)
    return broke, fcoh.copy()


@pytest.mark.parametrize("mode", [L.MODE_OBJECTIVE, L.MODE_PAPER])
def test_body_sums_match_python_and_not_the_thread_count(mode):
    one = _random_bonds(3)
    broke, f1 = _run(one, mode, 1)
    assert broke == 0
    ref = _reference(one, mode)
    np.testing.assert_allclose(f1, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # Forces are equal and opposite: the total force on the bodies vanishes.
    np.testing.assert_allclose(f1[:, :2].sum(axis=0), 0.0, atol=1e-12 * np.abs(ref).max())
    if numba.config.NUMBA_NUM_THREADS >= 2:
        two = _random_bonds(3)
        _, f2 = _run(two, mode, 2)
        np.testing.assert_array_equal(f1, f2)


@pytest.mark.parametrize("mode", [L.MODE_OBJECTIVE, L.MODE_PAPER])
def test_parallel_twin_on_any_thread_count_is_the_serial_twin_bit_for_bit(mode):
    """cohesion_step runs the paper form's parallel twin on one thread too (its serial
    twin compiles to slower code): both twins sum the same fixed parts in the same order,
    so every thread count gives the serial twin's forces, breakages, states and events
    exactly (one interaction in 7 breaks)."""
    def bonds():
        b = _random_bonds(3)
        b.bf[::7, L.DT_MAX] = 0.0  # every 7th breaks in shear (its |Delta_t| > 0)
        return b

    serial = bonds()
    broke, ref = _run(serial, mode, 1)
    assert broke > 30
    for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
        b = bonds()
        old = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            got = coh.cohesive_forces_parallel(b.bpk, b.bb, b.bf, b.b_state, b.bout, b.acc,
                                               mode, 1.0, 7, b.b_event)
        finally:
            numba.set_num_threads(old)
        coh.sum_parts(b.acc, b.fcoh)
        assert got == broke
        np.testing.assert_array_equal(b.fcoh, ref)
        np.testing.assert_array_equal(b.bout, serial.bout)
        np.testing.assert_array_equal(b.b_state, serial.b_state)
        np.testing.assert_array_equal(b.b_event, serial.b_event)


def test_breakage_removes_the_force_and_keeps_the_state_at_breakage():
    bonds = _random_bonds(4)
    bb, bf, b_state, b_event = bonds.bb, bonds.bf, bonds.b_state, bonds.b_event
    bpk, bout = bonds.bpk, bonds.bout
    # Thresholds of interactions 0..49 below their current stretch: they break now.
    ref_state = np.zeros((len(bb), L.N_BOND_OUT))
    coh.interaction_state(bpk, bb, bf, b_state, ref_state, L.MODE_OBJECTIVE, 1.0)
    bf[:50, L.DN_MAX] = ref_state[:50, L.DELTA_N] - 1.0
    broke, force = _run(bonds, L.MODE_OBJECTIVE, 1)
    assert broke == 50 and np.all(b_state[:50] != L.ALIVE) and np.all(b_state[50:] == 0)
    assert np.all(b_event[:50, 0] == 7) and np.all(np.isnan(b_event[50:, 0]))
    np.testing.assert_allclose(force, _reference(bonds, L.MODE_OBJECTIVE), rtol=0,
                               atol=1e-12 * np.abs(force).max())
    # Broken rows keep their state at breakage, with no force; the on-demand state
    # fills the alive ones with the values of the evaluation.
    np.testing.assert_array_equal(bout[:50, L.DELTA_N], ref_state[:50, L.DELTA_N])
    assert np.all(bout[:50, [L.FN, L.FT]] == 0.0)
    coh.interaction_state(bpk, bb, bf, b_state, bout, L.MODE_OBJECTIVE, 1.0)
    np.testing.assert_array_equal(bout[50:], ref_state[50:])


def test_mirror_units_match_python_breakage_and_threads():
    """The objective form's pass by mirror units (cohesive_forces_units): the same
    per-interaction forces as the reference to round-off (1e-12 of the largest
    force, as above: the units' arrangement d = D + sign E rounds differently, closer
    to exact), every mirror pair found, breakage per interaction, the on-demand state
    the same numbers as the pass, and no dependence on the thread count."""
    bonds = _random_bonds(5, mirrored=True)
    bb, bf, b_state, b_event = bonds.bb, bonds.bf, bonds.b_state, bonds.b_event
    bpk, bout, units, unit_rows = bonds.bpk, bonds.bout, bonds.units, bonds.unit_rows
    pairs = int((units[:, 1] == 2).sum())
    assert pairs == (len(bb) - len(units)) and pairs > 200, (pairs, len(units))
    assert np.array_equal(unit_rows, bf[units[:, 0]])
    broke, f1 = _run(bonds, L.MODE_OBJECTIVE, 1, units=True)
    assert broke == 0
    ref = _reference(bonds, L.MODE_OBJECTIVE)
    np.testing.assert_allclose(f1, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # Break the second interaction of 40 pairs and 10 singles through their thresholds.
    state = np.zeros((len(bb), L.N_BOND_OUT))
    coh.interaction_state_units(bpk, bb, unit_rows, units, b_state, state, 1.0)
    reference_state = np.zeros_like(state)
    for k in range(len(bb)):
        dn, dt, nx, ny, fn, ft = interaction(bpk, bf, k, *bb[k], L.MODE_OBJECTIVE, 1.0)[:6]
        reference_state[k, [L.DELTA_N, L.DELTA_T, L.FN, L.FT, L.NXC, L.NYC]] = (
            dn, dt, fn, ft, nx, ny)
    np.testing.assert_allclose(state, reference_state, rtol=0,
                               atol=1e-12 * np.abs(reference_state).max())
    chosen = np.concatenate((units[units[:, 1] == 2][:40, 0] + 1,
                             units[units[:, 1] == 1][:10, 0]))
    rows = np.searchsorted(units[:, 0], chosen, side="right") - 1
    unit_rows[rows, L.DT_MAX] = np.abs(state[chosen, L.DELTA_T]) * (1 - 1e-9)
    # a unit's threshold is its pair's: its other interaction breaks too if its own
    # shear is as large; count what must break from the state
    k_all = np.concatenate([np.arange(units[q, 0], units[q, 0] + units[q, 1]) for q in rows])
    q_all = np.concatenate([np.full(units[q, 1], q) for q in rows])
    expected = np.unique(k_all[np.abs(state[k_all, L.DELTA_T])
                               > unit_rows[q_all, L.DT_MAX]])
    assert set(chosen) <= set(expected)
    broke, force = _run(bonds, L.MODE_OBJECTIVE, 1, units=True)
    assert broke == len(expected)
    assert set(np.flatnonzero(b_state != L.ALIVE)) == set(expected)
    assert np.all(b_state[expected] == L.BROKEN_SHEAR) and np.all(b_event[expected, 0] == 7)
    np.testing.assert_array_equal(bout[expected, L.DELTA_T], state[expected, L.DELTA_T])
    ref = _reference(bonds, L.MODE_OBJECTIVE)  # the alive ones only
    np.testing.assert_allclose(force, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    if numba.config.NUMBA_NUM_THREADS >= 2:
        fresh = _random_bonds(5, mirrored=True)
        _, g1 = _run(fresh, L.MODE_OBJECTIVE, 1, units=True)
        fresh = _random_bonds(5, mirrored=True)
        _, g2 = _run(fresh, L.MODE_OBJECTIVE, 2, units=True)
        np.testing.assert_array_equal(g1, g2)
