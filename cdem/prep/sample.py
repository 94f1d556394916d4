"""From a packed sample to ``sample.h5`` and back to a Scene.

:func:`sample_contents` adds the cohesive network (docs/model.md section 6) and the
statistics to a :class:`cdem.prep.packing.Packed`; :func:`scene_from_sample`
rebuilds the bonded sample between its platens for an experiment.
"""

from __future__ import annotations

import math

import numpy as np

from cdem.engine.laws.cohesion import bond_rows
from cdem.engine.layout import BOND_COLUMNS, KIND_DISC, KIND_POLYGON
from cdem.geometry import box as box_vertices
from cdem.geometry import polygon_properties
from cdem.io.sample import ORIENTATION_BINS, phi_bases
from cdem.prep.gaps import gap_statistics
from cdem.prep.network import (
    build_network,
    diameter_sections,
    fabric_anisotropy,
    orientation_histogram,
    pair_normals,
)

# Platen thickness [d] of the experiments' top and bottom walls.
PLATEN_THICKNESS = 4.0



def grain_arrays(shapes, positions, angles, density) -> dict:
    """The ``/grains`` datasets of a sample."""
    n = len(shapes)
    kind = np.zeros(n, np.int64)
    radius, area, inertia = np.zeros(n), np.zeros(n), np.zeros(n)
    vcount = np.zeros(n, np.int64)
    verts = []
    for k, s in enumerate(shapes):
        if isinstance(s, float):
            kind[k], radius[k] = KIND_DISC, s
            area[k] = math.pi * s * s
            inertia[k] = density * 0.5 * area[k] * s * s
        else:
            kind[k] = KIND_POLYGON
            local, a, _, polar = polygon_properties(s)
            area[k], inertia[k] = a, density * polar
            vcount[k] = len(local)
            verts.append(local)
    vstart = np.concatenate(([0], np.cumsum(vcount)[:-1])).astype(np.int64)
    return {"kind": kind, "position": np.asarray(positions, float),
            "angle": np.asarray(angles, float), "radius": radius, "vstart": vstart,
            "vcount": vcount,
            "vertices": np.concatenate(verts) if verts else np.zeros((0, 2)),
            "area": area, "mass": density * area, "inertia": inertia,
            "equivalent_radius": np.sqrt(area / math.pi), "density": float(density)}


def sections_used(cohesion, stored, r_i, r_j, edge=None):
    """The paste section per pair that :func:`bond_rows` takes for the spec's rule.

    ``voronoi``: the sample's stored sections; ``edge``: a voronoi rock's stored shared
    edges over ``n_pts`` (``edge``); ``diameter``: ``2 min(r_i, r_j) / n_pts``
    (:func:`cdem.prep.network.diameter_sections`); ``radius``: ``None``, which
    :func:`bond_rows` reads as ``2 R / n_pts``. ``r_i, r_j`` are the pairs' equivalent
    radii.
    """
    if cohesion.section == "edge":
        if edge is None:
            raise ValueError("cohesion.section: edge needs a voronoi rock's shared edges, "
                             "which this sample does not store")
        return edge
    if cohesion.section == "voronoi":
        return stored
    if cohesion.section == "diameter":
        return diameter_sections(np.minimum(r_i, r_j), cohesion.n_pts)
    return None


