"""The per-body gather of the cohesive forces against a plain numpy sum."""

import numpy as np

from cdem.kernels.cohesion import FX, FY, TQI, TQJ, gather_body_forces
from cdem.state import bond_arrays


def test_gather_matches_numpy_sum_in_the_same_order():
    rng = np.random.default_rng(3)
    n_bodies, nb = 40, 300
    bb = rng.integers(0, n_bodies, (nb, 2))
    bb[bb[:, 0] == bb[:, 1], 1] = (bb[bb[:, 0] == bb[:, 1], 0] + 1) % n_bodies
    bonds = bond_arrays(bb, np.zeros((nb, 17)), n_bodies, np.ones((n_bodies, 3)), False)
    adj_start, adj = bonds[4], bonds[5]
    fout = rng.normal(size=(nb, 4))
    fout[rng.random(nb) < 0.2] = 0.0  # broken interactions have zero rows
    force = np.zeros((n_bodies, 3))
    gather_body_forces(adj_start, adj, fout, force)
    # Same summation order as adj (each body: the interactions where it is i, then j),
    # so the result is exact, not merely close.
    expected = np.zeros((n_bodies, 3))
    for b in range(n_bodies):
        for code in adj[adj_start[b]:adj_start[b + 1]]:
            k, side = code >> 1, code & 1
            sign = 1.0 if side else -1.0
            expected[b, 0] += sign * fout[k, FX]
            expected[b, 1] += sign * fout[k, FY]
            expected[b, 2] += fout[k, TQJ if side else TQI]
    np.testing.assert_array_equal(force, expected)
    # And the physics: every interaction's force appears once on j and once, opposite, on i.
    np.testing.assert_allclose(force[:, :2].sum(axis=0), 0.0, atol=1e-12)
