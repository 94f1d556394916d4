"""Gaps between grains: how close a sample is to its contact skeleton.

The paper's sample is a bonded material with few contacts (about 2 % of its
cohesive interactions at phi = 0.84, docs/model.md section 7.1); a sample near jamming has
many pairs touching or a hair apart, and those close under load. The counts of
grain pairs within 1e-4, 1e-3 and 1e-2 d tell the two apart (issue 16).

The gap of two convex polygons is their Euclidean distance when apart (the
smallest vertex-to-edge distance either way) and minus the separating-axis depth
when they overlap. Discs are taken as the 64-gon of their area (as the smoothing
does). Not a hot path: plain numpy over the candidate pairs of a k-d tree.
"""

from __future__ import annotations

import numpy as np

from cdem.prep.packing import world_outline

# The thresholds [d] the sample's statistics count pairs within (issue 16).
GAP_THRESHOLDS = (1e-4, 1e-3, 1e-2)


def world_vertices(shapes, positions, angles):
    """World-frame vertices padded to ``(n, K, 2)`` and their counts ``(n,)``; a
    polygon shorter than ``K`` repeats its first vertex."""
    worlds = [world_outline(s, positions[k], angles[k]) for k, s in enumerate(shapes)]
    counts = np.array([len(w) for w in worlds], np.int64)
    out = np.empty((len(worlds), counts.max(initial=3), 2))
    for k, w in enumerate(worlds):
        out[k, :len(w)] = w
        out[k, len(w):] = w[0]
    return out, counts


def _segment_distance(p, a, b):
    """Distance from points ``p (m, K, 1, 2)`` to segments ``a -> b (m, 1, K, 2)``."""
    e = b - a
    ee = np.einsum("...i,...i", e, e)
    u = np.einsum("...i,...i", p - a, e) / np.where(ee > 0.0, ee, 1.0)
    u = np.clip(u, 0.0, 1.0)
    d = p - (a + u[..., None] * e)
    return np.sqrt(np.einsum("...i,...i", d, d))


def _separation(P, Q):
    """Largest separation of ``Q`` from an edge line of ``P`` (separating axis), per
    pair: ``(m,)``. Zero-length (padding) edges are no axis."""
    a = P
    b = np.roll(P, -1, axis=1)
    e = b - a
    length = np.hypot(e[..., 0], e[..., 1])
    normal = np.stack((e[..., 1], -e[..., 0]), axis=-1) / np.where(length > 0, length, 1)[..., None]
    # (m, K_edges, K_vertices): signed distance of each vertex of Q from each edge line.
    d = np.einsum("mki,mvi->mkv", normal, Q) - np.einsum("mki,mki->mk", normal, a)[..., None]
    sep = d.min(axis=2)
    sep[length <= 0.0] = -np.inf
    return sep.max(axis=1)


def pair_gaps(vertices, pairs):
    """Gap [d] of each pair ``(i, j)`` of ``pairs (m, 2)`` of polygons given as
    :func:`world_vertices` pads them (convex, counter-clockwise)."""
    P, Q = vertices[pairs[:, 0]], vertices[pairs[:, 1]]
    sep = np.maximum(_separation(P, Q), _separation(Q, P))
    a, b = P[:, None, :, :], np.roll(P, -1, axis=1)[:, None, :, :]
    d_qp = _segment_distance(Q[:, :, None, :], a, b).min(axis=(1, 2))
    a, b = Q[:, None, :, :], np.roll(Q, -1, axis=1)[:, None, :, :]
    d_pq = _segment_distance(P[:, :, None, :], a, b).min(axis=(1, 2))
    return np.where(sep < 0.0, sep, np.minimum(d_qp, d_pq))


def close_pairs(shapes, positions, angles, cutoff=GAP_THRESHOLDS[-1]):
    """Grain pairs closer than ``cutoff`` [d]: ``(pairs (m, 2), gaps (m,))``."""
    from scipy.spatial import cKDTree

    vertices, _ = world_vertices(shapes, positions, angles)
    positions = np.asarray(positions, float)
    reach = np.sqrt(((vertices - positions[:, None, :]) ** 2).sum(axis=2)).max(axis=1)
    tree = cKDTree(positions)
    pairs = tree.query_pairs(2.0 * reach.max() + cutoff, output_type="ndarray")
    if len(pairs):
        centre = np.hypot(*(positions[pairs[:, 1]] - positions[pairs[:, 0]]).T)
        pairs = pairs[centre <= reach[pairs[:, 0]] + reach[pairs[:, 1]] + cutoff]
    if not len(pairs):
        return np.zeros((0, 2), np.int64), np.zeros(0)
    gaps = pair_gaps(vertices, pairs)
    keep = gaps < cutoff
    return pairs[keep].astype(np.int64), gaps[keep]


def gap_counts(shapes, positions, angles, thresholds=GAP_THRESHOLDS) -> dict:
    """``{threshold: number of grain pairs with gap < threshold}``."""
    _, gaps = close_pairs(shapes, positions, angles, max(thresholds))
    return {t: int(np.count_nonzero(gaps < t)) for t in thresholds}


def gap_statistics(shapes, positions, angles) -> dict:
    """The sample statistics' names for :func:`gap_counts`: ``pairs_within_1e-04``..."""
    return {f"pairs_within_{t:.0e}": c for t, c in gap_counts(shapes, positions, angles).items()}