def network_for(positions, eq_radius, mass, box, cohesion, seed, adjacency=None) -> dict:
    """The cohesive network of the spec's ``cohesion`` section and its constants
    (``adjacency``: a voronoi rock's neighbours and shared edges, which replace the
    Delaunay pairs, :func:`cdem.prep.network.build_network`).

    A target ``z`` at or above the full network's coordination gives the full
    network (``z: 6`` is the paper's name for it; a real Delaunay network of a
    bounded sample has ``z`` a little below 6): the stats say so.
    """
    full = build_network(positions, eq_radius, box=box, section=cohesion.section, z=None,
                         R_over_r=cohesion.R_over_r, n_pts=cohesion.n_pts, seed=seed,
                         rule=cohesion.sliver_rule,
                         max_bond_length_factor=cohesion.max_bond_length_factor,
                         adjacency=adjacency)
    z_target = cohesion.z
    net = full
    if z_target is not None and z_target < full.stats["z_full"]:
        net = build_network(positions, eq_radius, box=box, section=cohesion.section,
                            z=z_target, R_over_r=cohesion.R_over_r, n_pts=cohesion.n_pts,
                            seed=seed, rule=cohesion.sliver_rule,
                            max_bond_length_factor=cohesion.max_bond_length_factor,
                            adjacency=adjacency)
    stats = dict(net.stats)
    stats["z_requested"] = z_target
    stats["full_network"] = net is full
    i, j = net.pairs[:, 0], net.pairs[:, 1]
    params = cohesion.params
    m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
    section = sections_used(cohesion, net.section, eq_radius[i], eq_radius[j], net.edge)
    return {"pairs": net.pairs, "section": net.section, "R": net.R, "stats": stats,
            "params": params, "m_eff": m_eff, "section_used": section, "edge": net.edge}


def sample_contents(packed, spec) -> dict:
    """Everything :func:`cdem.io.sample.write_sample` takes, for a packed sample."""
    grains = grain_arrays(packed.shapes, packed.positions, packed.angles, packed.density)
    n = len(packed.shapes)
    eq_r = grains["equivalent_radius"]
    x0, y0, x1, y1 = packed.box
    # phi: the grains' fraction, as always; both bases beside it (docs/model.md 7.1)
    stats_attrs = {"phi": packed.phi, **phi_bases(packed.phi, spec.packing, packed.disc_share),
                   "aspect_ratio": packed.aspect_ratio, "n_particles": n,
                   "width": x1 - x0, "height": y1 - y0}
    network = None
    z = z_bulk = 0.0
    n_pairs = n_inter = 0
    bond_normals = None
    if spec.cohesion is not None:
        c = spec.cohesion
        net = network_for(packed.positions, eq_r, grains["mass"], packed.box, c, spec.seed,
                          packed.adjacency)
        pairs = net["pairs"]
        i, j = pairs[:, 0], pairs[:, 1]
        pos, ang = grains["position"], grains["angle"]
        rows = bond_rows(pos[i], pos[j], ang[i], ang[j], eq_r[i], eq_r[j], net["m_eff"],
                         net["section_used"], net["params"])
        inter = np.repeat(pairs, net["params"].n_pts, axis=0)
        network = {"pairs": pairs, "section": net["section"], "R": net["R"],
                   "interactions": inter, "constants": rows, "columns": list(BOND_COLUMNS),
                   "stats": net["stats"]}
        if net["edge"] is not None:  # a voronoi rock's shared edges, for the edge rule
            network["edge"] = net["edge"]
        z, z_bulk = net["stats"]["z"], net["stats"]["z_bulk"]
        n_pairs, n_inter = len(pairs), len(inter)
        if len(pairs):
            bond_normals = pair_normals(pos, pairs)
    contacts = packed.contacts
    statistics = {}
    edges = None
    fabric_c = fabric_b = math.nan
    if len(contacts):
        counts, edges = orientation_histogram(contacts[:, 2:4], ORIENTATION_BINS)
        statistics["contact_histogram"] = counts
        fabric_c = fabric_anisotropy(contacts[:, 2:4])
    if bond_normals is not None:
        counts, edges = orientation_histogram(bond_normals, ORIENTATION_BINS)
        statistics["bond_histogram"] = counts
        fabric_b = fabric_anisotropy(bond_normals)
    if edges is not None:
        statistics["orientation_edges"] = edges
    for phase, rec in packed.phases.items():
        for key, value in rec.items():
            statistics[f"{phase}_{key}"] = value
    for key, value in packed.info.items():
        statistics[key] = value
    # Pairs within 1e-4, 1e-3 and 1e-2 d: how near the sample is to its contact skeleton.
    statistics.update(gap_statistics(packed.shapes, packed.positions, packed.angles))
    contact_pairs = len({(int(a), int(b)) for a, b in contacts[:, :2]}) if len(contacts) else 0
    stats_attrs.update({"z": z, "z_bulk": z_bulk, "n_pairs": n_pairs,
                        "n_interactions": n_inter, "n_contacts": len(contacts),
                        "n_contact_pairs": contact_pairs, "fabric_contacts": fabric_c,
                        "fabric_bonds": fabric_b})
    return {"attrs": stats_attrs, "grains": grains, "box": np.array(packed.box),
            "network": network, "contacts": contacts, "statistics": statistics,
            "shape": shape_contents(packed, spec.packing)}


