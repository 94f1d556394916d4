"""Sample preparation (docs/model.md section 7) against its targets, on small samples.

The protocol moves the walls on a straight schedule that ends exactly on the box of
the target (corrected for the area the smoothing cuts), so the achieved ``phi`` and
aspect ratio are geometric: the tolerances are those of the packing issue's
acceptance (``phi`` within 0.002, ``H / W`` within 1 %). The smoothing correction is
measured 0.002 before the end; what the last steps change is the tolerance's
budget.
"""

from __future__ import annotations

import numpy as np
import pytest

from cdem import api
from cdem.geometry import polygon_properties
from cdem.io.sample import read_sample
from cdem.prep.packing import clip_below, platen_warning
from cdem.spec import load_spec


def _pack(tmp_path, name, **packing):
    """A sample of ``packing``; phi counts the grains' area unless ``phi_basis`` says
    otherwise (the protocol's targets are the grains' phi)."""
    packing.setdefault("phi_basis", "grain")
    cohesion = packing.pop("cohesion", {"z": 6.0})
    seed = packing.pop("seed", 1)
    spec = load_spec(None, data={"name": name, "seed": seed, "packing": packing,
                                 "cohesion": cohesion})
    return read_sample(api.pack(spec, out=tmp_path / name, quiet=True))


@pytest.mark.parametrize("phi, basis", [(0.70, "grain"), (0.84, "grain"), (0.84, "disc")])
def test_target_phi_and_aspect_ratio_are_reached(tmp_path, phi, basis):
    s = _pack(tmp_path, f"p{phi}{basis}", n_particles=300, phi=phi, phi_basis=basis)
    x0, y0, x1, y1 = s.box
    assert s.area.sum() / ((x1 - x0) * (y1 - y0)) == pytest.approx(s.attrs["phi"], abs=1e-12)
    ratio = 5 * np.sin(2 * np.pi / 5) / (2 * np.pi) if basis == "disc" else 1.0
    assert abs(s.attrs["phi"] - ratio * phi) <= 0.002
    assert abs(s.attrs["aspect_ratio"] / 1.2 - 1.0) <= 0.01
    # Grains are inside the box (platen faces are the cut lines, overlap < 0.02 d).
    for k in range(s.n_particles):
        w = s.world_vertices(k)
        assert w[:, 1].min() >= y0 - 1e-9 and w[:, 1].max() <= y1 + 1e-9
        assert w[:, 0].min() >= x0 - 0.02 and w[:, 0].max() <= x1 + 0.02


def test_smoothing_leaves_flat_faces_on_both_platens(tmp_path):
    s = _pack(tmp_path, "smooth", n_particles=200, phi=0.8)
    x0, y0, x1, y1 = s.box
    touching_top = touching_bottom = 0
    for k in range(s.n_particles):
        w = s.world_vertices(k)
        polygon_properties(w)  # still a strictly convex CCW polygon
        top = np.abs(w[:, 1] - y1) < 1e-9
        bottom = np.abs(w[:, 1] - y0) < 1e-9
        if top.sum() >= 2:
            touching_top += 1
        if bottom.sum() >= 2:
            touching_bottom += 1
    clipped = int(s.statistics["n_clipped"])
    assert touching_top + touching_bottom == clipped > 0
    assert int(s.statistics["n_top_platen"]) == touching_top
    assert int(s.statistics["n_bottom_platen"]) == touching_bottom
    # Mean grain mass is 1 before smoothing (docs/model.md section 1): slightly below after.
    assert 0.97 < s.mass.mean() <= 1.0


def test_platen_warning_flags_a_platen_on_few_grains():
    """The rule of platen_warning on the samples of docs/benchmark-diagnosis.md: the
    disc reading's 5000 grains (7 on the top platen, 62 on the bottom, 74.7 d wide)
    are flagged, the benchmark's (56 and 63 on 64.9 d) are not; a loose 500-grain
    sample with 2 and 1 grains on 29 d is flagged although balanced."""
    warning = platen_warning(62, 7, 74.7)
    assert "top platen rests on 7 grains" in warning and "bottom one on 62" in warning
    assert platen_warning(63, 56, 64.9) is None
    assert "bottom platen rests on 1 grain " in platen_warning(1, 2, 29.0)


