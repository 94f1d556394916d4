"""Bad input to Scene.bond / bond_delaunay and the bonds' parameters: ValueError naming
the argument."""

import pytest

from cdem import Scene
from cdem.engine.laws.cohesion import CohesionParams
from cdem.prep.network import bond_delaunay


def _pair():
    scene = Scene(dt=0.01)
    a = scene.add_disc(0.5, position=(0.0, 0.0))
    b = scene.add_disc(0.5, position=(1.2, 0.0))
    return scene, a, b


@pytest.mark.parametrize("kwargs, message", [
    ({"R_over_r": -0.1}, r"^R_over_r: must be >= 0 \(got -0.1\)"),
    ({"E": 0.0}, r"^E: must be > 0 \(got 0.0\)"),
    ({"E": -1.0}, r"^E: must be > 0"),
    ({"nu": 0.5}, r"^nu: must be in \(-1, 0.5\) \(got 0.5\)"),
    ({"nu": -1.0}, r"^nu: must be in \(-1, 0.5\)"),
    ({"nu": float("nan")}, r"^nu: must be finite"),
    ({"sigma_r": 0.0}, r"^sigma_r: must be > 0"),
    ({"sigma_r_t": -1e-3}, r"^sigma_r_t: must be > 0"),
    ({"damping_ratio": -1.0}, r"^damping_ratio: must be >= 0"),
    ({"n_pts": 3}, r"^n_pts: must be 1 or 2 in 2D"),
    ({"n_pts": 1.5}, r"^n_pts: must be 1 or 2 in 2D"),
])
def test_bad_cohesion_parameters_are_refused_when_declared(kwargs, message):
    with pytest.raises(ValueError, match=message):
        CohesionParams(**kwargs)


def test_bad_section_or_parameters_add_nothing():
    scene, a, b = _pair()
    with pytest.raises(ValueError, match=r"^section: must be > 0"):
        scene.bond(a, b, section=0.0)
    with pytest.raises(ValueError, match=r"^cohesion: expected a CohesionParams"):
        scene.bond(a, b, {"E": 1.0})
    assert scene.n_interactions == 0  # nothing half-added


def test_bond_to_itself_and_unknown_body():
    scene, a, b = _pair()
    with pytest.raises(ValueError, match=r"^body_j: a body cannot be bonded to itself"):
        scene.bond(a, a)
    with pytest.raises(ValueError, match=r"^body: no body with index 9"):
        scene.bond(a, 9)