def shape_contents(packed, packing) -> dict:
    """The ``/shape`` group of a sample: per grain the inscribed and circumscribed
    radius, the share of its circumscribed disc and the elongation
    (:func:`cdem.prep.shapes.grain_measures`), and as attributes the shape's name and
    the means (the disc share over all grains' areas: the disc basis's ratio)."""
    from cdem.prep.shapes import grain_measures

    m = grain_measures(packed.shapes)
    area = packed.areas
    disc = np.pi * m["circumradius"] ** 2
    attrs = {"shape": str(packing.shape), "n_vertices": packing.n_vertices,
             "disc_share": float(area.sum() / disc.sum()),
             "inscribed_radius_mean": float(m["inscribed_radius"].mean()),
             "elongation_mean": float(m["elongation"].mean()),
             "elongation_max": float(m["elongation"].max()),
             "equivalent_diameter_mean": float(np.mean(np.sqrt(4.0 * area / np.pi)))}
    if "cell_gap" in packed.info:
        attrs["cell_gap"] = float(packed.info["cell_gap"])
    return {"datasets": m, "attrs": attrs}


def scene_from_sample(sample, spec, **scene_options):
    """A Scene with the sample's grains (bodies ``0..n-1``), the bottom and top
    platens (bodies ``n``, ``n + 1``, driven) and the cohesive network of the
    spec's ``cohesion`` section on the sample's pairs and sections.

    Returns ``(scene, bottom, top)``.
    """
    from cdem.scene import Scene
    from cdem.spec import scene_options as options

    scene = Scene(**{**options(spec), **scene_options})
    scene.set_contact("grain", "grain", spec.contact.grain_grain)
    scene.set_contact("grain", "wall", spec.contact.grain_wall)
    d = sample.density
    for k in range(sample.n_particles):
        shape = sample.shape(k)
        if isinstance(shape, float):
            scene.add_disc(shape, sample.position[k], angle=sample.angle[k], density=d,
                           material="grain")
        else:
            # The stored vertices are body-frame about the centroid: position = centroid.
            scene.add_polygon(shape, sample.position[k], angle=sample.angle[k], density=d,
                              material="grain")
    x0, y0, x1, y1 = sample.box
    t = PLATEN_THICKNESS
    span = (x1 - x0) + 2.0 * t
    bottom = scene.add_polygon(box_vertices(span, t), (0.5 * (x0 + x1), y0 - 0.5 * t),
                               material="wall", driven=True)
    top = scene.add_polygon(box_vertices(span, t), (0.5 * (x0 + x1), y1 + 0.5 * t),
                            material="wall", driven=True)
    if spec.cohesion is not None and len(sample.pairs):
        coh = spec.cohesion
        radii = np.array([scene.equivalent_radius(k) for k in range(sample.n_particles)])
        i, j = sample.pairs[:, 0], sample.pairs[:, 1]
        section = sections_used(coh, sample.section, radii[i], radii[j], sample.edge)
        scene.bond_pairs(sample.pairs, coh.params, section=section)
    return scene, bottom, top