def test_clip_of_a_square_by_a_line():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    cut = clip_below(square, 0.5)
    assert polygon_properties(cut)[1] == pytest.approx(1.0, rel=1e-12)
    rotated = np.array([[1.0, 0.0], [2.0, 1.0], [1.0, 2.0], [0.0, 1.0]])  # diamond, area 2
    cut = clip_below(rotated, 1.0)
    assert polygon_properties(cut)[1] == pytest.approx(1.0, rel=1e-12)
    assert len(clip_below(rotated, 2.0 - 1e-12)) == 4  # a cut grazing a vertex adds none


def test_reduced_network_reaches_the_target_coordination(tmp_path):
    s = _pack(tmp_path, "z4", n_particles=300, phi=0.8, cohesion={"z": 4.0})
    # Pairs are removed one at a time: z = 2 n_pairs / N is within 2 / N of the target.
    assert abs(s.attrs["z"] - 4.0) <= 0.02
    assert 2 * len(s.pairs) / s.n_particles == pytest.approx(s.attrs["z"])


def test_same_seed_is_bit_identical_and_another_seed_differs(tmp_path):
    a = _pack(tmp_path, "a", n_particles=80, phi=0.75, seed=5)
    b = _pack(tmp_path, "b", n_particles=80, phi=0.75, seed=5)
    c = _pack(tmp_path, "c", n_particles=80, phi=0.75, seed=6)
    for field in ("position", "angle", "vertices", "area", "pairs", "section", "constants"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert not np.array_equal(a.position, c.position)


def test_packing_dt_decouples_the_sample_from_solver_dt(tmp_path):
    """``packing.dt`` set: the sample no longer depends on ``solver.dt`` (one sample for
    a dt sweep), and equals the one packed with ``solver.dt`` at that value; its packing
    key says so (api.packing_key)."""
    def spec(solver_dt, packing_dt):
        packing = {"n_particles": 80, "phi": 0.75, "dt": packing_dt}
        return load_spec(None, data={"name": "dt", "seed": 5, "packing": packing,
                                     "cohesion": {"z": 6.0}, "solver": {"dt": solver_dt}})

    a = read_sample(api.pack(spec(0.05, 0.1), out=tmp_path / "a", quiet=True))
    b = read_sample(api.pack(spec(0.1, None), out=tmp_path / "b", quiet=True))
    for field in ("position", "angle", "vertices", "pairs"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert api.packing_key(spec(0.05, 0.1)) == api.packing_key(spec(0.1, None))
    assert api.packing_key(spec(0.05, 0.1)) == api.packing_key(spec(0.4, 0.1))
    assert api.packing_key(spec(0.05, None)) != api.packing_key(spec(0.1, None))


def test_final_mixing_phase_runs_its_own_steps_and_keeps_phi(tmp_path):
    plain = _pack(tmp_path, "plain", n_particles=80, phi=0.75, seed=4, final_mix=False)
    mixed = _pack(tmp_path, "mixed", n_particles=80, phi=0.75, seed=4, final_mix=True,
                  final_mix_steps=300)
    extra = int(mixed.statistics["compress_mix_steps"]) - int(
        plain.statistics["compress_mix_steps"])
    assert extra == 300
    # The final shake comes before the last smoothing estimate: phi on target as without.
    assert abs(mixed.attrs["phi"] - 0.75) <= 0.002


def test_a_loose_sample_reaches_its_phi_and_touches_both_platens(tmp_path):
    """phi 0.60 on the disc basis: grains at 0.60 x 0.757 = 0.454, a gas at rest
    below the deposit's phi (0.6), which the walls do not press. The sample is fitted
    to its own extent by a uniform dilation (no overlap can appear: the Minkowski
    difference of two convex grains is convex and holds the origin), so phi is
    reached to the bisection's precision, and every platen has a clipped grain on it.
    H/W is the gas's own (the dilation is uniform): within 10 % of the target.
    """
    s = _pack(tmp_path, "loose", n_particles=200, phi=0.6, phi_basis="disc", press_layer=0.0)
    ratio = 5 * np.sin(2 * np.pi / 5) / (2 * np.pi)
    assert abs(s.attrs["phi"] - 0.6 * ratio) <= 0.002
    assert abs(s.attrs["aspect_ratio"] / 1.2 - 1.0) <= 0.1
    assert s.statistics["loose_dilation"] >= 1.0
    x0, y0, x1, y1 = s.box
    tops = [s.world_vertices(k)[:, 1].max() for k in range(s.n_particles)]
    bottoms = [s.world_vertices(k)[:, 1].min() for k in range(s.n_particles)]
    assert max(tops) == pytest.approx(y1, abs=1e-9)
    assert min(bottoms) == pytest.approx(y0, abs=1e-9)


@pytest.mark.parametrize("phi, per_width", [(0.84, 0.7), (0.60, 0.6)])
def test_the_press_puts_a_flat_face_of_many_grains_on_each_platen_of_a_loose_sample(
        tmp_path, phi, per_width):
    """Issue 16: a sample below its jamming point (the disc reading: grains at 0.636
    and 0.454) keeps the deposit's loose, rough top without the press (the 1000-grain
    sample at 0.84 rested on 7 grains at the top against 28 at the bottom). With the
    press, the two platens rest on counts within a factor 2/3 of each other, phi and
    H / W stay on target, and each platen holds at least ``per_width`` grains per d:
    0.7 at 0.84 (the issue's figure for the benchmark); 0.6 at 0.60, above the 0.57
    per d that a line through the unpressed gas would cut (phi x mean caliper / mean
    area = 0.454 x 1.264, Cauchy-Crofton), so the press, not chance, makes the face."""
    s = _pack(tmp_path, f"loose{phi}", n_particles=400, phi=phi, phi_basis="disc")
    width = s.box[2] - s.box[0]
    bottom, top = int(s.statistics["n_bottom_platen"]), int(s.statistics["n_top_platen"])
    assert min(bottom, top) >= per_width * width
    assert min(bottom, top) >= 2.0 / 3.0 * max(bottom, top)
    assert abs(s.attrs["phi"] - 0.757 * phi) <= 0.002
    assert abs(s.attrs["aspect_ratio"] / 1.2 - 1.0) <= 0.01
    assert float(s.statistics["press_travel"]) > 0.0


# -- grains that are not one regular polygon (issue 30; docs/model.md section 7.2) ---------


def test_random_convex_grains_reach_their_targets_and_keep_their_elongation(tmp_path):
    """Random convex grains, deposited as themselves: phi and H/W on target (the same
    geometric landing as pentagons, so the same tolerances), no overlap beyond the
    jam threshold (0.02 d), the grains' elongation the drawn one (exact by construction,
    so to round-off) but for the grains the smoothing cut, and the same seed the same
    sample bit for bit."""
    kw = {"n_particles": 40, "shape": "random_convex", "n_vertices": 6,
          "elongation": [1.0, 2.0], "orientation": "aligned", "phi": 0.72, "seed": 5}
    s = _pack(tmp_path, "rc", **kw)
    assert abs(s.attrs["phi"] - 0.72) <= 0.002
    assert abs(s.attrs["aspect_ratio"] / 1.2 - 1.0) <= 0.01
    assert s.statistics["final_overlap"] < 0.02
    info = s.shape_info
    cut = np.zeros(s.n_particles, bool)
    y0, y1 = s.box[1], s.box[3]
    for k in range(s.n_particles):
        w = s.world_vertices(k)[:, 1]
        cut[k] = w.min() <= y0 + 1e-9 or w.max() >= y1 - 1e-9
    e = info["elongation"][~cut]
    assert e.min() >= 1.0 - 1e-9 and e.max() <= 2.0 + 1e-9
    assert info["circumradius"][~cut].min() > 0 and (s.vcount[~cut] == 6).all()
    # the disc basis counts the discs the hulls were drawn in: more than the grains
    assert s.attrs["phi_disc"] > s.attrs["phi_grain"] == s.attrs["phi"]
    again = _pack(tmp_path, "rc2", **kw)
    for field in ("position", "angle", "vertices", "pairs"):
        assert np.array_equal(getattr(again, field), getattr(s, field)), field


def test_a_mixture_reaches_its_disc_phi_with_each_shape_its_share(tmp_path):
    """A mixture on the disc basis: the grains' phi is the target times the drawn
    grains' share of their discs, so phi_disc lands on the target as for pentagons."""
    s = _pack(tmp_path, "mix", n_particles=60, shape="mixture", phi=0.8, phi_basis="disc",
              mixture=[{"shape": "pentagon", "fraction": 0.5},
                       {"shape": "disc", "fraction": 0.5}])
    assert abs(s.attrs["phi_disc"] - 0.8) <= 0.002
    # 30 discs (a clipped one becomes a polygon of many vertices) and 30 pentagons
    assert int((s.vcount == 0).sum() + (s.vcount >= 20).sum()) == 30
