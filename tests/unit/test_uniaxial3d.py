"""The first 3D sample and compression (cdem.prep.packing3d, cdem.experiments.uniaxial3d;
docs/model.md section 11.2), on small samples: what a run must hold whatever its size."""

from __future__ import annotations

import numpy as np
import pytest

from cdem.engine.laws.cohesion import CohesionParams
from cdem.errors import PackingError
from cdem.experiments.uniaxial3d import compress3d
from cdem.prep.packing3d import END_DEPTH, SPHERE_JAMMING, pack_grains, pack_spheres


@pytest.fixture(scope="module")
def packed():
    return pack_spheres(120, 0.52, aspect_ratio=1.5, seed=3)


def test_the_sample_has_its_phi_and_stays_in_its_box(packed):
    s = packed.stats
    assert packed.phi == pytest.approx(0.52, rel=1e-12)        # of the box W x W x H
    assert s["deposit_phi"] < 0.52 and s["final_overlap"] < 0.02
    w, h = packed.box[3], packed.box[5]
    assert h / w == pytest.approx(1.5, rel=1e-12)
    lo = packed.positions - packed.radii[:, None]
    hi = packed.positions + packed.radii[:, None]
    tol = 0.02   # the overlap allowed with walls and platen
    assert (lo > -tol).all() and (hi[:, :2] < w + tol).all() and (hi[:, 2] < h + tol).all()
    assert abs(packed.radii.mean() * 2.0 - 1.0) < 1e-12         # mean diameter 1


def test_the_end_grains_rest_on_the_platens(packed):
    """The spheres within END_DEPTH of the floor or the lid are seated on it (the ends'
    stage), as 2D's cut grains rest on their platens, save those that would rest on
    another grain or touch one (held back where they were): the seated ones touch their
    platen, and they are most of those near the ends (here 30 of 40; on a
    1000-sphere sample 51 of 63 and 55 of 55). Unseated, 3 % and 5 % of those of that
    sample touched (docs/model.md section 11.2): with the stage off, fewer than half here."""
    h = packed.box[5]
    z, r = packed.positions[:, 2], packed.radii
    near = (z - r < END_DEPTH) | (z + r > h - END_DEPTH)
    touching = (z - r < 1e-9) | (z + r > h - 1e-9)
    s = packed.stats
    assert s["end_grains_seated"] + s["end_grains_held"] == near.sum() and s["end_seat_settled"]
    assert s["end_grains_seated"] >= 0.6 * near.sum() and s["end_overlap"] < 0.02
    # the same packing without the stage is the same up to it: the grains it moved are
    # the seated ones, and each of them touches its platen
    bare = pack_spheres(120, 0.52, aspect_ratio=1.5, seed=3, end_depth=0.0)
    moved = np.flatnonzero((bare.positions != packed.positions).any(axis=1))
    assert len(moved) == s["end_grains_seated"] and touching[moved].all()
    zb, rb = bare.positions[:, 2], bare.radii
    assert ((zb - rb < 1e-3) | (zb + rb > h - 1e-3)).sum() < 0.5 * s["end_grains_seated"]


def test_a_grain_within_a_cut_slab_is_a_packing_error_naming_the_seed():
    """The polyhedra's ends are cut flat at ``cut`` above the floor and below the lid; a
    grain lying wholly in such a slab (here a cube of side 0.1 resting on the floor under
    a cut of 0.2) would be cut to nothing: a PackingError naming packing.seed and its
    value, carrying the target phi, not a bare exception."""
    from cdem.geometry3d import cube
    from cdem.prep.packing3d import _cut_ends

    small = 0.1 * cube()
    big = cube()
    pos = np.array([[0.5, 0.5, 0.05], [2.0, 0.5, 1.5]])
    with pytest.raises(PackingError, match=r"packing\.seed: grain 0 .*\(got 7\)") as err:
        _cut_ends(pos, [small, big], 3.0, 0.2, phi=0.56, seed=7)
    assert err.value.phi == 0.56
    new, _, n_cut = _cut_ends(pos[1:], [big], 3.0, 0.2)   # the big one crosses no plane
    assert n_cut == 0 and new[0, 2] == pytest.approx(1.3)


def test_bad_3d_packing_input_is_refused():
    with pytest.raises(ValueError, match="beyond the 3D jamming fraction of spheres"):
        pack_spheres(100, SPHERE_JAMMING + 0.01)
    with pytest.raises(ValueError, match="packing.n_particles"):
        pack_spheres(3, 0.5)
    with pytest.raises(PackingError, match="below the deposit's"):
        pack_spheres(100, 0.2)


