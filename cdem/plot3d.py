"""The figures of 3D samples and runs (:func:`cdem.plot.make_figure` hands them over):

- ``sample``: the grains' centroids in 3D, coloured by height, sized by grain, with the
  box (``sample.h5``);
- ``broken-map``: the breakages of the run (``run.h5`` ``/breakages``), as two slices
  through the middle of the sample (the breakages within :data:`SLICE` of the plane
  ``y = W / 2`` seen along y, and of ``x = W / 2`` along x) and a 3D view of them all;
  up to the peak in black, after it by mode;
- ``orientations``: equal-area (Lambert azimuthal) projections of the contact normals
  and of the intact bonded pairs' branch vectors, each a direction without sign (folded
  onto the upper hemisphere), at the start, the peak and the end of the run
  (``run.h5``), or of the sample's network (``sample.h5``: the Delaunay pairs it would
  bond are not stored, so its branch vectors of neighbours closer than 1.5 radii sums);
  the centre is vertical (the loading axis), the rim horizontal;
- ``stress-strain`` is 2D's figure (the same table columns); ``movie`` is 2D's only.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

# The slices' half thickness [d].
SLICE = 1.0
MODE_COLOURS = {0: ("tension", "tab:red"), 1: ("shear", "tab:blue")}
# Grid of the equal-area density maps: bins a side.
ROSE_BINS = 24


def lambert(n: np.ndarray) -> np.ndarray:
    """The equal-area projection ``(k, 2)`` of the unit vectors ``n (k, 3)``, folded onto
    the upper hemisphere (``n`` and ``-n`` one direction): a vertical vector at the
    centre, horizontal ones on the circle of radius 1."""
    n = np.asarray(n, dtype=float)
    n = n / np.linalg.norm(n, axis=1)[:, None]
    n = np.where(n[:, 2:3] < 0, -n, n)
    r = np.sqrt(1.0 - np.clip(n[:, 2], -1.0, 1.0))   # sqrt(2) sin(theta / 2), over sqrt(2)
    h = np.hypot(n[:, 0], n[:, 1])
    scale = np.divide(r, h, out=np.zeros_like(r), where=h > 0)
    return np.column_stack((n[:, 0] * scale, n[:, 1] * scale))


def vertical_share(n: np.ndarray, cone_deg: float = 30.0) -> float:
    """The share of the directions ``n`` within ``cone_deg`` of the vertical (an
    isotropic set: ``1 - cos(cone)``, 0.134 for 30 degrees)."""
    n = np.asarray(n, dtype=float)
    if len(n) == 0:
        return float("nan")
    c = np.abs(n[:, 2]) / np.linalg.norm(n, axis=1)
    return float((c >= np.cos(np.radians(cone_deg))).mean())


def _density(ax, n, title):
    """Hexagonal-bin density of the projected directions ``n`` in the unit disc."""
    ax.set_aspect("equal")
    ax.set_axis_off()
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(t), np.sin(t), color="0.3", lw=0.8)
    ax.plot([0], [0], "+", color="0.3")
    if len(n) == 0:
        ax.text(0, 0, "none", ha="center", va="center")
    else:
        p = lambert(n)
        ax.hexbin(p[:, 0], p[:, 1], gridsize=ROSE_BINS, extent=(-1, 1, -1, 1), cmap="viridis",
                  mincnt=1)
    share = vertical_share(n)
    ax.set_title(f"{title}\n{len(n)} directions; within 30° of vertical: "
                 f"{share:.3f} (isotropic 0.134)", fontsize="small")


def sample_figure(packed, attrs) -> Figure:
    """The centroids in 3D, coloured by height, with the box."""
    fig = Figure(figsize=(6.5, 7.5), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    p, r = packed.positions, packed.radii
    ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=p[:, 2], s=8.0 * r ** 2 * 4, cmap="viridis",
               depthshade=True)
    _box(ax, packed.box)
    shape = attrs.get("shape", "sphere")
    ax.set_title(f"{len(r)} {shape} grains (centroids), phi {float(attrs.get('phi', np.nan)):.4f}"
                 f"\nbox {packed.box[3]:.2f} x {packed.box[4]:.2f} x {packed.box[5]:.2f} d",
                 fontsize="small")
    _labels(ax)
    return fig


def broken_map_figure(brk: dict, box, peak_step: float, title: str) -> Figure:
    """Two slices and a 3D view of the breakages ``brk`` (``x, y, z, step, mode``)."""
    fig = Figure(figsize=(13.0, 6.5), layout="constrained")
    w = (box[3] - box[0], box[4] - box[1])
    mid = (box[0] + 0.5 * w[0], box[1] + 0.5 * w[1])
    before = brk["step"] <= peak_step
    for k, (axis, other, label) in enumerate(((0, 1, "x"), (1, 0, "y"))):
        ax = fig.add_subplot(1, 3, k + 1)
        near = np.abs(brk["xyz"[other]] - mid[other]) <= SLICE
        for mode, (name, colour) in MODE_COLOURS.items():
            m = near & ~before & (brk["mode"] == mode)
            ax.plot(brk["xyz"[axis]][m], brk["z"][m], ".", ms=2.5, color=colour, alpha=0.6,
                    label=f"{name}, after the peak")
        m = near & before
        ax.plot(brk["xyz"[axis]][m], brk["z"][m], ".", ms=3.0, color="k",
                label="up to the peak")
        ax.set_xlim(box[axis], box[axis + 3])
        ax.set_ylim(box[2], box[5])
        ax.set_aspect("equal")
        ax.set_xlabel(f"{label} (d)")
        ax.set_ylabel("z (d)")
        ax.set_title(f"slice |{'xyz'[other]} - {mid[other]:.2f}| <= {SLICE:g} d: "
                     f"{int(near.sum())} breakages", fontsize="small")
        if k == 0:
            ax.legend(fontsize="x-small", markerscale=3, loc="lower right")
    ax = fig.add_subplot(1, 3, 3, projection="3d")
    for mode, (_, colour) in MODE_COLOURS.items():
        m = ~before & (brk["mode"] == mode)
        ax.scatter(brk["x"][m], brk["y"][m], brk["z"][m], s=1.0, color=colour, alpha=0.3)
    ax.scatter(brk["x"][before], brk["y"][before], brk["z"][before], s=2.0, color="k")
    _box(ax, box)
    _labels(ax)
    ax.set_title(f"all {len(brk['x'])} breakages", fontsize="small")
    fig.suptitle(title, fontsize="medium")
    return fig


def orientations_figure(panels: list[tuple[str, np.ndarray, np.ndarray]]) -> Figure:
    """One column a stage: (label, contact normals, bond branch vectors)."""
    fig = Figure(figsize=(4.2 * len(panels), 8.6), layout="constrained")
    for k, (label, contacts, bonds) in enumerate(panels):
        _density(fig.add_subplot(2, len(panels), k + 1), contacts, f"{label}: contact normals")
        _density(fig.add_subplot(2, len(panels), len(panels) + k + 1), bonds,
                 f"{label}: intact bonded pairs")
    fig.suptitle("equal-area projections, upper hemisphere (centre: vertical, the loading "
                 "axis; rim: horizontal)", fontsize="medium")
    return fig


def _box(ax, box):
    x0, y0, z0, x1, y1, z1 = box
    for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)),
                 ((x0, y1), (x0, y0))):
        for z in (z0, z1):
            ax.plot([a[0], b[0]], [a[1], b[1]], [z, z], color="0.4", lw=0.6)
        ax.plot([a[0], a[0]], [a[1], a[1]], [z0, z1], color="0.4", lw=0.6)
    ax.set_box_aspect((x1 - x0, y1 - y0, z1 - z0))


def _labels(ax):
    ax.set_xlabel("x (d)")
    ax.set_ylabel("y (d)")
    ax.set_zlabel("z (d)")
