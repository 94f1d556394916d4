"""The paper's behaviour, read off a finished compression run (issue 16).

:func:`run_behaviour` reads a run directory (``stress_strain.csv``, ``summary.json``,
``sample.h5`` and the snapshots of ``run.h5``) and returns what the paper says of its
benchmark, as numbers:

- contacts: grain pairs within 1e-4 d (touching) at the first loading row and at half
  the peak stress, against the cohesive interactions (the paper: about 2 %);
- platens: grains on each platen per d of width;
- the elastic part: ``E_M``, its ``R^2``, ``nu_M``, the interactions broken at half
  the peak;
- quasi-statics: the largest platen mismatch up to the peak (interval means);
- the post-peak: the drop after the peak, the secondary peaks and their amplitude;
- the fracture pattern, from the breakages' positions: their concentration on the
  sample's diagonals (:func:`diagonal_concentration`), their localisation
  (:func:`localisation`), their shares in the top and bottom fifths of the height
  (:func:`fifths`) and their sequence before the peak (:func:`breakage_sequence`, on
  events: :func:`breakage_events`, :func:`event_clustering`);
- the platens' quasi-static check up to 90 % of the peak (:func:`mismatch_up_to`) and
  the residual stiffness after the peak (:func:`residual_stiffness`);
- the anisotropy that isotropic normals show by chance (:func:`random_fabric`);
- how the post-peak crack deforms: the area and shear strain of the grain-centre
  triangles that the broken pairs border (:func:`band_strain`, :func:`post_peak_band`).

Scripts (``scripts/bench_compress.py``, ``scripts/paper_reproduction.py``) use it;
nothing in a run calls it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

# A secondary peak: after the main one, a rise above the preceding minimum by more than
# this share of the peak, on a running mean of this many rows (the single rows carry
# the breakage bursts' release waves, docs/packing.md).
SECONDARY_RISE = 0.05
SECONDARY_SMOOTH_ROWS = 5
# Where the contacts are counted: half the peak stress on the way up.
HALF_PEAK = 0.5
TOUCHING = 1e-4


def secondary_peaks(stress: np.ndarray, peak_index: int, peak: float) -> int:
    """Rises after the peak of more than ``SECONDARY_RISE`` of the peak above the
    preceding minimum of the smoothed curve."""
    post = pd.Series(stress[peak_index:])
    s = post.rolling(SECONDARY_SMOOTH_ROWS, center=True, min_periods=1).mean().to_numpy()
    count, low = 0, s[0]
    for v in s[1:]:
        low = min(low, v)
        if v - low > SECONDARY_RISE * peak:
            count += 1
            low = v
    return count


def secondary_amplitude(stress: np.ndarray, peak_index: int, peak: float) -> float:
    """The largest rise after the peak above the preceding minimum of the smoothed
    curve, as a share of the peak (0: the stress never recovers)."""
    post = pd.Series(stress[peak_index:])
    s = post.rolling(SECONDARY_SMOOTH_ROWS, center=True, min_periods=1).mean().to_numpy()
    if len(s) < 2 or not peak > 0:
        return 0.0
    return float(np.max(s - np.minimum.accumulate(s)) / peak)


def _largest_mismatch(rows: pd.DataFrame, peak: float) -> dict:
    if "stress_mismatch_mean" not in rows or rows.empty:
        return {"mismatch_step": None, "mismatch_stress_over_peak": np.nan,
                "mismatch_broken_fraction": np.nan}
    k = rows.stress_mismatch_mean.abs().idxmax()
    return {"mismatch_step": int(rows.step[k]),
            "mismatch_stress_over_peak": float(rows.stress_top[k] / peak),
            "mismatch_broken_fraction": float(rows.broken_fraction[k])}


def curve_behaviour(table: pd.DataFrame) -> dict:
    """Peak, first breakage, broken share at half the peak, drop, secondary peaks and
    the platens' mismatch up to the peak (rows and interval means, share of the peak),
    from a ``stress_strain.csv`` table."""
    sig = table.stress_top.to_numpy(float)
    k = int(np.argmax(sig))
    peak = float(sig[k])
    pre = table.iloc[: k + 1]
    loaded = pre.stress_top >= 0.1 * peak
    half = int(np.argmax(sig >= HALF_PEAK * peak))
    broken = table.step[table.n_broken > 0]
    out = {
        "peak_stress": peak, "peak_step": int(table.step.iloc[k]),
        "half_peak_step": int(table.step.iloc[half]),
        "broken_fraction_half_peak": float(table.broken_fraction.iloc[half]),
        "first_breakage_step": int(broken.iloc[0]) if len(broken) else None,
        "drop_after_peak": float((peak - sig[k:].min()) / peak) if peak > 0 else np.nan,
        "secondary_peaks": secondary_peaks(sig, k, peak),
        "secondary_amplitude": secondary_amplitude(sig, k, peak),
        "final_stress_over_peak": float(sig[-1] / peak) if peak > 0 else np.nan,
        "platen_mismatch_pre_peak": float(
            (pre.stress_top - pre.stress_bottom).abs()[loaded].max() / peak),
        "platen_mismatch_mean_pre_peak": (
            float(pre.stress_mismatch_mean.abs()[loaded].max() / peak)
            if "stress_mismatch_mean" in pre else np.nan),
        # where that largest interval-mean mismatch is, and what had broken by then
        **_largest_mismatch(pre[loaded], peak),
        "final_strain": float(table.strain.iloc[-1]),
    }
    return out


def _snapshot_index(steps: np.ndarray, step: int) -> int:
    return int(np.argmin(np.abs(steps - step)))


def touching_pairs(run_dir: Path, sample, step: int) -> tuple[int, int]:
    """Grain pairs within :data:`TOUCHING` at the snapshot nearest ``step``, and that
    snapshot's step."""
    import h5py

    from cdem.prep.gaps import close_pairs

    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        g = f["particles/grains"]
        steps = g["position/step"][()]
        k = _snapshot_index(steps, step)
        pos = g["position/value"][k]
        ang = g["orientation/value"][k]
    shapes = [sample.shape(i) for i in range(sample.n_particles)]
    pairs, _ = close_pairs(shapes, pos, ang, TOUCHING)
    return len(pairs), int(steps[k])