def test_a_compression_loads_both_platens_alike_and_peaks(packed):
    """Both platens carry the same stress from 30 % of the peak while the loading is
    quasi-static, i.e. up to the first failure (the stress 10 % below its maximum so far,
    past 30 % of the peak; a 120-sphere sample can fail, collapse dynamically and reach a
    higher peak later): over those rows the sums agree to 1 % (force balance of a
    quasi-static sample), each row to 20 % (breakage events load one platen before the
    other: at most 12 % on four packings before the first failure); the stress peaks and
    falls (by a fifth at least: the seated 120-sphere sample softens slowly), bonds break,
    and the summary holds E_M and both lateral Poisson ratios."""
    rows, s = compress3d(packed, CohesionParams(E=1.0, nu=0.25, sigma_r=5e-3), velocity=2e-4,
                         record_every=50, eps_max=0.02)
    loaded = rows.stress_top.cummax() > 0.3 * s["peak_stress"]   # past the start-up
    failed = loaded & (rows.stress_top < 0.9 * rows.stress_top.cummax())
    first_failure = rows.step[failed].min() if failed.any() else rows.step.max()
    pre = rows[(rows.stress_top > 0.3 * s["peak_stress"])
               & (rows.step <= s["peak_step"]) & (rows.step < first_failure)]
    assert len(pre) >= 10
    assert abs(pre.stress_bottom.sum() / pre.stress_top.sum() - 1.0) < 0.01
    np.testing.assert_allclose(pre.stress_bottom, pre.stress_top, rtol=0.2)
    last = rows.iloc[-1]
    assert s["peak_step"] < last.step                                   # a peak, then
    assert last.stress_top < 0.8 * s["peak_stress"]                      # a fall, and the
    assert last.stress_top < 0.3 * s["peak_stress"] or last.strain >= 0.02   # stop's reason
    assert s["E_M"] > 0 and np.isfinite(s["nu_M_x"]) and np.isfinite(s["nu_M_y"])
    assert s["nu_M"] == pytest.approx(0.5 * (s["nu_M_x"] + s["nu_M_y"]))
    assert rows.broken_fraction.iloc[-1] > 0.0
    assert s["damping"] == "implicit"     # dt 0.1 is beyond the explicit limit


def test_a_ramp_starts_the_top_platen_at_rest(packed):
    """``ramp_time`` T in 3D, as 2D's compression.ramp_time: the platen's travel after s
    steps is V_c dt s^2 / (2 R) within the ramp of R = T / dt steps and V_c dt (s - R / 2)
    after it. Reference: those closed forms against the unramped run's travel V_c dt s
    (tolerance 1e-9: platen positions of about 10 d moved by 1e-4 d)."""
    law = CohesionParams(E=1.0, nu=0.25, sigma_r=5e-3)
    flat, _ = compress3d(packed, law, velocity=2e-4, record_every=50, max_steps=300)
    ramp, s = compress3d(packed, law, velocity=2e-4, record_every=50, max_steps=300,
                         ramp_time=15.0)
    assert list(flat.step) == list(ramp.step) and s["stop_reason"] == "max_steps"
    k, r = flat.step.to_numpy(float), 150.0
    expected = np.where(k <= r, k / (2 * r), 1 - r / (2 * k))
    np.testing.assert_allclose(ramp.strain / flat.strain, expected, rtol=1e-9)


@pytest.fixture(scope="module")
def dodecahedra():
    return pack_grains(60, 0.5, "dodecahedron", aspect_ratio=1.5, seed=2)


