"""The linear stiffness of cdem.analysis.linear against the engine's own cohesion law.

Reference: the engine's force of one interaction (``laws.cohesion._interaction``, both
displacement laws), differentiated by central differences about the bonded state. The
law's force is the gradient of its energy, so its Jacobian there is the stiffness the
linear model assembles from the derivation in docs/model-choices.md. Tolerance: central
differences with step 1e-6 leave an error of order (1e-6)^2 times the third derivative
plus rounding 1e-16 / 1e-6 relative, so 1e-7 of the largest entry is ample and still
fails on any wrong term (each is of order 0.1-1 of the largest).
"""

import numpy as np
import pytest
from scipy.spatial import Delaunay

from cdem.analysis.linear import LinearSample, stiffness, uniaxial_modulus
from cdem.engine.laws.cohesion import CohesionParams, _interaction, bond_rows, pack_bodies
from cdem.engine.layout import AIX, AIY, KN, KT, L0, MODE_OBJECTIVE, MODE_PAPER, N0X, N0Y

XI, XJ = np.array([0.1, -0.2]), np.array([1.25, 0.35])
THI, THJ = 0.3, -0.7
RI, RJ = 0.5, 0.42


def _rows(R_over_r):
    return bond_rows(XI[None], XJ[None], np.array([THI]), np.array([THJ]), np.array([RI]),
                     np.array([RJ]), np.array([0.5]), np.array([min(RI, RJ)]),
                     CohesionParams(R_over_r=R_over_r, E=1.0, nu=0.25, sigma_r=5e-3,
                                    damping_ratio=0.0, sigma_r_t=2e-3, n_pts=2))


def _forces(rows, q, mode):
    """Generalised force (f_i, torque_i, f_j, torque_j) of both interactions at q (the
    paste section is the diameter rule's, independent of R, so R/r = 0 keeps its bond)."""
    pos = np.array([[q[0], q[1]], [q[3], q[4]]])
    ang = np.array([q[2], q[5]])
    bpk = np.zeros((2, 8))
    pack_bodies(pos, ang, np.zeros((2, 3)), bpk)
    bb = np.array([[0, 1], [0, 1]])
    out = np.zeros(6)
    for k in range(2):
        _, _, _, _, _, _, fx, fy, tqi, tqj, _, _ = _interaction(bpk, rows, k, bb[k, 0],
                                                                bb[k, 1], mode, 0.0)
        out += [-fx, -fy, tqi, fx, fy, tqj]
    return out


def _linear_sample(rows):
    c, s = np.cos(THI), np.sin(THI)
    ax = c * rows[:, AIX] - s * rows[:, AIY]
    ay = s * rows[:, AIX] + c * rows[:, AIY]
    n0 = np.column_stack((rows[:, N0X], rows[:, N0Y]))
    sR = ax * -n0[:, 1] + ay * n0[:, 0]
    return LinearSample(pos=np.array([XI, XJ]), bb=np.array([[0, 1], [0, 1]]), sR=sR, n0=n0,
                        l0=rows[:, L0], kn=rows[:, KN], kt=rows[:, KT],
                        bottom=np.zeros(0, np.int64), top=np.zeros(0, np.int64),
                        box=(0, 0, 1, 1), contacts=(np.zeros(0, np.int64),) * 2
                        + (np.zeros(0),) * 5)


@pytest.mark.parametrize("law,mode", [("paper", MODE_PAPER), ("objective", MODE_OBJECTIVE)])
@pytest.mark.parametrize("R_over_r", [0.0, 0.5, 1.0, 2.0])
def test_pair_stiffness_is_the_engine_law_linearised(law, mode, R_over_r):
    rows = _rows(R_over_r)
    q0 = np.array([XI[0], XI[1], THI, XJ[0], XJ[1], THJ])
    eps = 1e-6
    fd = np.zeros((6, 6))
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = eps
        fd[:, k] = -(_forces(rows, q0 + dq, mode) - _forces(rows, q0 - dq, mode)) / (2 * eps)
    # The linear sample's sR is taken at R/r = 1 and scaled: build it at R/r = 1.
    K, _ = stiffness(_linear_sample(_rows(1.0)), R_over_r, law)
    K = K.toarray()
    assert np.abs(K - fd).max() <= 1e-7 * np.abs(fd).max()


def test_the_papers_law_leaves_rotations_out_of_the_network_modulus():
    """With the paper's law, R enters only the relative-rotation (bending) term, which no
    translation of the centres excites (docs/model-choices.md): on a bonded network
    without contacts the platen test's modulus does not depend on R/r at all (to the
    solver's rounding), while the objective law's does, through the mean rotation in the
    shear."""
    rng = np.random.default_rng(3)
    side = 6
    pts = np.array([(x + 0.5 * (y % 2), y * np.sqrt(3) / 2) for y in range(side)
                    for x in range(side)], float)
    pts += rng.uniform(-0.08, 0.08, pts.shape)
    tri = Delaunay(pts)
    edges = {tuple(sorted((a, b))) for simplex in tri.simplices for a, b in
             ((simplex[0], simplex[1]), (simplex[1], simplex[2]), (simplex[0], simplex[2]))}
    pairs = np.array(sorted(e for e in edges if np.linalg.norm(pts[e[0]] - pts[e[1]]) < 1.3))
    r = np.full(len(pts), 0.45)
    rows = bond_rows(pts[pairs[:, 0]], pts[pairs[:, 1]], np.zeros(len(pairs)),
                     np.zeros(len(pairs)), r[pairs[:, 0]], r[pairs[:, 1]],
                     np.full(len(pairs), 0.5), np.full(len(pairs), 0.45),
                     CohesionParams(R_over_r=1.0, E=1.0, nu=0.25, sigma_r=5e-3, damping_ratio=1.0,
                                    sigma_r_t=2e-3, n_pts=2))
    n0 = np.column_stack((rows[:, N0X], rows[:, N0Y]))
    sR = rows[:, AIX] * -n0[:, 1] + rows[:, AIY] * n0[:, 0]
    y = pts[:, 1]
    s = LinearSample(pos=pts, bb=np.repeat(pairs, 2, axis=0), sR=sR, n0=n0, l0=rows[:, L0],
                     kn=rows[:, KN], kt=rows[:, KT], bottom=np.flatnonzero(y < 0.2),
                     top=np.flatnonzero(y > y.max() - 0.2),
                     box=(pts[:, 0].min(), y.min(), pts[:, 0].max(), y.max()),
                     contacts=(np.zeros(0, np.int64),) * 2 + (np.zeros(0),) * 5)
    paper = [uniaxial_modulus(s, stiffness(s, rr, "paper")[0])[0] for rr in (0.0, 1.0, 3.0)]
    objective = [uniaxial_modulus(s, stiffness(s, rr, "objective")[0])[0]
                 for rr in (0.0, 1.0, 3.0)]
    assert max(paper) - min(paper) <= 1e-9 * paper[0]
    assert objective[0] < objective[1] < objective[2] < paper[0]
