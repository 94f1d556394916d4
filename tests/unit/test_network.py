"""The cohesive network builder (cdem.prep.network; docs/model.md sections 5.2 and 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import Delaunay, cKDTree

from cdem.prep.network import (
    build_network,
    bulk_particles,
    coordination,
    default_box,
    delaunay_pairs,
    diameter_sections,
    drop_hull_slivers,
    fabric_anisotropy,
    orientation_histogram,
    pair_normals,
    radius_sections,
    reduce_to_coordination,
    voronoi_sections,
)

SPACING = 1.0


def triangular_lattice(nx: int = 20, ny: int = 20, a: float = SPACING) -> np.ndarray:
    """(nx ny, 2) points of a triangular lattice of spacing a, rows offset by a / 2."""
    j, i = np.mgrid[0:ny, 0:nx]
    x = i * a + (j % 2) * a / 2
    y = j * a * math.sqrt(3) / 2
    return np.column_stack([x.ravel(), y.ravel()])


def square_lattice(n: int = 15, a: float = SPACING) -> np.ndarray:
    j, i = np.mgrid[0:n, 0:n]
    return np.column_stack([i.ravel() * a, j.ravel() * a]).astype(float)


def dense_disc_packing(n: int = 400, phi: float = 0.84, seed: int = 0, iterations: int = 400):
    """A dense random packing of discs (diameters uniform in [0.5, 1.5]) in a box, H/W 1.2.

    Soft-disc relaxation: random centres, radii grown from half size to full over
    the first half of the iterations while overlaps are pushed apart pairwise and
    centres are kept inside the walls. The residual overlaps (about 0.15 d) do
    not matter here: only the centres' geometry is used.
    """
    rng = np.random.default_rng(seed)
    r_final = rng.uniform(0.25, 0.75, n)
    width = math.sqrt(math.pi * np.sum(r_final**2) / phi / 1.2)
    height = 1.2 * width
    x = rng.uniform((0.0, 0.0), (width, height), (n, 2))
    for it in range(iterations):
        r = r_final * min(1.0, 0.5 + it / iterations)
        lo, hi = r[:, None], np.column_stack([width - r, height - r])
        x = np.clip(x, lo, hi)
        i, j = cKDTree(x).query_pairs(2 * r.max(), output_type="ndarray").T
        branch = x[j] - x[i]
        dist = np.linalg.norm(branch, axis=1)
        overlap = r[i] + r[j] - dist
        on = overlap > 0
        push = 0.5 * (overlap[on] / dist[on])[:, None] * branch[on]
        np.add.at(x, i[on], -push)
        np.add.at(x, j[on], push)
    return np.clip(x, lo, hi), r_final, (0.0, 0.0, width, height)


@pytest.fixture(scope="module")
def packing():
    return dense_disc_packing(seed=0)


def degree(pairs: np.ndarray, n: int) -> np.ndarray:
    return np.bincount(pairs.ravel(), minlength=n)


def interior(points: np.ndarray, margin: float) -> np.ndarray:
    lo, hi = points.min(axis=0), points.max(axis=0)
    return ((points > lo + margin) & (points < hi - margin)).all(axis=1)


def length_ratio(x, r, pairs):
    """|x_j - x_i| / (r_i + r_j) per pair."""
    i, j = pairs.T
    return np.linalg.norm(x[j] - x[i], axis=1) / (r[i] + r[j])


# --- Delaunay pairs -------------------------------------------------------------------------


def test_triangular_lattice_has_coordination_six_inside():
    # Reference: the Delaunay triangulation of a triangular lattice is the lattice
    # itself, six neighbours at distance a for every interior point.
    points = triangular_lattice()
    pairs = delaunay_pairs(points)
    assert pairs.dtype == np.int64 and pairs.shape[1] == 2
    assert (pairs[:, 0] < pairs[:, 1]).all()
    assert len(np.unique(pairs, axis=0)) == len(pairs)
    inside = interior(points, 2 * SPACING)
    assert inside.sum() > 100
    assert (degree(pairs, len(points))[inside] == 6).all()
    both_inside = inside[pairs].all(axis=1)
    lengths = np.linalg.norm(points[pairs[:, 1]] - points[pairs[:, 0]], axis=1)
    np.testing.assert_allclose(lengths[both_inside], SPACING, rtol=1e-12)


def test_square_lattice_is_degenerate_but_triangulated():
    # Reference: four cocircular points per square, so either diagonal is Delaunay.
    # Qhull picks one per square: every point keeps its 4 axis neighbours, a point
    # has 4 to 8 pairs, and the interior mean z lies between 4 and 6.
    points = square_lattice()
    pairs = delaunay_pairs(points)
    inside = interior(points, 2 * SPACING)
    z_inside = degree(pairs, len(points))[inside]
    assert (z_inside >= 4).all() and (z_inside <= 8).all()
    assert 4 <= z_inside.mean() <= 6
    lengths = np.linalg.norm(points[pairs[:, 1]] - points[pairs[:, 0]], axis=1)
    axis = np.isclose(lengths, SPACING)
    assert (degree(pairs[axis], len(points))[inside] == 4).all()
    assert np.isclose(lengths[~axis], math.sqrt(2) * SPACING).all()


def test_collinear_and_tiny_inputs_give_the_chain():
    points = np.array([[0.0, 0.0], [2.0, 2.0], [1.0, 1.0], [3.0, 3.0]])
    assert delaunay_pairs(points).tolist() == [[0, 2], [1, 2], [1, 3]]
    assert delaunay_pairs(points[:2]).tolist() == [[0, 1]]
    assert delaunay_pairs(points[:1]).shape == (0, 2)
    with pytest.raises(ValueError, match="share a centre"):
        delaunay_pairs(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]))


# --- hull slivers ---------------------------------------------------------------------------


def test_plain_triangulation_of_a_random_packing_has_long_hull_slivers(packing):
    # The premise of docs/model.md section 6: without filtering, the free surface carries edges
    # many diameters long.
    x, r, _ = packing
    assert length_ratio(x, r, delaunay_pairs(x)).max() > 10


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mirror_rule_removes_the_long_hull_edges_and_leaves_the_bulk(seed):
    x, r, box = dense_disc_packing(seed=seed)
    pairs = delaunay_pairs(x)
    kept, dropped = drop_hull_slivers(x, pairs, r, box, rule="mirror")
    assert dropped.rule == "mirror" and dropped.count == len(pairs) - len(kept) > 0
    # Every convex-hull edge longer than 2.5 (r_i + r_j) is gone.
    hull = np.sort(Delaunay(x).convex_hull, axis=1)
    long_hull = {tuple(e) for e in hull[length_ratio(x, r, hull) > 2.5]}
    assert long_hull and not long_hull & {tuple(e) for e in kept}
    # Only surface pairs are touched: a circle through two particles farther than
    # 2 d from the walls that is empty of particles cannot reach a mirror image.
    bulk = bulk_particles(x, r, box)
    assert not bulk[dropped.pairs].all(axis=1).any()
    # The longest kept pair: about 2-3.5 (r_i + r_j) in these packings (voids
    # between small discs and gaps along a wall are genuine Voronoi neighbours, so
    # the mirror rule alone does not bound it by 2.5), against 10-30 unfiltered.
    assert length_ratio(x, r, kept).max() < 4


def test_length_rule_bounds_every_pair(packing):
    x, r, box = packing
    pairs = delaunay_pairs(x)
    kept, dropped = drop_hull_slivers(x, pairs, r, rule="length", max_bond_length_factor=2.5)
    assert length_ratio(x, r, kept).max() <= 2.5
    assert (length_ratio(x, r, dropped.pairs) > 2.5).all()
    assert dropped.rule == "length" and dropped.count + len(kept) == len(pairs)
    kept, dropped = drop_hull_slivers(x, pairs, rule="none")
    assert dropped.count == 0 and np.array_equal(kept, pairs)


def test_unknown_rule_is_refused(packing):
    x, r, box = packing
    with pytest.raises(ValueError, match=r"rule: must be one of mirror, length, none \(got 'x'\)"):
        drop_hull_slivers(x, delaunay_pairs(x), r, box, rule="x")


# --- Voronoi sections -----------------------------------------------------------------------


def test_triangular_lattice_sections_are_hexagon_sides():
    # Reference: Voronoi cells of a triangular lattice are regular hexagons whose
    # side, the dual of a lattice edge of length a, is a / sqrt(3).
    points = triangular_lattice()
    pairs = delaunay_pairs(points)
    box = default_box(points, np.full(len(points), SPACING / 2))
    sections = voronoi_sections(points, pairs, box)
    both_inside = interior(points, 2 * SPACING)[pairs].all(axis=1)
    assert both_inside.sum() > 300
    np.testing.assert_allclose(sections[both_inside], SPACING / math.sqrt(3), rtol=1e-9)


def test_square_lattice_sections_are_cell_sides_and_diagonals_are_empty():
    # Reference: square cells of side a; a diagonal's dual is a single vertex.
    points = square_lattice()
    pairs = delaunay_pairs(points)
    sections = voronoi_sections(points, pairs, box=(-0.5, -0.5, 14.5, 14.5))
    lengths = np.linalg.norm(points[pairs[:, 1]] - points[pairs[:, 0]], axis=1)
    side = np.isclose(lengths, SPACING)
    np.testing.assert_allclose(sections[side], SPACING, rtol=1e-9)  # the box cuts at a / 2
    assert (sections[~side] < 1e-9).all()


def boundary_widths(x: np.ndarray, box) -> tuple[np.ndarray, np.ndarray]:
    """Brute force: the width of each particle's cell along each box side, and its distance.

    On a side, parametrised by ``t``, the points nearest to particle ``p`` satisfy
    ``(t - t_p)^2 + d_p^2 <= (t - t_q)^2 + d_q^2`` for all ``q``: linear in ``t``,
    so the cell's trace is an interval. Returns (4, n) widths and distances.
    """
    xmin, ymin, xmax, ymax = box
    sides = [
        (x[:, 1], x[:, 0] - xmin, ymin, ymax),
        (x[:, 1], xmax - x[:, 0], ymin, ymax),
        (x[:, 0], x[:, 1] - ymin, xmin, xmax),
        (x[:, 0], ymax - x[:, 1], xmin, xmax),
    ]
    widths, distances = [], []
    for t, d, start, end in sides:
        slope = t[None, :] - t[:, None]  # [p, q]: 2 t (t_q - t_p) <= rhs
        rhs = (t**2 + d**2)[None, :] - (t**2 + d**2)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = rhs / (2 * slope)
        upper = np.where(slope > 0, bound, np.inf).min(axis=1)
        lower = np.where(slope < 0, bound, -np.inf).max(axis=1)
        blocked = ((slope == 0) & (rhs < 0)).any(axis=1)
        width = np.clip(np.minimum(upper, end) - np.maximum(lower, start), 0, None)
        widths.append(np.where(blocked, 0.0, width))
        distances.append(d)
    return np.array(widths), np.array(distances)


def test_clipped_cells_tile_the_box(packing):
    # Reference: the clipped Voronoi cells tile the box. A cell's area is the sum
    # over its sides of (1/2) side length x distance from the centre to the side;
    # a ridge (i, j) lies |x_i - x_j| / 2 from both centres, so the pairs give
    # sum l_ij |x_i - x_j| / 2 and the box sides add sum (1/2) width d.
    x, r, box = packing
    pairs, _ = drop_hull_slivers(x, delaunay_pairs(x), r, box, rule="mirror")
    sections = voronoi_sections(x, pairs, box)
    assert (sections > 0).all()
    distance = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    widths, to_side = boundary_widths(x, box)
    area = np.sum(sections * distance) / 2 + np.sum(widths * to_side) / 2
    box_area = (box[2] - box[0]) * (box[3] - box[1])
    assert area == pytest.approx(box_area, rel=1e-9)
    # Each side is covered once by the cells' traces.
    np.testing.assert_allclose(widths.sum(axis=1), [box[3], box[3], box[2], box[2]], rtol=1e-9)


def test_pairs_the_mirror_rule_drops_have_empty_clipped_duals(packing):
    x, r, box = packing
    _, dropped = drop_hull_slivers(x, delaunay_pairs(x), r, box, rule="mirror")
    assert (voronoi_sections(x, dropped.pairs, box) == 0).all()


def test_box_must_contain_the_centres(packing):
    x, r, box = packing
    with pytest.raises(ValueError, match="strictly inside"):
        voronoi_sections(x, delaunay_pairs(x), (0.0, 0.0, 1.0, 1.0))


def test_radius_sections():
    # docs/model.md section 5.2, section: radius: S = 2 R / n_pts.
    np.testing.assert_allclose(radius_sections([0.5, 1.0], 2), [0.5, 1.0])
    np.testing.assert_allclose(radius_sections([0.6], 3), [0.4])


# --- reduced coordination -------------------------------------------------------------------


@pytest.fixture(scope="module")
def full_network(packing):
    x, r, box = packing
    return build_network(x, r, box)


@pytest.mark.parametrize("z_target", [3.0, 4.0, 5.0])
def test_reduction_reaches_the_target_within_one_pair(full_network, z_target):
    n = full_network.stats["n_particles"]
    reduced = reduce_to_coordination(full_network.pairs, n, z_target, seed=7)
    z, _ = coordination(reduced, n, np.ones(n, dtype=bool))
    # round(z N / 2) pairs: |z - target| <= 1 / N, never below it by more than 2 / N.
    assert abs(z - z_target) <= 1 / n
    keys = {tuple(p) for p in full_network.pairs}
    assert all(tuple(p) in keys for p in reduced)
    assert len(np.unique(reduced, axis=0)) == len(reduced)


def test_reduction_is_seeded(full_network):
    n = full_network.stats["n_particles"]
    a = reduce_to_coordination(full_network.pairs, n, 4.0, seed=1)
    b = reduce_to_coordination(full_network.pairs, n, 4.0, seed=1)
    c = reduce_to_coordination(full_network.pairs, n, 4.0, seed=2)
    assert np.array_equal(a, b)
    assert len(a) == len(c) and not np.array_equal(a, c)


def test_reduction_to_the_full_z_keeps_everything(full_network):
    n = full_network.stats["n_particles"]
    z_full = 2 * full_network.n_pairs / n
    kept = reduce_to_coordination(full_network.pairs, n, z_full, seed=0)
    assert np.array_equal(kept, full_network.pairs)
    assert len(reduce_to_coordination(full_network.pairs, n, 0.0, seed=0)) == 0


@pytest.mark.parametrize("z_target", [6.0, -0.5, math.nan])
def test_reduction_refuses_a_target_out_of_range(full_network, packing, z_target):
    n = full_network.stats["n_particles"]
    z_full = 2 * full_network.n_pairs / n
    bound = f"{math.floor(z_full * 1e4) / 1e4:g}"
    message = f"z: must be between 0 and {bound} (got {z_target!r})"
    with pytest.raises(ValueError) as caught:
        reduce_to_coordination(full_network.pairs, n, z_target, seed=0)
    assert str(caught.value) == message
    with pytest.raises(ValueError, match=r"^z: must be between 0 and "):
        build_network(*packing, z=z_target)


def test_coordination_over_all_and_bulk_particles():
    # Triangular lattice: z_bulk = 6 exactly; z = 2 n_pairs / N < 6 (the surface).
    points = triangular_lattice()
    radii = np.full(len(points), SPACING / 2)
    pairs = delaunay_pairs(points)
    z, z_bulk = coordination(pairs, len(points), centres=points, radii=radii)
    assert z == 2 * len(pairs) / len(points) < 6
    assert z_bulk == 6.0
    mask = np.zeros(len(points), dtype=bool)
    assert math.isnan(coordination(pairs, len(points), mask)[1])
    with pytest.raises(ValueError, match="bulk_mask"):
        coordination(pairs, len(points))


def test_bulk_particles_are_two_mean_diameters_from_the_sides():
    points = np.array([[1.5, 5.0], [1.99, 5.0], [2.01, 5.0], [5.0, 5.0], [5.0, 8.1]])
    radii = np.full(5, 0.5)  # mean diameter 1: the bulk is more than 2 from every side
    box = (0.0, 0.0, 10.0, 10.0)
    assert bulk_particles(points, radii, box).tolist() == [False, False, True, True, False]


# --- the whole network ----------------------------------------------------------------------


def test_build_network_records_how_it_was_built(full_network, packing):
    x, r, box = packing
    net = full_network
    stats = net.stats
    assert net.pairs.shape == (net.n_pairs, 2)
    assert net.section.shape == net.R.shape == (net.n_pairs,)
    assert stats["n_delaunay"] == len(delaunay_pairs(x))
    assert stats["sliver_rule"] == "mirror" and stats["section"] == "voronoi"
    assert stats["n_dropped_slivers"] > 0
    total = stats["n_after_reduction"] + stats["n_dropped_slivers"] + stats["n_zero_section"]
    assert total == stats["n_delaunay"]
    assert stats["n_after_reduction"] == net.n_pairs == stats["n_full"]
    assert stats["z"] == 2 * net.n_pairs / len(x)
    assert stats["z_bulk"] > stats["z"]  # the surface is less coordinated
    # Voronoi sections per interaction and cohesion radii (docs/model.md sections 5.1, 5.2).
    np.testing.assert_allclose(net.section, voronoi_sections(x, net.pairs, box) / 2)
    np.testing.assert_allclose(net.R, np.minimum(r[net.pairs[:, 0]], r[net.pairs[:, 1]]))


def test_build_network_without_sliver_rule_drops_the_same_pairs_as_empty_sections(packing):
    # The mirror rule keeps exactly the pairs with a nonempty clipped dual, so with
    # rule "none" the zero-section drop removes the same pairs.
    x, r, box = packing
    mirror = build_network(x, r, box, rule="mirror")
    none = build_network(x, r, box, rule="none")
    assert none.stats["n_dropped_slivers"] == 0
    assert none.stats["n_zero_section"] == mirror.stats["n_dropped_slivers"]
    assert np.array_equal(none.pairs, mirror.pairs)


def test_build_network_radius_sections_and_reduction(packing):
    x, r, box = packing
    net = build_network(x, r, box, section="radius", R_over_r=2.0, z=4.0, seed=3, n_pts=2)
    R = 2.0 * np.minimum(r[net.pairs[:, 0]], r[net.pairs[:, 1]])
    np.testing.assert_allclose(net.R, R)
    np.testing.assert_allclose(net.section, 2 * R / 2)
    assert net.stats["n_zero_section"] == 0 and net.stats["section"] == "radius"
    assert abs(net.stats["z"] - 4.0) <= 1 / len(x)
    assert net.stats["z_target"] == 4.0 and net.stats["n_full"] > net.n_pairs
    again = build_network(x, r, box, section="radius", R_over_r=2.0, z=4.0, seed=3)
    assert np.array_equal(net.pairs, again.pairs)


def test_build_network_on_a_square_lattice():
    # Degenerate input end to end: diagonals have an empty dual and are dropped.
    points = square_lattice()
    net = build_network(points, np.full(len(points), SPACING / 2))
    assert (net.section > 0).all()
    assert net.stats["n_zero_section"] > 0
    assert 4 <= net.stats["z_bulk"] <= 6


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"section": "area"},
         r"section: must be one of diameter, voronoi, radius, edge \(got 'area'\)"),
        ({"rule": "hull"}, r"rule: must be one of mirror, length, none \(got 'hull'\)"),
        ({"n_pts": 0}, r"n_pts: must be 1 or 2 in 2D \(got 0\)"),
        ({"R_over_r": -1.0}, r"R_over_r: must be >= 0 \(got -1.0\)"),
        ({"section": "radius", "R_over_r": 0.0}, r"R_over_r: section radius needs"),
    ],
)
def test_build_network_refuses_bad_options(packing, kwargs, message):
    x, r, box = packing
    with pytest.raises(ValueError, match=message):
        build_network(x, r, box, **kwargs)


# --- fabric ---------------------------------------------------------------------------------


def angles_to_normals(theta: np.ndarray) -> np.ndarray:
    return np.column_stack([np.cos(theta), np.sin(theta)])


def test_fabric_anisotropy_of_simple_sets():
    # a = 2 (F1 - F2) / (F1 + F2): all parallel F = diag(1, 0) -> 2; equally spaced
    # angles F = I / 2 -> 0; a fraction f along x, the rest along y -> 2 |2 f - 1|.
    parallel = np.tile([[0.6, 0.8]], (10, 1))
    assert fabric_anisotropy(parallel) == pytest.approx(2.0)
    assert fabric_anisotropy(np.vstack([parallel, -parallel])) == pytest.approx(2.0)
    assert fabric_anisotropy(3.0 * parallel) == pytest.approx(2.0)  # normalised first
    spaced = angles_to_normals(np.arange(7) * np.pi / 7)
    assert fabric_anisotropy(spaced) == pytest.approx(0.0, abs=1e-12)
    mixed = np.array([[1.0, 0.0]] * 3 + [[0.0, 1.0]])
    assert fabric_anisotropy(mixed) == pytest.approx(1.0)


def test_fabric_anisotropy_of_random_directions():
    # For N independent uniform angles, F1 - F2 = |(<cos 2t>, <sin 2t>)| with each
    # component of variance 1 / (2 N): a = 2 (F1 - F2) is Rayleigh distributed with
    # scale s = sqrt(2 / N), mean s sqrt(pi / 2) = sqrt(pi / N), standard deviation
    # s sqrt((4 - pi) / 2), and P(a > k / sqrt(N)) = exp(-k^2 / 4). A 3 / sqrt(N)
    # bound fails for 1 seed in 10, so a single set is held to 5 / sqrt(N) (fails
    # for 1 seed in 500); the mean of M sets is held to its prediction within
    # 4 standard errors.
    rng = np.random.default_rng(12)
    n, m = 1000, 200
    a = np.array(
        [fabric_anisotropy(angles_to_normals(rng.uniform(0, 2 * np.pi, n))) for _ in range(m)]
    )
    assert a[0] < 5 / math.sqrt(n)
    scale = math.sqrt(2 / n)
    standard_error = scale * math.sqrt((4 - math.pi) / 2) / math.sqrt(m)
    assert abs(a.mean() - math.sqrt(math.pi / n)) < 4 * standard_error


def test_fabric_of_the_triangular_lattice_network_is_isotropic():
    # Each interior point's six pairs point along three directions 60 degrees
    # apart, so their F is I / 2 exactly.
    points = triangular_lattice()
    pairs = delaunay_pairs(points)
    inside = interior(points, 2 * SPACING)
    around = pairs[inside[pairs[:, 0]] | inside[pairs[:, 1]]]
    count = inside[around[:, 0]].astype(int) + inside[around[:, 1]]  # once per interior end
    normals = np.repeat(pair_normals(points, around), count, axis=0)
    assert fabric_anisotropy(normals) == pytest.approx(0.0, abs=1e-9)


def test_orientation_histogram_folds_directions_into_zero_to_pi():
    normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, 1.0]])
    counts, edges = orientation_histogram(normals, bins=36)
    assert counts.shape == (36,) and edges.shape == (37,)
    assert edges[0] == 0.0 and edges[-1] == pytest.approx(np.pi)
    assert counts.sum() == 5
    assert counts[0] == 2 and counts[18] == 2 and counts[9] == 1


def test_diameter_sections_do_not_depend_on_R(packing):
    """S = 2 min(r_i, r_j) / n_pts: the same network and sections at any R/r, the
    radius rule's sections at R/r = 1 exactly, and paste at R/r = 0."""
    centres, radii, box = packing
    nets = {R: build_network(centres, radii, box, section="diameter", R_over_r=R)
            for R in (0.0, 1.0, 2.0)}
    radius = build_network(centres, radii, box, section="radius", R_over_r=1.0)
    r_min = np.minimum(radii[radius.pairs[:, 0]], radii[radius.pairs[:, 1]])
    for net in nets.values():
        np.testing.assert_array_equal(net.pairs, radius.pairs)
        np.testing.assert_array_equal(net.section, diameter_sections(r_min, 2))
    np.testing.assert_array_equal(nets[1.0].section, radius.section)
    assert np.all(nets[0.0].section > 0)
    np.testing.assert_array_equal(nets[2.0].R, 2.0 * r_min)


def test_each_section_rule_reaches_the_bonds():
    """cdem.prep.sample.sections_used, what pack and compress hand to bond_rows: the
    stored Voronoi sections, 2 r_min / n_pts, or None (bond_rows's 2 R / n_pts)."""
    from cdem.prep.sample import sections_used
    from cdem.spec import CohesionSpec

    stored = np.array([0.3, 0.7])
    ri, rj = np.array([0.5, 0.4]), np.array([0.45, 0.6])
    got = sections_used(CohesionSpec(section="voronoi"), stored, ri, rj)
    np.testing.assert_array_equal(got, stored)
    got = sections_used(CohesionSpec(section="diameter", R_over_r=2.0, n_pts=2), stored, ri, rj)
    np.testing.assert_array_equal(got, [0.45, 0.4])  # 2 min(r_i, r_j) / 2, whatever R/r
    assert sections_used(CohesionSpec(section="radius"), stored, ri, rj) is None