def run_behaviour(run_dir: Path) -> dict:
    """Everything :mod:`this module <cdem.analysis.behaviour>` lists, for one run."""
    from cdem.io.sample import read_sample

    run_dir = Path(run_dir)
    table = pd.read_csv(run_dir / "stress_strain.csv")
    summary = json.loads((run_dir / "summary.json").read_text())
    sample = read_sample(run_dir / "sample.h5")
    out = curve_behaviour(table)
    n_inter = int(summary.get("n_interactions") or sample.attrs["n_interactions"])
    start, start_step = touching_pairs(run_dir, sample, int(table.step.iloc[1]))
    half, half_step = touching_pairs(run_dir, sample, out["half_peak_step"])
    width = float(sample.box[2] - sample.box[0])
    st = sample.statistics
    out.update({
        "E_M": summary["E_M"], "E_M_r2": summary["E_M_r2"], "nu_M": summary["nu_M"],
        "peak_strain": summary["peak_strain"], "n_interactions": n_inter,
        "touching_start": start / n_inter, "touching_start_step": start_step,
        "touching_half_peak": half / n_inter, "touching_half_peak_step": half_step,
        "active_contacts_start": int(table.n_contacts.iloc[1]),
        "platen_bottom_per_d": float(st["n_bottom_platen"]) / width,
        "platen_top_per_d": float(st["n_top_platen"]) / width,
        "width": width, "phi": summary["phi"], "steps": summary["steps"],
        "stop_reason": summary["stop_reason"], "wall_time_s": summary["wall_time_s"],
    })
    for t in ("1e-04", "1e-03", "1e-02"):
        key = f"pairs_within_{t}"
        if key in st:
            out[key] = int(st[key])
    return out


