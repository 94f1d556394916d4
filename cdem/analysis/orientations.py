"""Orientation distributions of contact and bond normals at a snapshot of ``run.h5``.

Contact normals are those of the force-bearing contacts of the snapshot (``fn > 0``,
grains only); bond normals are the branch vectors, at the snapshot's positions, of the
cohesive interactions still intact (two per bonded pair while both hold), and
separately of the broken ones. The fabric anisotropy is that of
:func:`cdem.prep.network.fabric_anisotropy`.
"""

from __future__ import annotations

import math

import h5py
import numpy as np

from cdem.prep.network import fabric_anisotropy, orientation_histogram

BINS = 36


def snapshot_orientations(run_h5, snapshot: int = -1, bins: int = BINS) -> dict:
    """Histograms over [0, pi) and fabric anisotropies at one snapshot of a run file.

    Parameters
    ----------
    run_h5 : path or h5py.Group
        The run file, or the run file already open.
    snapshot : int
        Snapshot index, negative from the end.
    bins : int
        Number of equal bins over [0, pi).

    Returns
    -------
    dict
        ``step``, ``edges``; ``contact_histogram``, ``bond_histogram`` (intact
        interactions), ``broken_histogram`` (bins,) int; ``fabric_contacts``,
        ``fabric_bonds`` (nan when there is nothing to measure); ``n_bond_pairs``:
        the grain pairs with an intact interaction.
    """
    if isinstance(run_h5, h5py.Group):
        return _orientations(run_h5, snapshot, bins)
    with h5py.File(run_h5, "r") as f:
        return _orientations(f, snapshot, bins)


def _orientations(f: h5py.Group, snapshot: int, bins: int) -> dict:
    steps = f["particles/grains/position/step"][()]
    t = range(len(steps))[snapshot]
    pos = f["particles/grains/position/value"][t]
    n = pos.shape[0]
    off = f["contacts/offset"][()]
    rows = f["contacts/rows"][off[t]:off[t + 1]]
    cols = [c.decode() if isinstance(c, bytes) else c
            for c in f["contacts/rows"].attrs["columns"]]
    ij = f["connectivity/bonds"][()]
    alive = f["connectivity/bond_alive/value"][t].astype(bool)
    col = {c: k for k, c in enumerate(cols)}
    grain = (rows[:, col["body_i"]] < n) & (rows[:, col["body_j"]] < n) & (rows[:, col["fn"]] > 0)
    normals = rows[grain][:, [col["nx"], col["ny"]]]
    out = {"step": int(steps[t]), "edges": np.linspace(0.0, math.pi, bins + 1),
           "n_bond_pairs": len(np.unique(ij[alive], axis=0))}
    for key, vec in (("contact", normals),
                     ("bond", pos[ij[alive, 1]] - pos[ij[alive, 0]]),
                     ("broken", pos[ij[~alive, 1]] - pos[ij[~alive, 0]])):
        if len(vec):
            out[f"{key}_histogram"] = orientation_histogram(vec, bins)[0]
            if key != "broken":
                out[f"fabric_{key}s"] = fabric_anisotropy(vec)
        else:
            out[f"{key}_histogram"] = np.zeros(bins, np.int64)
            if key != "broken":
                out[f"fabric_{key}s"] = math.nan
    return out