@pytest.mark.slow  # polyhedral packings: 35 s with the cut; the default suite's 240 s
def test_a_polyhedral_sample_has_its_phi_and_its_grains_stay_in_the_box(dodecahedra):
    """phi is the grains' hull volumes over the box (the box was sized from the volumes
    of the unit shapes scaled: this checks that scaling); every vertex within the box, the
    platen's H included, up to the overlap allowed; the ends cut flat (2D's smoothing):
    every grain the cut made rests on a platen with a face, and the solid fraction is the
    target's after the cut (to the bisection's 1e-6 d in depth); the mean equivalent
    diameter 1 before the cut (the length unit, as 2D) and a little below after it; each
    uncut grain's vertices on its bounding sphere and the grain a regular dodecahedron
    still (the volume of one inscribed in its circumscribed sphere: a rigid body keeps its
    shape); the sample file round-trips the vertices exactly."""
    from cdem.geometry3d import platonic, polyhedron_properties
    from cdem.io.sample3d import read_sample3d, sample3d_problem, write_sample3d

    p = dodecahedra
    assert p.phi == pytest.approx(0.5, rel=1e-6)
    assert p.stats["deposit_phi"] < 0.5 and p.stats["final_overlap"] < 0.02
    w, h = p.box[3], p.box[5]
    lo = np.array([c[2] + v[:, 2].min() for v, c in zip(p.vertices, p.positions, strict=True)])
    hi = np.array([c[2] + v[:, 2].max() for v, c in zip(p.vertices, p.positions, strict=True)])
    cut = (lo < 1e-9) | (hi > h - 1e-9)
    assert cut.sum() == p.stats["end_grains_cut"] > 10 and (lo < 1e-9).any() and (
        hi > h - 1e-9).any()
    for v, c in zip(np.array(p.vertices, dtype=object)[cut], p.positions[cut], strict=True):
        z = v[:, 2] + c[2]   # a face (three vertices at least) on the platen
        assert (z < 1e-9).sum() >= 3 or (z > h - 1e-9).sum() >= 3
    allv = np.concatenate([x + c for x, c in zip(p.vertices, p.positions, strict=True)])
    tol = 0.02
    assert (allv > -tol).all() and (allv[:, :2] < w + tol).all() and (allv[:, 2] < h + tol).all()
    eq = np.cbrt(6.0 / np.pi * p.volumes())
    assert 0.95 < eq.mean() < 1.0
    unit = polyhedron_properties(platonic("dodecahedron", 1.0)).volume
    np.testing.assert_allclose(p.volumes()[~cut], unit * p.radii[~cut] ** 3, rtol=1e-9)
    for v, r in zip(np.array(p.vertices, dtype=object)[~cut], p.radii[~cut], strict=True):
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), r, rtol=1e-9)
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        path = write_sample3d(Path(d) / "sample.h5", packed=p, spec_yaml="",
                              attrs={"n_particles": 60, "shape": "dodecahedron"})
        back = read_sample3d(path)
    assert sample3d_problem(back) is None
    back.attrs["shape"] = "sphere"          # a sphere sample holding vertices is damaged
    assert "with /grains/vertices" in sample3d_problem(back)
    for a, b in zip(back.packed().vertices, p.vertices, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow  # polyhedral packings: 35 s with the cut; the default suite's 240 s
def test_a_polyhedral_sample_compresses(dodecahedra):
    """The bonded dodecahedra carry a load on both platens, peak and break (what a
    compression must do whatever its grains: the spheres' test above holds the
    quantitative checks)."""
    rows, s = compress3d(dodecahedra, CohesionParams(E=1.0, nu=0.25, sigma_r=5e-3),
                         velocity=2e-4, record_every=50, eps_max=0.02)
    assert s["E_M"] > 0 and s["peak_stress"] > 0 and s["peak_step"] < rows.step.iloc[-1]
    assert rows.broken_fraction.iloc[-1] > 0.0
    assert (rows.stress_bottom > 0).sum() > len(rows) // 2
    assert s["n_interactions"] == 3 * s["network"]["n_after_reduction"]


@pytest.mark.slow  # polyhedral packings: 35 s with the cut; the default suite's 240 s
def test_random_convex_grains_and_bad_shapes():
    """Random hulls of n_vertices points on the sphere, each a hull of all of them; fewer
    than 4 vertices, or a 2D shape, refused."""
    from cdem.geometry3d import polyhedron_properties
    from cdem.prep.packing3d import inscribed_shapes

    rng = np.random.default_rng(0)
    shapes = inscribed_shapes("random_convex", 20, rng, n_vertices=9)
    assert len(shapes) == 20 and all(v.shape == (9, 3) for v in shapes)
    assert all(len(polyhedron_properties(v).vertices) == 9 for v in shapes)   # all on the hull
    np.testing.assert_allclose(np.linalg.norm(np.concatenate(shapes), axis=1), 1.0)
    with pytest.raises(ValueError, match="n_vertices"):
        inscribed_shapes("random_convex", 2, rng, n_vertices=3)
    with pytest.raises(ValueError, match="not a 3D shape"):
        inscribed_shapes("pentagon", 2, rng)
    p = pack_grains(40, 0.45, "random_convex", n_vertices=10, aspect_ratio=1.5, seed=1)
    assert p.phi == pytest.approx(0.45, rel=1e-6) and len(p.vertices) == 40
    assert p.stats["final_overlap"] < 0.02