# The fracture pattern. A breakage within this share of the sample's width of one of its
# diagonals is "on a diagonal" (the paper's two cones from the platens meet there).
DIAGONAL_BAND = 0.1
# Localisation: the share of the breakages in the densest LOCAL_TOP of the cells of a
# LOCAL_CELLS grid over the sample (uniform: LOCAL_TOP; one crack: close to 1).
LOCAL_CELLS = (10, 12)
LOCAL_TOP = 0.1


def breakage_positions(run_dir: Path, up_to_step: int | None = None) -> np.ndarray:
    """``(k, 2)`` where the run's interactions broke (``run.h5``, ``/breakages``), up to
    ``up_to_step`` when given."""
    import h5py

    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        b = f["breakages"]
        xy = np.column_stack((b["x"][()], b["y"][()]))
        step = b["step"][()]
    return xy if up_to_step is None else xy[step <= up_to_step]


def _distance_to_diagonals(xy: np.ndarray, box) -> np.ndarray:
    x0, y0, x1, y1 = box
    a, b = np.array([x0, y0]), np.array([x1, y1])
    c, d = np.array([x0, y1]), np.array([x1, y0])

    def to_line(p, q):
        t = (q - p) / np.linalg.norm(q - p)
        r = xy - p
        return np.abs(r[:, 0] * t[1] - r[:, 1] * t[0])

    return np.minimum(to_line(a, b), to_line(c, d))


def diagonal_concentration(xy: np.ndarray, box, band: float = DIAGONAL_BAND) -> float:
    """The share of the breakages within ``band x width`` of a diagonal of ``box``
    ``(x0, y0, x1, y1)``, over the share of the box's area that band covers: 1 for
    breakages spread evenly, above 1 when they follow the diagonals. Breakages outside
    the box (fragments) are left out; nan without breakages."""
    x0, y0, x1, y1 = box
    inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    xy = xy[inside]
    if len(xy) == 0:
        return float("nan")
    half = band * (x1 - x0)
    gx, gy = np.meshgrid(np.linspace(x0, x1, 400), np.linspace(y0, y1, 480))
    grid = np.column_stack((gx.ravel(), gy.ravel()))
    area = float(np.mean(_distance_to_diagonals(grid, box) <= half))
    return float(np.mean(_distance_to_diagonals(xy, box) <= half) / area)


def crack_axis(xy: np.ndarray) -> tuple[float, float]:
    """The principal axis of a cloud of breakage points: ``(angle, elongation)``, the
    angle in degrees between the axis and the x axis (0: a crack across a vertical
    loading axis, 90: along it) and the ratio of the larger to the smaller variance
    about the mean (1: no direction; a single straight crack gives a large value, two
    crossing cracks or a diffuse cloud a small one, where the angle means little).
    ``(nan, nan)`` below three points, for coincident points or a non-finite one."""
    xy = np.asarray(xy, float)
    if len(xy) < 3 or not np.isfinite(xy).all():
        return float("nan"), float("nan")
    c = xy - xy.mean(axis=0)
    w, v = np.linalg.eigh(c.T @ c / len(c))
    if not w[1] > 0:  # the points coincide: no axis
        return float("nan"), float("nan")
    axis = v[:, 1]
    angle = float(np.degrees(np.arctan2(abs(axis[1]), abs(axis[0]))))
    return angle, float(w[1] / w[0]) if w[0] > 0 else float("inf")


