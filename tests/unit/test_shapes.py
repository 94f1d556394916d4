"""Grain shapes beyond the regular polygon and voronoi rocks (issue 30; docs/model.md
section 7.2): the random convex polygon's construction, the per-grain measures, mixtures,
the Laguerre tessellation and its shrunk cells, and the refusals of shapes that cannot be
built (one line, exit 2, nothing written).

References: analytic second moments (an ``L x W`` rectangle has ``Jxx / Jyy = (L / W)^2``,
so its elongation is ``L / W``); a regular n-gon of circumradius 1 has inradius ``cos(pi /
n)``; with equal weights a Laguerre diagram is the Voronoi diagram, whose clipped edges
:func:`cdem.prep.network.voronoi_sections` computes independently (scipy's Voronoi of the
points and their mirrors); a tessellation's cells tile its box. Tolerances are round-off
(1e-9 to 1e-12 on lengths and areas of order 1), except where a test says otherwise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from cdem import api
from cdem.cli import app
from cdem.geometry import polygon_properties, regular_polygon
from cdem.io.sample import read_sample
from cdem.prep import packing as packing_module
from cdem.prep import tessellation as tess_module
from cdem.prep.network import build_network, voronoi_sections
from cdem.prep.shapes import (
    component_counts,
    elongation,
    grain_measures,
    inscribed_radius,
    random_convex,
    templates_for,
)
from cdem.prep.tessellation import laguerre_cells, rsa_discs, shrink
from cdem.spec import PHI_REACH, VORONOI_PHI_RANGE, PackingSpec, load_spec

runner = CliRunner()


def test_elongation_of_a_rectangle_is_its_side_ratio():
    rect = np.array([[-1.5, -0.5], [1.5, -0.5], [1.5, 0.5], [-1.5, 0.5]])
    assert elongation(rect) == pytest.approx(3.0, rel=1e-12)
    turned = rect @ np.array([[0.6, 0.8], [-0.8, 0.6]])  # any rotation
    assert elongation(turned) == pytest.approx(3.0, rel=1e-12)
    assert elongation(regular_polygon(5, 1.0)) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("n", [3, 4, 5, 8, 12])
def test_inscribed_radius_of_a_regular_polygon(n):
    assert inscribed_radius(regular_polygon(n, 1.0)) == pytest.approx(math.cos(math.pi / n),
                                                                      rel=1e-12)


@pytest.mark.parametrize("k, stretch", [(3, 1.0), (6, 1.0), (6, 2.0), (9, 3.0), (20, 1.5)])
def test_random_convex_has_its_vertices_its_elongation_and_a_unit_circumradius(k, stretch):
    rng = np.random.default_rng(7)
    for _ in range(20):
        v = random_convex(k, stretch, rng)
        local, area, centroid, _ = polygon_properties(v)  # strictly convex, ccw, or raises
        assert len(v) == k
        assert np.abs(centroid).max() < 1e-12
        assert np.hypot(*v.T).max() == pytest.approx(1.0, abs=1e-12)
        assert elongation(v) == pytest.approx(stretch, rel=1e-9)
        # the long axis is the body x axis: the larger second moment is Jxx
        x, y = np.abs(v).max(axis=0)
        assert stretch == 1.0 or x > y


def test_random_convex_is_seeded():
    a = random_convex(7, 2.0, np.random.default_rng(3))
    b = random_convex(7, 2.0, np.random.default_rng(3))
    assert a.tobytes() == b.tobytes()


def test_component_counts_sum_to_n_by_largest_remainders():
    assert component_counts([0.5, 0.3, 0.2], 7).tolist() == [4, 2, 1]
    assert component_counts([1 / 3, 1 / 3, 1 / 3], 100).sum() == 100
    assert component_counts([1.0], 5).tolist() == [5]


def test_a_mixture_gives_each_shape_its_share_shuffled():
    p = PackingSpec(shape="mixture", mixture=[
        {"shape": "pentagon", "fraction": 0.5}, {"shape": "disc", "fraction": 0.25},
        {"shape": "random_convex", "fraction": 0.25, "n_vertices": 6, "elongation": [1, 3]}])
    t = templates_for(p, 200, np.random.default_rng(1))
    assert np.bincount(t.component).tolist() == [100, 50, 50]
    assert 0 < np.argmax(t.component == 1) < 150  # shuffled, not in blocks
    discs = [v is None for v in t.templates]
    assert discs == (t.component == 1).tolist()
    pent = 5 * math.sin(2 * math.pi / 5) / (2 * math.pi)
    assert np.allclose(t.disc_share[t.component == 0], pent, rtol=1e-12)
    assert np.allclose(t.turn[t.component == 0], 2 * math.pi / 5)
    e = [elongation(v) for v, c in zip(t.templates, t.component, strict=True) if c == 2]
    assert 1.0 <= min(e) and max(e) <= 3.0 + 1e-9 and max(e) - min(e) > 1.0


def test_grain_measures_of_a_disc_and_a_square():
    m = grain_measures([0.5, regular_polygon(4, 1.0)])
    assert m["inscribed_radius"] == pytest.approx([0.5, math.sqrt(0.5)], rel=1e-12)
    assert m["circumradius"] == pytest.approx([0.5, 1.0], rel=1e-12)
    assert m["disc_fraction"] == pytest.approx([1.0, 2.0 / math.pi], rel=1e-12)
    assert m["elongation"] == pytest.approx([1.0, 1.0], rel=1e-12)


# -- the tessellation -----------------------------------------------------------------------


def _tessellation(n=60, seed=2, size_range=(0.5, 1.5)):
    rng = np.random.default_rng(seed)
    d = rng.uniform(*size_range, n)
    centres, box = rsa_discs(d, 1.2, rng)
    return laguerre_cells(centres, 0.5 * d, box), centres, d, box


def test_rsa_discs_do_not_overlap_and_stay_in_the_box():
    _, c, d, (w, h) = _tessellation()
    r = 0.5 * d
    gap = np.hypot(*(c[:, None] - c[None]).transpose(2, 0, 1)) - (r[:, None] + r[None])
    np.fill_diagonal(gap, 1.0)
    assert gap.min() >= 0.0
    assert (c - r[:, None] >= 0).all() and (c[:, 0] + r <= w).all() and (c[:, 1] + r <= h).all()
    assert np.pi * (r * r).sum() / (w * h) == pytest.approx(tess_module.RSA_FILL, rel=1e-12)


def test_laguerre_cells_tile_the_box_and_hold_their_discs():
    t, c, d, (w, h) = _tessellation()
    assert t.areas(0.0).sum() == pytest.approx(w * h, rel=1e-12)
    for (poly, _), centre, dk in zip(t.cells(0.0), c, d, strict=True):
        v = np.asarray(poly)
        edges = np.roll(v, -1, axis=0) - v
        inward = (edges[:, 0] * (centre[1] - v[:, 1]) - edges[:, 1] * (centre[0] - v[:, 0]))
        # the disc lies inside: the centre is at least r from every edge line
        assert (inward / np.hypot(*edges.T) >= 0.5 * dk - 1e-9).all()


def test_equal_weights_give_the_voronoi_edges_of_the_network_module():
    t, c, _, box = _tessellation(size_range=(1.0, 1.0 + 1e-12))
    edges = voronoi_sections(c, t.pairs, box=(0.0, 0.0, *box))
    assert edges == pytest.approx(t.edge, abs=1e-9)


def test_shrunk_neighbours_face_each_other_across_the_gap():
    t, _, _, (w, h) = _tessellation()
    gamma = 0.06
    cells = shrink(t, gamma)
    for i, j in t.pairs[:40]:
        a, b = cells[i], cells[j]
        # the separating line of the pair: every vertex of i is gamma / 2 inside it
        (a0, a1, bb, _), = [q for q in t.planes[i] if q[3] == j]
        assert (a @ (a0, a1) <= bb - 0.5 * gamma + 1e-12).all()
        assert (b @ (a0, a1) >= bb + 0.5 * gamma - 1e-12).all()
    bottom = [v for v in cells if v[:, 1].min() < 1e-12]
    assert bottom and all(abs(v[:, 1].min()) < 1e-12 for v in bottom)  # flat on y = 0
    assert max(v[:, 1].max() for v in cells) == pytest.approx(h, abs=1e-12)


def test_the_network_of_a_tessellation_is_its_adjacency_with_edge_sections():
    t, c, d, box = _tessellation()
    b = (0.0, 0.0, *box)
    net = build_network(c, 0.5 * d, box=b, section="edge", adjacency=(t.pairs, t.edge))
    assert net.pairs.tolist() == t.pairs.tolist()
    assert net.section == pytest.approx(t.edge / 2, rel=1e-12)
    assert net.stats["sliver_rule"] == "tessellation"
    same = build_network(c, 0.5 * d, box=b, section="diameter", adjacency=(t.pairs, t.edge))
    assert same.pairs.tolist() == net.pairs.tolist() and same.edge == pytest.approx(net.edge)
    with pytest.raises(ValueError, match="edge needs a tessellation"):
        build_network(c, 0.5 * d, box=b, section="edge")


def _voronoi(tmp_path, name="v", **packing):
    packing = {"n_particles": 80, "shape": "voronoi", **packing}
    spec = load_spec(None, data={"name": name, "seed": 4, "packing": packing,
                                 "cohesion": {"z": 6.0}})
    return spec, read_sample(api.pack(spec, out=tmp_path / name, quiet=True))


@pytest.mark.parametrize("phi", [0.85, 0.95, 0.98])
def test_a_voronoi_rock_has_its_phi_a_unit_diameter_and_flat_faces(tmp_path, phi):
    spec, s = _voronoi(tmp_path, phi=phi)
    x0, y0, x1, y1 = s.box
    assert s.attrs["phi"] == pytest.approx(phi, abs=1e-9)
    assert s.attrs["phi_basis"] == "grain" and math.isnan(s.attrs["phi_disc"])
    assert s.attrs["aspect_ratio"] == pytest.approx(1.2, rel=1e-12)
    assert np.mean(np.sqrt(4 * s.area / np.pi)) == pytest.approx(1.0, rel=1e-12)
    assert spec.cohesion.section == "edge"
    assert s.network_stats["sliver_rule"] == "tessellation"
    assert s.section == pytest.approx(s.edge, rel=1e-12)  # the edge rule's section
    assert s.attrs["n_contacts"] == 0
    lows = [s.world_vertices(k)[:, 1].min() for k in range(s.n_particles)]
    assert min(lows) == pytest.approx(y0, abs=1e-12)
    assert s.statistics["n_bottom_platen"] >= 5 and s.statistics["n_top_platen"] >= 5
    assert s.shape_info["shape"] == "voronoi" and s.shape_info["cell_gap"] > 0


def test_a_voronoi_rock_takes_its_gap_from_cell_gap_and_is_seeded(tmp_path):
    spec, s = _voronoi(tmp_path, "g", cell_gap=0.03)
    assert spec.packing.phi is None
    assert s.shape_info["cell_gap"] == pytest.approx(0.03, rel=1e-9)
    assert 0.85 < s.attrs["phi"] < 0.97
    _, again = _voronoi(tmp_path, "h", cell_gap=0.03)
    assert again.vertices.tobytes() == s.vertices.tobytes()
    assert again.pairs.tobytes() == s.pairs.tobytes()


def test_the_reach_constants_are_the_packings():
    assert PHI_REACH == packing_module.PHI_REACH
    assert VORONOI_PHI_RANGE == tess_module.PHI_RANGE


# -- refusals: one line, exit 2, nothing written ------------------------------------------

BASE = """name: t
seed: 3
packing: {n_particles: 40, phi: 0.7, phi_basis: grain}
cohesion: {z: 6.0}
"""


@pytest.mark.parametrize(("overrides", "line"), [
    (["packing.shape=random_convex", "packing.n_vertices=2"],
     "packing.n_vertices: must be >= 3 (got 2)"),
    (["packing.shape=random_convex"], "packing.n_vertices: required when shape is "
     "random_convex (got null)"),
    (["packing.shape=random_convex", "packing.n_vertices=6", "packing.elongation=0.5"],
     "packing.elongation: must be >= 1 and finite (the long axis over the short) (got 0.5)"),
    (["packing.shape=pentagon", "packing.elongation=2"],
     "packing.elongation: only with shape random_convex (got 2.0)"),
    (["packing.shape=pentagon", "packing.orientation=aligned"],
     "packing.orientation: aligned turns the long axes of elongated grains: needs shape "
     "random_convex (or a mixture with it) (got 'aligned')"),
    (["packing.shape=pentagon", "packing.phi=0.92"],
     "packing.phi: a grain fraction of 0.9200 is beyond the reach of deposited grains "
     "(0.9; denser: shape voronoi) (got 0.92)"),
    (["packing.shape=voronoi", "packing.phi=0.999"],
     "packing.phi: beyond a voronoi rock's reach: must be between 0.5 and 0.995 (got 0.999)"),
    (["packing.shape=voronoi", "packing.phi_basis=disc"],
     "packing.phi_basis: a voronoi rock's cells were never discs: its phi counts the grains "
     "(grain) (got 'disc')"),
    (["packing.shape=voronoi", "packing.cell_gap=0.02"],
     "packing.cell_gap: sets the solid fraction itself: give packing.cell_gap or "
     "packing.phi, not both (got 0.02)"),
    (["packing.shape=mixture", "packing.mixture=[{shape: disc, fraction: 0.6}]"],
     "packing.mixture: the fractions must sum to 1 (they sum to 0.6) (got [0.6])"),
    (["packing.shape=pentagon", "cohesion.section=edge"],
     "cohesion.section: edge is the shared edge of a voronoi rock's cells: needs "
     "packing.shape voronoi (got 'edge')"),
    (["packing.shape=voronoi", "cohesion.section=voronoi"],
     "cohesion.section: voronoi is the Voronoi edge of a deposited sample's centres; a "
     "voronoi rock's cells share theirs: edge (got 'voronoi')"),
    # a gap wider than the cells: refused once the tessellation is made, still one line
    (["packing.shape=voronoi", "packing.phi=null", "packing.cell_gap=3"], None),
    (["packing.shape=voronoi", "packing.phi=null", "packing.cell_gap=0.8"], None),
    # a disc basis that puts elongated grains beyond the reach (known once drawn)
    (["packing.shape=random_convex", "packing.n_vertices=40", "packing.phi_basis=disc",
      "packing.phi=0.98", "packing.n_particles=5"], None),
])
def test_a_shape_that_cannot_be_built_is_refused_in_one_line(tmp_path, overrides, line):
    config = tmp_path / "c.yaml"
    config.write_text(BASE, encoding="utf-8")
    args = ["pack", str(config), "-o", str(tmp_path / "out"), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, lines
    if line is not None:
        assert lines == [line]
    else:
        assert lines[0].startswith(("packing.cell_gap: ", "packing.phi: ")), lines
    assert list(tmp_path.iterdir()) == [config]


def test_the_new_packing_keys_left_out_keep_every_id():
    # config_hash and packing_key leave elongation, mixture and cell_gap out at their
    # default (None): the run ids and sample ids of every spec written before stay.
    from cdem.spec import _dump_for_ids, config_hash, packing_key

    spec = load_spec(None, data={"packing": {"n_particles": 50}, "cohesion": {}})
    assert not {"elongation", "mixture", "cell_gap"} & set(_dump_for_ids(spec)["packing"])
    other = load_spec(None, data={"packing": {"n_particles": 50, "shape": "random_convex",
                                              "n_vertices": 6, "elongation": 2.0},
                                  "cohesion": {}})
    assert _dump_for_ids(other)["packing"]["elongation"] == 2.0
    assert config_hash(other) != config_hash(spec)
    # one voronoi sample serves every section rule and every solver setting
    v = [load_spec(None, data={"packing": {"shape": "voronoi", "phi": 0.9},
                               "cohesion": {"section": rule}, "solver": {"dt": dt}})
         for rule, dt in (("edge", 0.1), ("diameter", 0.05))]
    assert packing_key(v[0]) == packing_key(v[1])
