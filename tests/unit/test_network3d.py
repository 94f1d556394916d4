"""The cohesive network in 3D (cdem.prep.network on (n, 3) centres; docs/model.md
section 11): Delaunay tetrahedralisation, mirror sliver rule, Voronoi facet areas, the
reduction to z, the sections as areas, and Scene3D.bond_delaunay."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import Voronoi

from cdem import Scene3D
from cdem.prep import network as net


def test_facets_of_a_jittered_cubic_lattice_are_unit_squares():
    """Face neighbours of a cubic lattice of spacing 1 share a unit-square facet (to the
    jitter, 1e-3, times the facet's 4 sides); the other Delaunay pairs (diagonals that a
    jittered cube adds) share slivers far smaller."""
    rng = np.random.default_rng(1)
    g = np.array([(i, j, k) for i in range(4) for j in range(4) for k in range(4)], float) + 0.5
    g += rng.uniform(-1e-3, 1e-3, g.shape)
    pairs = net.delaunay_pairs(g)
    area = net.voronoi_sections(g, pairs, box=(0, 0, 0, 4, 4, 4))
    face = np.abs(np.linalg.norm(g[pairs[:, 1]] - g[pairs[:, 0]], axis=1) - 1.0) < 0.01
    assert face.sum() == 3 * 4 * 4 * 3
    np.testing.assert_allclose(area[face], 1.0, atol=8e-3)
    assert area[~face].max() < 0.05


def test_facet_areas_tile_the_box():
    """Each clipped cell's volume is ``sum (1/3) A h`` over its facets (``h`` half the
    centre distance: the facet is the bisector); over all cells it is the box's volume,
    to rounding. An independent check of the areas (facets with the mirror images
    included)."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.2, 2.8, (120, 3))
    box = (0.0, 0.0, 0.0, 3.0, 3.0, 3.0)
    mirrored = net._with_mirrors(pts, box)
    diagram = Voronoi(mirrored)
    rp = diagram.ridge_points
    keep = (rp < len(pts)).any(axis=1)
    ridges = [diagram.ridge_vertices[k] for k in np.flatnonzero(keep)]
    area = net._ridge_areas(diagram.vertices, ridges, rp[keep], mirrored)
    h = 0.5 * np.linalg.norm(mirrored[rp[keep, 1]] - mirrored[rp[keep, 0]], axis=1)
    owners = (rp[keep] < len(pts)).sum(axis=1)       # 2: a facet of two real cells
    assert (np.array([min(r) for r in ridges]) >= 0).all()
    assert math.isclose(float((owners * area * h).sum() / 3.0), 27.0, rel_tol=1e-10)


def test_build_network_3d_reduces_to_z_with_area_sections():
    rng = np.random.default_rng(2)
    pts = rng.uniform(0.0, 5.0, (300, 3))
    r = rng.uniform(0.2, 0.3, 300)
    full = net.build_network(pts, r, section="diameter")
    assert full.stats["n_pts"] == 3 and len(full.stats["box"]) == 6
    rmin = np.minimum(r[full.pairs[:, 0]], r[full.pairs[:, 1]])
    np.testing.assert_allclose(full.section, math.pi * rmin ** 2 / 3, rtol=1e-15)
    reduced = net.build_network(pts, r, section="radius", z=5.0, R_over_r=0.5, seed=4)
    assert abs(reduced.stats["z"] - 5.0) <= 1.0 / 300
    np.testing.assert_allclose(reduced.section, math.pi * reduced.R ** 2 / 3, rtol=1e-15)
    vor = net.build_network(pts, r, section="voronoi")
    assert (vor.section > 0).all() and vor.stats["n_zero_section"] >= 0
    with pytest.raises(ValueError, match="edge and adjacency are 2D's"):
        net.build_network(pts, r, section="edge")
    with pytest.raises(ValueError, match=r"box: must be \(xmin, ymin, zmin"):
        net.build_network(pts, r, box=(0, 0, 5, 5))


def test_scene3d_bond_delaunay_bonds_three_interactions_a_pair():
    rng = np.random.default_rng(5)
    s = Scene3D()
    for p in rng.uniform(0.0, 4.0, (60, 3)):
        s.add_sphere(0.2, position=p)
    s.add_plane(point=(0, 0, -1))
    stats = s.bond_delaunay(section="voronoi", z=5.0, E=2.0)
    assert s.n_interactions == 3 * stats["n_after_reduction"]
    assert abs(stats["z"] - 5.0) <= 1.0 / 60   # the plane is not a particle
    table = s.bonds()
    assert table.body_i.max() < 60 and table.body_j.max() < 60