def triangle_strains(p0: np.ndarray, p1: np.ndarray, tri: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per triangle ``tri`` (k, 3) of grain centres: its area at ``p0``, its area strain
    ``A1 / A0 - 1`` and its largest engineering shear strain ``gamma = 2 sqrt(((e_xx -
    e_yy) / 2)^2 + e_xy^2)`` of the symmetric part of ``F - I`` from ``p0`` to ``p1``
    (``F`` maps the triangle's two edges; a rigid translation gives 0, 0)."""
    e0 = np.stack((p0[tri[:, 1]] - p0[tri[:, 0]], p0[tri[:, 2]] - p0[tri[:, 0]]), axis=2)
    e1 = np.stack((p1[tri[:, 1]] - p1[tri[:, 0]], p1[tri[:, 2]] - p1[tri[:, 0]]), axis=2)
    det0 = np.linalg.det(e0)
    area0 = 0.5 * np.abs(det0)
    strain = np.linalg.det(e1) / det0 - 1.0
    f = e1 @ np.linalg.inv(e0)
    exx, eyy = f[:, 0, 0] - 1.0, f[:, 1, 1] - 1.0
    exy = 0.5 * (f[:, 0, 1] + f[:, 1, 0])
    gamma = 2.0 * np.sqrt((0.5 * (exx - eyy)) ** 2 + exy ** 2)
    return area0, strain, gamma


def band_strain(p0: np.ndarray, p1: np.ndarray, broken: np.ndarray,
                keep: np.ndarray | None = None) -> dict:
    """How the crack deforms: over the Delaunay triangles of the grain centres ``p0``
    that have a ``broken`` pair (``(k, 2)`` grain indices) as an edge, their summed
    area's strain from ``p0`` to ``p1`` (``band_area_strain``: below 0 the band
    compacts, above 0 it dilates) and their median shear strain (``band_shear``); the
    same for every triangle (``sample_area_strain``, ``sample_shear``) and the count
    (``band_triangles``). Only the triangles whose three grains are in ``keep`` (a
    boolean per grain; all by default) count. A shear band in a dense material
    dilates; a band of collapsing pores (a compaction band) closes. nan without a
    broken pair among the triangles' edges."""
    from scipy.spatial import Delaunay

    p0 = np.asarray(p0, float)
    p1 = np.asarray(p1, float)
    tri = Delaunay(p0).simplices
    if keep is not None:
        tri = tri[np.all(np.asarray(keep, bool)[tri], axis=1)]
    if len(tri) == 0:  # a sample narrower than the side margins: nothing to measure
        return {"sample_area_strain": float("nan"), "sample_shear": float("nan"),
                "band_area_strain": float("nan"), "band_shear": float("nan"),
                "band_triangles": 0}
    area0, strain, gamma = triangle_strains(p0, p1, tri)
    n = len(p0)
    out = {"sample_area_strain": float(np.sum(area0 * (1.0 + strain)) / np.sum(area0) - 1.0),
           "sample_shear": float(np.median(gamma)),
           "band_area_strain": float("nan"), "band_shear": float("nan"),
           "band_triangles": 0}
    broken = np.asarray(broken, np.int64).reshape(-1, 2)
    if len(broken) == 0:
        return out
    keys = np.unique(np.minimum(broken[:, 0], broken[:, 1]) * n
                     + np.maximum(broken[:, 0], broken[:, 1]))
    hit = np.zeros(len(tri), bool)
    for a, b in ((0, 1), (1, 2), (0, 2)):
        e = np.minimum(tri[:, a], tri[:, b]) * n + np.maximum(tri[:, a], tri[:, b])
        hit |= np.isin(e, keys)
    if hit.any():
        a0 = area0[hit]
        out.update(band_area_strain=float(np.sum(a0 * (1.0 + strain[hit])) / np.sum(a0) - 1.0),
                   band_shear=float(np.median(gamma[hit])), band_triangles=int(hit.sum()))
    return out


# The band's triangles leave out grains within this many mean diameters of the sample's
# free sides at the last snapshot before the peak: after the peak, grains spall off the
# sides, and the triangles that join them to the sample stretch without measure (on the
# benchmark the band's area grew by 36-61 % with them in a check outside the tables, and
# shrinks by 3-4 % without).
BAND_SIDE_MARGIN = 3.0


def post_peak_band(run_dir: Path, peak_step: int, d_mean: float = 1.0) -> dict:
    """:func:`band_strain` of a run's post-peak breakages, from the last snapshot at or
    before ``peak_step`` to the last one (``band_from_step``, ``band_to_step``), on the
    grains at least :data:`BAND_SIDE_MARGIN` ``d_mean`` from the free sides."""
    import h5py

    with h5py.File(Path(run_dir) / "run.h5", "r") as f:
        g = f["particles/grains/position"]
        steps = g["step"][()]
        before = np.flatnonzero(steps <= peak_step)
        if len(before) == 0 or before[-1] == len(steps) - 1:
            return {}
        k0, k1 = int(before[-1]), len(steps) - 1
        p0, p1 = g["value"][k0], g["value"][k1]
        b = f["breakages"]
        after = b["step"][()] > peak_step
        broken = np.column_stack((b["body_i"][()][after], b["body_j"][()][after]))
    x = p0[:, 0]
    margin = BAND_SIDE_MARGIN * d_mean
    keep = (x >= x.min() + margin) & (x <= x.max() - margin)
    out = band_strain(p0, p1, broken, keep)
    out.update(band_from_step=int(steps[k0]), band_to_step=int(steps[k1]))
    return out


def localisation(xy: np.ndarray, box, cells=LOCAL_CELLS, top: float = LOCAL_TOP) -> float:
    """The share of the breakages in the densest ``top`` share of the cells of a
    ``cells`` (nx, ny) grid over ``box``: ``top`` when they are spread evenly, towards 1
    when they sit in one crack; nan without breakages in the box."""
    x0, y0, x1, y1 = box
    counts, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=cells, range=[[x0, x1], [y0, y1]])
    counts = np.sort(counts.ravel())[::-1]
    total = counts.sum()
    if total == 0:
        return float("nan")
    k = max(1, int(round(top * counts.size)))
    return float(counts[:k].sum() / total)


# The breakage sequence is read on events, not on single breakages: breakages within
# EVENT_LINK mean grain diameters of one another (chained) are one event, one piece of a
# crack. A pair's two interactions break a step apart, and a grain's bonds go together, so
# single breakages come in clusters whatever their spread; counting them one by one made a
# densest-cells share read 1.0 on the first and the last third alike (issue 24). On the
# benchmark's three packings the event counts are the same at a link of 1.5 d and of 3 d:
# the events are well apart, and the count does not hang on the link.
EVENT_LINK = 1.5


def breakage_events(xy: np.ndarray, link: float) -> np.ndarray:
    """The event of each breakage ``xy`` (n, 2): breakages chained by distances up to
    ``link`` share a label (0, 1, ... in order of first appearance)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(xy)
    if n == 0:
        return np.zeros(0, np.int64)
    pairs = cKDTree(xy).query_pairs(link, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    _, first = np.unique(labels, return_index=True)
    order = np.empty(len(first), np.int64)
    order[np.argsort(first)] = np.arange(len(first))
    return order[labels]


def _mean_nearest(points: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    d, _ = cKDTree(points).query(points, k=2)
    return float(d[:, 1].mean())


def event_clustering(centroids: np.ndarray, box, draws: int = 200, seed: int = 0) -> float:
    """How much closer the events ``centroids`` (m, 2) lie to one another than as many
    points spread uniformly over ``box`` (``draws`` seeded draws): the random points' mean
    nearest-neighbour distance over the events'. 1 for events placed at random, above 1
    when they gather, below 1 when they keep apart; nan for fewer than two events."""
    m = len(centroids)
    if m < 2:
        return float("nan")
    x0, y0, x1, y1 = box
    rng = np.random.default_rng(seed)
    rnd = np.mean([_mean_nearest(rng.uniform((x0, y0), (x1, y1), size=(m, 2)))
                   for _ in range(draws)])
    own = _mean_nearest(centroids)
    return float(rnd / own) if own > 0 else float("inf")


# The breakage sequence: the pre-peak breakages in order, split in thirds; stage I of
# the paper's Fig. 3 ends with the first third.
SEQUENCE_PARTS = 3


def breakage_sequence(xy: np.ndarray, steps: np.ndarray, peak_step: int, box, link: float,
                      parts: int = SEQUENCE_PARTS) -> dict:
    """How the breakages up to ``peak_step`` spread as they come. The first and the last
    ``1 / parts`` of them (in order of step: the same count each, ``n_third``) are each
    grouped in events (:func:`breakage_events` at ``link``): ``events_early`` and
    ``events_late`` count them, ``clustering_early`` and ``clustering_late`` are their
    centroids' :func:`event_clustering`. ``n_pre_peak`` counts all the pre-peak
    breakages and ``stage1_step`` is the step of the last of the first part (nan and None
    without breakages)."""
    steps = np.asarray(steps)
    pre = np.flatnonzero(steps <= peak_step)
    pre = pre[np.argsort(steps[pre], kind="stable")]
    n = len(pre) // parts
    out = {"n_pre_peak": int(len(pre)), "n_third": int(n), "events_early": np.nan,
           "events_late": np.nan, "clustering_early": np.nan, "clustering_late": np.nan,
           "stage1_step": None}
    if n == 0:
        return out
    for when, part in (("early", xy[pre[:n]]), ("late", xy[pre[-n:]])):
        labels = breakage_events(part, link)
        m = int(labels.max()) + 1
        centroids = np.array([part[labels == k].mean(axis=0) for k in range(m)])
        out[f"events_{when}"] = m
        out[f"clustering_{when}"] = event_clustering(centroids, box)
    out["stage1_step"] = int(steps[pre[n - 1]])
    return out


# Local crack direction (issue 24): each breakage's k nearest breakages (itself included)
# give a local axis where they lie along a line (principal variances at least
# LOCAL_LINE apart); a band is inclined when its axis lies INCLINED degrees from the
# horizontal (the box's diagonals lie at about 50, shear bands in compression at 45-65).
# 40 breakages span a stretch of a band longer than it is thick (a 5000-grain crack holds
# 1000-2500): 12 stay inside its thickness and see the broken bonds' own directions
# (inclined about 60 degrees in every run, shear breakage), not the band's.
LOCAL_K = 40
LOCAL_LINE = 3.0
INCLINED = (30.0, 70.0)


def local_axes(xy: np.ndarray, k: int = LOCAL_K, line: float = LOCAL_LINE) -> np.ndarray:
    """The local crack direction at each breakage: the principal axis angle (degrees from
    the x axis, 0-90) of its ``k`` nearest breakages, for the points whose neighbourhood
    is line-like (elongation at least ``line``); the others are left out. Sees the
    direction of every crack where it runs, whatever its position, which the diagonal
    concentration (a fixed pair of corner-to-corner bands) does not."""
    from scipy.spatial import cKDTree

    xy = np.asarray(xy, float)
    if len(xy) < k:
        return np.empty(0)
    _, nb = cKDTree(xy).query(xy, k=k)
    out = []
    for idx in nb:
        angle, elongation = crack_axis(xy[idx])
        if np.isfinite(angle) and elongation >= line:
            out.append(angle)
    return np.asarray(out)


def inclined_share(angles: np.ndarray, band: tuple[float, float] = INCLINED) -> float:
    """The share of local crack directions within ``band`` degrees of the horizontal
    (nan without any): 0.44 for directions spread evenly over 0-90 with the default
    band (40 / 90), about 1 for shear bands at 45-65 degrees, near 0 for cracks across
    the load."""
    angles = np.asarray(angles, float)
    if len(angles) == 0:
        return float("nan")
    return float(np.mean((angles >= band[0]) & (angles <= band[1])))


# The top and bottom fifths of the sample's height (issue 24: breakage gathering at one
# platen instead of the paper's diagonal bands).
FIFTH = 0.2


def fifths(xy: np.ndarray, box, fifth: float = FIFTH) -> tuple[float, float]:
    """The shares of the breakages ``xy`` within ``fifth`` of the initial height of the
    top and of the bottom face of ``box`` ``(x0, y0, x1, y1)``: (top, bottom); nan
    without breakages."""
    if len(xy) == 0:
        return float("nan"), float("nan")
    _, y0, _, y1 = box
    h = fifth * (y1 - y0)
    y = xy[:, 1]
    return float(np.mean(y >= y1 - h)), float(np.mean(y <= y0 + h))


# The platens' quasi-static check (issue 24): up to this share of the peak, the rows
# before the top stress first reaches it.
MISMATCH_UP_TO = 0.9
# Loaded rows: the top stress at least this share of the peak (the start's elastic wave
# before it; as in curve_behaviour).
LOADED = 0.1


def mismatch_up_to(table: pd.DataFrame, fraction: float = MISMATCH_UP_TO) -> dict:
    """The largest platen interval-mean mismatch ``|stress_mismatch_mean|`` over the
    loaded rows (top stress at least :data:`LOADED` of the peak) before the top stress
    first reaches ``fraction`` of the peak, over the peak: ``mismatch``, and the row's
    ``step`` and ``stress_over_peak`` (nan and None without such rows or without the
    interval means)."""
    sig = table.stress_top.to_numpy(float)
    out = {"mismatch": np.nan, "step": None, "stress_over_peak": np.nan}
    peak = float(sig.max()) if len(sig) else 0.0
    if "stress_mismatch_mean" not in table or not peak > 0:
        return out
    end = int(np.argmax(sig >= fraction * peak))  # the first row at fraction of the peak
    rows = table.iloc[:end]
    rows = rows[rows.stress_top >= LOADED * peak]
    if rows.empty:
        return out
    k = rows.stress_mismatch_mean.abs().idxmax()
    return {"mismatch": float(abs(rows.stress_mismatch_mean[k]) / peak),
            "step": int(rows.step[k]), "stress_over_peak": float(rows.stress_top[k] / peak)}


# The residual stiffness: a fit over at least this many rows after the post-peak minimum.
RESIDUAL_MIN_ROWS = 5


def residual_stiffness(table: pd.DataFrame) -> dict:
    """What the broken sample carries once the peak's drop is over: over the rows from
    the post-peak minimum of the top stress (its first row) to the end, ``stiffness``
    the least-squares slope of the top stress against the strain (E_mu: the broken
    sample's reloading; 0 for one that stays unloaded) and ``stress`` their mean stress
    over the peak, with ``rows`` their count; nan for both with fewer than
    :data:`RESIDUAL_MIN_ROWS` rows (the stress still falling at the stop)."""
    sig = table.stress_top.to_numpy(float)
    eps = table.strain.to_numpy(float)
    k = int(np.argmax(sig)) if len(sig) else 0
    out = {"stiffness": np.nan, "stress": np.nan, "rows": 0}
    if len(sig) <= k + 1 or not sig[k] > 0:
        return out
    low = k + int(np.argmin(sig[k:]))
    s, e = sig[low:], eps[low:]
    out["rows"] = int(len(s))
    if len(s) < RESIDUAL_MIN_ROWS or np.ptp(e) == 0:
        return out
    out["stiffness"] = float(np.polyfit(e, s, 1)[0])
    out["stress"] = float(s.mean() / sig[k])
    return out


def random_fabric(n: int, draws: int = 200, seed: int = 0) -> float:
    """The mean fabric anisotropy ``a = 2 (F1 - F2)`` (``cdem.prep.network.
    fabric_anisotropy``) of ``n`` unit normals drawn isotropically (``draws`` seeded
    draws): what an isotropic set of that size shows by chance (about ``sqrt(pi / n)``);
    nan for ``n = 0``."""
    if n <= 0:
        return float("nan")
    theta = np.random.default_rng(seed).uniform(0.0, np.pi, size=(draws, int(n)))
    # F1 - F2 = |<exp(2 i theta)>| for unit vectors at angles theta
    return float(np.mean(2.0 * np.abs(np.exp(2j * theta).mean(axis=1))))