def test_delaunay_coordination_out_of_range():
    """z above the network's own coordination, or below 0, is refused."""
    scene = Scene(dt=0.01)
    for k in range(30):
        scene.add_disc(0.4, position=(k % 6, k // 6))
    with pytest.raises(ValueError, match=r"^z: must be between 0 and"):
        bond_delaunay(scene, z=7.0)
    with pytest.raises(ValueError, match=r"^z: must be between 0 and"):
        bond_delaunay(scene, z=-1.0)
    assert scene.n_interactions == 0
    stats = bond_delaunay(scene, z=3.0, seed=1)
    assert abs(stats["z"] - 3.0) <= 2.0 / 30
    assert scene.n_interactions == 2 * stats["n_after_reduction"]


def test_bonds_and_breakage_log_columns():
    """A pulled pair breaks in tension at Delta_n = l0 sigma_r / E; the log says so."""
    scene = Scene(dt=0.01)
    a = scene.add_disc(0.5, position=(0.0, 0.0), driven=True)
    b = scene.add_disc(0.5, position=(1.2, 0.0), driven=True, velocity=(0.01, 0.0))
    scene.bond(a, b, CohesionParams(sigma_r=5e-3, damping_ratio=0.0))
    assert list(scene.bonds().columns) == ["body_i", "body_j", "point", "alive", "delta_n",
                                           "delta_t", "fn", "ft", "nx", "ny", "fx", "fy"]
    # Delta_n at q_m of step s: 0.01 * dt * (s + 1/2); threshold 1.2 * 5e-3 = 6e-3.
    scene.step(100)
    log = scene.breakages()
    assert len(log) == 2 and set(log["mode"]) == {"tension"}
    assert (log["step"] == 60).all()  # first s with 1e-4 (s + 1/2) > 6e-3
    assert not scene.bonds()["alive"].any()


def test_blow_up_raises_runtime_error_with_step_and_body():
    """dt far beyond critical_dt: the run stops with a RuntimeError naming the step and
    a body, and the steps done are counted (no ValueError from the broad phase)."""
    scene = Scene(dt=0.4, bond_damping="explicit")
    discs = [scene.add_disc(0.5, position=(1.05 * k, 0.0), velocity=(0.0, 0.01 * k))
             for k in range(3)]
    unbreakable = CohesionParams(sigma_r=1e300)  # breakage must not hide the blow-up
    scene.bond(discs[0], discs[1], unbreakable)
    scene.bond(discs[1], discs[2], unbreakable)
    assert scene.dt > 1.3 * scene.critical_dt("explicit")
    with pytest.warns(RuntimeWarning, match=r"^dt = 0.4 exceeds the predicted critical step"):
        with pytest.raises(RuntimeError, match=r"^instability at step \d+ .*body \d+ has a non-"):
            scene.step(100_000)
    assert 0 < scene.n_steps < 100_000


def test_auto_damping_picks_explicit_within_its_limit_and_implicit_beyond():
    """``auto``: explicit when dt is within the predicted explicit limit, else implicit
    (recorded in ``bond_damping_used``); no warning when the treatment is stable."""
    import warnings

    for dt, expected in ((0.01, "explicit"), (0.5, "implicit")):
        scene = Scene(dt=dt)
        a = scene.add_disc(0.5, position=(0.0, 0.0))
        b = scene.add_disc(0.5, position=(1.05, 0.0))
        scene.bond(a, b)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            scene.step(10)
        assert scene.bond_damping_used == expected


def test_a_pair_is_bonded_once_unless_replaced():
    scene, a, b = _pair()
    c = scene.add_disc(0.5, position=(0.6, 1.0))
    scene.bond(a, b)
    scene.bond(b, c, CohesionParams(n_pts=1))
    for again in (lambda: scene.bond(b, a), lambda: scene.bond_pairs([[a, c], [a, b]]),
                  lambda: bond_delaunay(scene)):
        with pytest.raises(ValueError, match=r"^pairs: bodies 0 and 1 are bonded already"):
            again()
        assert scene.n_interactions == 3  # nothing added
    with pytest.raises(ValueError, match=r"^pairs: a pair is listed twice"):
        scene.bond_pairs([[a, c], [c, a]])
    # replace: the pair's two interactions go, the later one moves down, new ones last
    new = scene.bond(b, a, CohesionParams(sigma_r=1e-2, n_pts=1), replace=True)
    assert list(new) == [1]
    assert [tuple(p) for p in scene.bond_bodies] == [(b, c), (b, a)]
    scene.step(1)  # the network compiles and steps
    assert scene.bonds().alive.all()


def test_the_constants_one_by_one_as_before_issue_25():
    """``Scene.bond(i, j, E=..., ...)`` (the keywords of the scene before CohesionParams)
    bonds as the CohesionParams of the same constants; not both, no unknown keyword, each
    constant checked as CohesionParams checks it."""
    by_params, a, b = _pair()
    by_params.bond(a, b, CohesionParams(E=2.0, nu=0.2, sigma_r=1e-2, n_pts=1),
                   section=0.5)
    by_keywords, a, b = _pair()
    by_keywords.bond(a, b, E=2.0, nu=0.2, sigma_r=1e-2, n_pts=1, section=0.5)
    assert by_keywords.bonds().equals(by_params.bonds())
    pairs, a, b = _pair()
    pairs.bond_pairs([[a, b]], E=2.0, nu=0.2, sigma_r=1e-2, n_pts=1, section=[0.5])
    assert pairs.bonds().equals(by_params.bonds())
    scene, a, b = _pair()
    with pytest.raises(ValueError, match=r"^cohesion: give a CohesionParams or its"):
        scene.bond(a, b, CohesionParams(), E=2.0)
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'young'"):
        scene.bond(a, b, young=2.0)
    with pytest.raises(ValueError, match=r"^nu: must be in \(-1, 0.5\)"):
        scene.bond_pairs([[a, b]], nu=0.5)
    assert scene.n_interactions == 0
