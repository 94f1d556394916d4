"""Sample preparation (docs/model.md section 7): deposit, replace, compress, smooth.

The protocol, in the order :func:`pack_sample` runs it:

1. ``deposit``: discs, diameters uniform in ``size_range`` (relative to a scale
   ``D`` chosen so that the final grains' mean equivalent diameter is exactly 1),
   fall under gravity in a box of four rigid walls (frictional NSCD,
   ``packing.deposit_mu_pp`` and ``deposit_mu_pw``: the sample does not depend on the
   experiment's ``contact`` section) until at rest (:data:`REST_SPEED`).
2. ``replace``: each disc becomes the regular polygon inscribed in it.
3. ``compress``: no gravity; the four walls move inward on a straight schedule from
   the deposit's box to the box of the target ``phi`` and ``aspect_ratio``, the
   faster pair of walls at ``wall_speed``; every ``mix_every`` steps the walls stop
   and ``mix_steps`` steps of frictionless, fully elastic mixing follow (random
   velocities), then velocities are zeroed. The final box is corrected for the
   smoothing of step 4, so the *smoothed* sample has the target ``phi`` and
   aspect ratio.
4. ``smooth``: grains crossing the lines ``smooth_depth`` below the top wall and
   above the bottom wall are clipped by them (mass properties recomputed); the
   platens move onto the cut lines.

The cohesive network and the file are the caller's (:mod:`cdem.api`). Choices the
model leaves open are in ``docs/packing.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cdem.errors import PackingError
from cdem.geometry import box as box_vertices
from cdem.geometry import clean_polygon, polygon_properties, regular_polygon
from cdem.spec import packing_dt

# Largest travel of a falling disc per step, in mean diameters: sets gravity so the
# deposit never outruns the contact detection (the alert distance is larger).
DEPOSIT_TRAVEL_PER_STEP = 0.25
DEPOSIT_ALERT = 0.3
# The deposit is at rest when its rms speed is below this fraction of the largest fall
# speed (the Gauss-Seidel's unconverged residue keeps a creep of about g dt).
REST_SPEED = 0.01
# Deposit steps allowed, in multiples of the free-fall time of the initial column.
DEPOSIT_MAX_FALL_TIMES = 3.0
# Expected solid fraction of a frictional disc deposit (only sizes the first box).
DISC_DEPOSIT_PHI = 0.8
# Random speed of the mixing phases: grains travel this many diameters in a phase.
MIX_TRAVEL = 0.5
# A mixing phase stops early if its kinetic energy grows by this factor (it should stay).
MIX_KE_GROWTH = 2.0
# An overlap deeper than this [d] means the walls push through a jammed packing.
STALL_OVERLAP = 0.02
# A jam (overlap beyond STALL_OVERLAP): the walls back off to a phi lower by BACKOFF in
# RELAX_STEPS steps, a mixing phase follows; STALL_ATTEMPTS jams in a row that do not
# beat the densest jam so far by JAM_PROGRESS make a stall.
RELAX_STEPS = 100
BACKOFF = 0.01
STALL_ATTEMPTS = 3
JAM_PROGRESS = 0.001
# Steps between checks of the compression (overlap, phi); phi changes ~3e-5 per step.
CHECK_EVERY = 50
# Wall thickness [d].
WALL_THICKNESS = 4.0
# Distance before the target phi at which the smoothing correction is measured.
CORRECTION_AT = (0.01, 0.002)
# Vertices of the polygon that stands for a clipped disc.
DISC_POLYGON_VERTICES = 64
# A sample whose grains stay this far [d] (top and bottom gaps summed) from the walls
# is loose (a gas at rest): it is fitted to its own extent (_fit_loose).
LOOSE_GAP = 0.05
# Clipping tolerance [d]: a grain poking out of a cut line by less is left alone.
CLIP_TOL = 1e-9
# A platen on fewer grains than this share of the other platen's, or than this many
# per d of the sample's width, is flagged (platen_warning): the load enters the sample
# through those few grains, and rupture can start under them (docs/benchmark-diagnosis.md:
# 7 grains against 62; the benchmark's sample has 56 and 63 on 64.9 d).
PLATEN_BALANCE = 0.5
PLATEN_PER_WIDTH = 0.25
# The press (packing.press_layer): solid fraction [-] at which frictionless pentagons
# jam under this protocol (0.83-0.86 measured; Lubachevsky-Stillinger 0.838, Shubin
# 2025). A layer of thickness L at the packing's phi, swept onto a platen, becomes
# jammed after a travel of L (PRESS_JAMMING_PHI - phi) / phi.
PRESS_JAMMING_PHI = 0.84

SHAPE_VERTICES = {"triangle": 3, "square": 4, "pentagon": 5, "hexagon": 6}


@dataclass
class Packed:
    """A packed, smoothed sample (grains only; platens described by ``box``).

    ``shapes`` body-frame vertices (k, 2) per grain, or a float radius for a disc;
    ``positions (n, 2)`` centroids, ``angles (n,)``; ``box`` = ``(x_min, y_min,
    x_max, y_max)``: lateral walls and the platens' faces after smoothing;
    ``contacts`` (k, 4) = ``body_i, body_j, nx, ny`` of the force-bearing grain
    contacts at the end of compression; ``phases`` wall time [s] and steps per
    phase; ``info`` what the protocol did (deposit phi, clipped grains...);
    ``disc_share`` the grains' area over their circumscribed discs' before the smoothing
    (the disc basis's ratio, docs/model.md section 7.1; ``None``: the regular shape's
    :func:`inscribed_area_ratio`, ``nan``: no disc basis, a voronoi rock);
    ``adjacency`` ``(pairs (p, 2), edge (p,))`` of a tessellation (a voronoi rock's
    neighbours and their shared edges' lengths [d]), ``None`` for a packing.
    """

    shapes: list
    positions: np.ndarray
    angles: np.ndarray
    density: float
    box: tuple
    contacts: np.ndarray
    phases: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    disc_share: float | None = None
    adjacency: tuple | None = None

    @property
    def areas(self) -> np.ndarray:
        return np.array([shape_area(s) for s in self.shapes])

    @property
    def phi(self) -> float:
        x0, y0, x1, y1 = self.box
        return float(self.areas.sum() / ((x1 - x0) * (y1 - y0)))

    @property
    def aspect_ratio(self) -> float:
        x0, y0, x1, y1 = self.box
        return float((y1 - y0) / (x1 - x0))


def shape_area(shape) -> float:
    if isinstance(shape, float):
        return math.pi * shape * shape
    return polygon_properties(shape)[1]


def vertex_count(packing) -> int:
    """Vertices of the spec's grains (0 for discs)."""
    if packing.shape == "disc":
        return 0
    if packing.shape == "polygon":
        if packing.n_vertices is None:
            raise ValueError("packing.n_vertices: required when shape is polygon (got None)")
        return int(packing.n_vertices)
    if packing.shape not in SHAPE_VERTICES:
        raise ValueError(f"packing.shape: {packing.shape} grains have no one vertex count "
                         "(their disc share is the sample's, Packed.disc_share)")
    return SHAPE_VERTICES[packing.shape]


def inscribed_area_ratio(n_vertices: int) -> float:
    """Area of the regular n-gon inscribed in a circle over the circle's area."""
    if n_vertices == 0:
        return 1.0
    return n_vertices * math.sin(2.0 * math.pi / n_vertices) / (2.0 * math.pi)


def disc_diameters(n: int, size_range, n_vertices: int, rng) -> np.ndarray:
    """Disc diameters uniform in ``size_range`` x D, with D such that the grains
    inscribed in them have a mean equivalent diameter of exactly 1."""
    lo, hi = size_range
    d = rng.uniform(lo, hi, n)
    return d / (d.mean() * math.sqrt(inscribed_area_ratio(n_vertices)))


class _Walls:
    """The four driven walls of the box and their inner faces."""

    def __init__(self, scene, x0, y0, x1, y1):
        t = WALL_THICKNESS
        w, h = x1 - x0, y1 - y0
        span = max(w, h) + 4.0 * t
        self.scene = scene
        self.ids = {
            "bottom": scene.add_polygon(box_vertices(span, t), (0.5 * (x0 + x1), y0 - 0.5 * t),
                                        material="wall", driven=True),
            "top": scene.add_polygon(box_vertices(span, t), (0.5 * (x0 + x1), y1 + 0.5 * t),
                                     material="wall", driven=True),
            "left": scene.add_polygon(box_vertices(t, span), (x0 - 0.5 * t, 0.5 * (y0 + y1)),
                                      material="wall", driven=True),
            "right": scene.add_polygon(box_vertices(t, span), (x1 + 0.5 * t, 0.5 * (y0 + y1)),
                                       material="wall", driven=True),
        }

    def faces(self, positions=None) -> np.ndarray:
        """Inner faces ``(x_min, y_min, x_max, y_max)``."""
        p = self.scene.positions if positions is None else positions
        h = 0.5 * WALL_THICKNESS
        return np.array([p[self.ids["left"], 0] + h, p[self.ids["bottom"], 1] + h,
                         p[self.ids["right"], 0] - h, p[self.ids["top"], 1] - h])

    def move_to(self, target, n_steps, dt):
        """Velocities that bring the faces to ``target`` in ``n_steps`` steps."""
        now = self.faces()
        v = (np.asarray(target) - now) / (n_steps * dt)
        self.scene.set_velocity(self.ids["left"], (v[0], 0.0))
        self.scene.set_velocity(self.ids["bottom"], (0.0, v[1]))
        self.scene.set_velocity(self.ids["right"], (v[2], 0.0))
        self.scene.set_velocity(self.ids["top"], (0.0, v[3]))

    def stop(self):
        for b in self.ids.values():
            self.scene.set_velocity(b, (0.0, 0.0))


def _scene(spec, gravity, alert):
    from cdem.scene import Scene
    from cdem.spec import scene_options

    return Scene(gravity=gravity, alert_distance=alert, skin=max(alert, 0.1),
                 steps_per_chunk=CHECK_EVERY, **scene_options(spec, "packing"))


def _grain_velocities(scene, n_grains, v_grains, om_grains):
    v = np.zeros((scene.n_bodies, 2))
    om = np.zeros(scene.n_bodies)
    v[:n_grains], om[:n_grains] = v_grains, om_grains
    keep = scene.velocities[n_grains:], scene.omegas[n_grains:]
    v[n_grains:], om[n_grains:] = keep
    scene.set_velocities(v, om)


def _rows(diameters, width, rng, heights=None):
    """Discs side by side in rows across ``width`` (random gaps), rows stacked at
    the height of their largest disc: centres and the column's height. With
    ``heights``, ``diameters`` are the widths of boxes of those heights (the grains'
    bounding boxes; the centres returned are the boxes')."""
    n = len(diameters)
    heights = diameters if heights is None else heights
    centres = np.zeros((n, 2))
    k, y = 0, 0.0
    while k < n:
        row = []
        x = 0.0
        while k + len(row) < n and x + diameters[k + len(row)] <= width:
            row.append(k + len(row))
            x += diameters[row[-1]]
        if not row:
            raise ValueError(f"packing: the box ({width:.3g} d) is narrower than a grain")
        d = diameters[row]
        spare = (width - d.sum()) / len(row)  # spread the slack between the discs
        left = np.concatenate(([0.0], np.cumsum(d + spare)[:-1])) + 0.5 * spare
        centres[row, 0] = left + 0.5 * d
        hk = heights[row]
        h = hk.max()
        centres[row, 1] = y + 0.5 * h + rng.uniform(-0.5, 0.5, len(row)) * (h - hk)
        y += 1.01 * h
        k += len(row)
    return centres, y


def _fall(scene, n, height, g, dt, progress) -> int:
    """Steps of a deposit's fall until its grains (bodies ``0..n-1``) are at rest
    (:data:`REST_SPEED`), at most :data:`DEPOSIT_MAX_FALL_TIMES` free-fall times of a
    column ``height`` tall under ``g``."""
    v_max = DEPOSIT_TRAVEL_PER_STEP / dt
    fall_steps = math.sqrt(2.0 * height / g) / dt
    max_steps = int(DEPOSIT_MAX_FALL_TIMES * fall_steps) + CHECK_EVERY
    steps = 0
    mass = float(np.sum(scene.masses[:n]))
    progress.start("deposit", max_steps)
    while steps < max_steps:
        scene.step(CHECK_EVERY)
        steps += CHECK_EVERY
        v_rms = math.sqrt(2.0 * scene.kinetic_energy() / mass)
        progress.update(steps, f"v_rms/v_max {v_rms / v_max:.1e}")
        if steps > fall_steps and v_rms < REST_SPEED * v_max:
            break
    progress.done()
    return steps


def _deposit_scene(spec, height):
    """The deposit's scene and gravity: ``g`` such that a grain falling ``height`` moves
    at most DEPOSIT_TRAVEL_PER_STEP a step, with the deposit's frictions."""
    v_max = DEPOSIT_TRAVEL_PER_STEP / spec.solver.dt
    g = v_max * v_max / (2.0 * height)
    scene = _scene(spec, (0.0, -g), DEPOSIT_ALERT)
    scene.set_friction("grain", "grain", spec.packing.deposit_mu_pp)
    scene.set_friction("grain", "wall", spec.packing.deposit_mu_pw)
    return scene, g


def deposit(diameters, width, spec, rng, progress) -> tuple[np.ndarray, float, int]:
    """Discs fall under gravity into a box ``width`` wide; returns their centres,
    the height of the deposit's top and the steps taken."""
    solver = spec.solver
    n = len(diameters)
    centres, height = _rows(diameters, width, rng)
    scene, g = _deposit_scene(spec, height)
    for k in range(n):
        scene.add_disc(0.5 * diameters[k], centres[k], material="grain")
    _Walls(scene, 0.0, 0.0, width, height + diameters.max())
    steps = _fall(scene, n, height, g, solver.dt, progress)
    pos = scene.positions[:n]
    top = float((pos[:, 1] + 0.5 * diameters).max())
    return pos, top, steps


def _extent(shape, angle):
    """``(x_min, y_min, x_max, y_max)`` of a grain about its centroid at ``angle``."""
    if isinstance(shape, float):
        return np.array([-shape, -shape, shape, shape])
    w = world_outline(shape, np.zeros(2), angle)
    return np.array([w[:, 0].min(), w[:, 1].min(), w[:, 0].max(), w[:, 1].max()])


def deposit_grains(shapes, angles, width, spec, rng, progress):
    """The grains themselves (polygons at ``angles``, or discs) fall under gravity into
    a box ``width`` wide, from rows of their bounding boxes (:func:`_rows`): the deposit
    of the shapes that are not regular polygons (docs/packing.md, *Grain shapes*).
    Returns their centroids, angles, the deposit's top and the steps taken."""
    solver = spec.solver
    n = len(shapes)
    ext = np.array([_extent(s, a) for s, a in zip(shapes, angles, strict=True)])
    size = ext[:, 2:] - ext[:, :2]
    boxes, height = _rows(size[:, 0], width, rng, heights=size[:, 1])
    centres = boxes - 0.5 * (ext[:, :2] + ext[:, 2:])  # centroid = box centre - its offset
    scene, g = _deposit_scene(spec, height)
    for k in range(n):
        if isinstance(shapes[k], float):
            scene.add_disc(shapes[k], centres[k], material="grain")
        else:
            scene.add_polygon(shapes[k], centres[k], angle=angles[k], material="grain")
    _Walls(scene, 0.0, 0.0, width, height + size.max())
    steps = _fall(scene, n, height, g, solver.dt, progress)
    pos, ang = scene.positions[:n], scene.angles[:n]
    top = float(max(_extent(s, a)[3] + y for s, a, y in zip(shapes, ang, pos[:, 1],
                                                              strict=True)))
    return pos, ang, top, steps


def _target_box(area, phi, aspect, cut_area_per_width, smooth, x_mid, y_mid):
    """Pre-smoothing box whose smoothed version has ``phi`` and ``aspect``.

    With ``W`` the width, the smoothed height is ``aspect W`` and the grains keep
    ``area - c W`` (``c`` the area cut per unit width): ``aspect W^2 + (c / phi) W
    - area / phi = 0``.
    """
    c = cut_area_per_width
    w = (-(c / phi) + math.sqrt((c / phi) ** 2 + 4.0 * aspect * area / phi)) / (2.0 * aspect)
    h = aspect * w + 2.0 * smooth
    return np.array([x_mid - 0.5 * w, y_mid - 0.5 * h, x_mid + 0.5 * w, y_mid + 0.5 * h])


def press_travel(phi: float, layer: float) -> float:
    """Travel [d] of each platen in the press: a layer ``layer`` thick at the end,
    swept up from a packing at ``phi``, jams at :data:`PRESS_JAMMING_PHI`."""
    return layer * max(PRESS_JAMMING_PHI - phi, 0.0) / phi


def clip_below(world, line_y):
    """The part of the convex polygon ``world (k, 2)`` with ``y <= line_y``."""
    out = []
    k = len(world)
    for a in range(k):
        p, q = world[a], world[(a + 1) % k]
        p_in, q_in = p[1] <= line_y, q[1] <= line_y
        if p_in:
            out.append(p)
        if p_in != q_in:
            s = (line_y - p[1]) / (q[1] - p[1])
            out.append(np.array([p[0] + s * (q[0] - p[0]), line_y]))
    return clean_polygon(np.array(out))


def world_outline(shape, pos, ang):
    """World-frame vertices ``(k, 2)`` of a grain (a disc as the regular
    ``DISC_POLYGON_VERTICES``-gon of its area) at ``pos``, rotated by ``ang``."""
    if isinstance(shape, float):  # a disc: the regular polygon of the same area
        shape = regular_polygon(DISC_POLYGON_VERTICES, shape / math.sqrt(
            inscribed_area_ratio(DISC_POLYGON_VERTICES)))
    c, s = math.cos(ang), math.sin(ang)
    return shape @ np.array([[c, s], [-s, c]]) + pos


def grain_extent(shapes, positions, angles, faces):
    """The bottom and top of the sample: the walls' faces, or the grains' lowest and
    highest points where they do not reach the walls (a loose, gas-like sample)."""
    lo, hi = np.inf, -np.inf
    for k, shape in enumerate(shapes):
        if isinstance(shape, float):
            lo = min(lo, positions[k, 1] - shape)
            hi = max(hi, positions[k, 1] + shape)
        else:
            y = world_outline(shape, positions[k], angles[k])[:, 1]
            lo = min(lo, y.min())
            hi = max(hi, y.max())
    return max(faces[1], lo), min(faces[3], hi)


def _fit_loose(shapes, positions, angles, faces, area, phi, depth):
    """A loose sample (grains at rest, apart from the walls: a gas below the deposit's
    phi) in the box of its own extent, dilated about the box centre so that the
    smoothed sample has ``phi``. A uniform dilation (factor >= 1) of the centroids
    keeps convex grains apart. Returns the positions, the box and the factor."""
    offsets = []
    for k, shape in enumerate(shapes):
        if isinstance(shape, float):
            offsets.append((-shape, -shape, shape, shape))
        else:
            w = world_outline(shape, np.zeros(2), angles[k])
            offsets.append((w[:, 0].min(), w[:, 1].min(), w[:, 0].max(), w[:, 1].max()))
    offsets = np.array(offsets)
    centre = 0.5 * np.array([faces[0] + faces[2], faces[1] + faces[3]])

    def at(factor):
        pos = centre + factor * (positions - centre)
        box = np.array([(pos[:, 0] + offsets[:, 0]).min(), (pos[:, 1] + offsets[:, 1]).min(),
                        (pos[:, 0] + offsets[:, 2]).max(), (pos[:, 1] + offsets[:, 3]).max()])
        cut = smooth(shapes, pos, angles, box, depth)[4]
        phi_s = (area - cut) / ((box[2] - box[0]) * (box[3] - box[1] - 2.0 * depth))
        return pos, box, phi_s

    low, high = 1.0, 1.0
    if at(1.0)[2] > phi:
        while at(high)[2] > phi:
            high *= 1.1
        for _ in range(50):  # bisection on the decreasing phi(factor)
            mid = 0.5 * (low + high)
            if at(mid)[2] > phi:
                low = mid
            else:
                high = mid
    pos, box, _ = at(high)
    return pos, box, float(high)


def smooth(shapes, positions, angles, faces, depth):
    """Clip the grains by the lines ``depth`` inside the bottom and top of the sample
    (the walls' faces, or the grains' extent if they do not reach them).

    Returns new shapes (body frame about the new centroids), centroids, the cut
    lines ``(y_bottom, y_top)``, the indices of clipped grains and the area cut.
    """
    y_lo, y_hi = grain_extent(shapes, positions, angles, faces)
    y_lo, y_hi = y_lo + depth, y_hi - depth
    shapes = list(shapes)
    positions = positions.copy()
    clipped, cut = [], 0.0
    for k, shape in enumerate(shapes):
        r = shape if isinstance(shape, float) else float(np.hypot(*shape.T).max())
        if positions[k, 1] + r <= y_hi - CLIP_TOL and positions[k, 1] - r >= y_lo + CLIP_TOL:
            continue
        world = world_outline(shape, positions[k], angles[k])
        if world[:, 1].max() <= y_hi + CLIP_TOL and world[:, 1].min() >= y_lo - CLIP_TOL:
            continue
        before = polygon_properties(world)[1]
        poly = clip_below(world, y_hi)
        poly = -clip_below(-poly, -y_lo)  # the bottom line, by symmetry
        local, area, centroid, _ = polygon_properties(poly)
        c, s = math.cos(angles[k]), math.sin(angles[k])
        shapes[k] = local @ np.array([[c, -s], [s, c]])  # world offsets -> body frame
        positions[k] = centroid
        clipped.append(k)
        cut += before - area
    return shapes, positions, (y_lo, y_hi), np.array(clipped, np.int64), cut


def platen_grains(shapes, positions, angles, clipped, lines):
    """How many of the ``clipped`` grains lie on the bottom and on the top cut line
    ``lines = (y_bottom, y_top)``: the grains each platen loads at the start."""
    bottom = top = 0
    for k in clipped:
        y = world_outline(shapes[k], positions[k], angles[k])[:, 1]
        bottom += bool(y.min() <= lines[0] + CLIP_TOL)
        top += bool(y.max() >= lines[1] - CLIP_TOL)
    return bottom, top


def platen_warning(bottom: int, top: int, width: float) -> str | None:
    """A warning when a platen rests on fewer than ``PLATEN_BALANCE`` times the
    grains of the other, or on fewer than ``PLATEN_PER_WIDTH`` grains per d of the
    ``width`` (None otherwise)."""
    few, many = (("top", top), ("bottom", bottom)) if top < bottom else (
        ("bottom", bottom), ("top", top))
    if few[1] >= PLATEN_BALANCE * many[1] and few[1] >= PLATEN_PER_WIDTH * width:
        return None
    grains = "grain" if few[1] == 1 else "grains"
    return (f"warning: the {few[0]} platen rests on {few[1]} {grains} and the {many[0]} one "
            f"on {many[1]}, across {width:.1f} d: the load enters the sample through those "
            f"few grains, and rupture can start under them (a sample below its jamming "
            f"point keeps a rough surface; docs/packing.md)")


def grain_phi(p) -> float:
    """The grains' solid fraction the packing ``p`` targets (``phi_basis``: disc
    counts the deposited discs, of which each polygon keeps the inscribed share)."""
    if p.phi_basis == "disc":
        return p.phi * inscribed_area_ratio(vertex_count(p))
    return p.phi


def pack_sample(spec, progress=None, clock=None) -> Packed:
    """Run the protocol for ``spec`` (an :class:`cdem.spec.ExperimentSpec`); a voronoi
    rock is built in its box instead (:func:`voronoi_sample`).

    Raises :class:`PackingError` on a stall, :class:`cdem.errors.SpecError` for grains
    that cannot be built (their one line)."""
    import time

    from cdem.progress import Progress

    clock = clock or time.perf_counter
    progress = progress or Progress(quiet=True)
    # The packing's own step (packing.dt, else solver.dt) for the phases below.
    spec = spec.model_copy(
        update={"solver": spec.solver.model_copy(update={"dt": packing_dt(spec)})})
    p, solver = spec.packing, spec.solver
    rng = np.random.default_rng(spec.seed)
    if p.shape == "voronoi":
        return voronoi_sample(spec, rng, clock)
    n = p.n_particles
    irregular = p.shape in DEPOSITED_GRAINS
    disc_share = None
    if irregular:
        # Shapes that are not one regular polygon: drawn now, deposited themselves.
        shapes, angles, diam = irregular_grains(p, n, rng)
        area = float(sum(shape_area(s) for s in shapes))
        ratio = disc_share = area / float(np.pi / 4.0 * np.sum(diam * diam))
        phi = p.phi * ratio if p.phi_basis == "disc" else p.phi
        check_reach(p, phi)
    else:
        nv = vertex_count(p)
        diam = disc_diameters(n, p.size_range, nv, rng)
        ratio = inscribed_area_ratio(nv)
        area = float(ratio * np.pi / 4.0 * np.sum(diam * diam))
        phi = grain_phi(p)
    smooth_depth = p.smooth_depth
    phases, info = {}, {}

    # 1. deposit, in a box sized so the compression is about as wide as it is tall.
    w_final = math.sqrt(area / (phi * p.aspect_ratio))
    t0 = clock()
    if irregular:
        width = w_final * math.sqrt(max(phi / GRAIN_DEPOSIT_PHI, 1.0))
        centres, angles, top, steps = deposit_grains(shapes, angles, width, spec, rng,
                                                     progress)
        info["deposit_phi"] = float(area / (width * top))
    else:
        width = w_final * math.sqrt(max(phi / (DISC_DEPOSIT_PHI * ratio), 1.0))
        centres, top, steps = deposit(diam, width, spec, rng, progress)
        info["deposit_phi"] = float(np.pi / 4.0 * np.sum(diam * diam) / (width * top))
    phases["deposit"] = {"wall_time_s": clock() - t0, "steps": steps}

    # 2. replace the discs by inscribed polygons (deposited grains stay as they are).
    t0 = clock()
    if irregular:
        pass
    elif nv == 0:
        shapes = [float(0.5 * d) for d in diam]
        angles = np.zeros(n)
    else:
        base = regular_polygon(nv, 1.0)
        shapes = [base * (0.5 * d) for d in diam]
        angles = (np.full(n, 0.5 * math.pi) if p.orientation == "same"
                  else rng.uniform(0.0, 2.0 * math.pi / nv, n))
    density = n / area  # mean grain mass 1
    start = np.array([0.0, 0.0, width, top])
    phi_start = area / (width * top)
    info["replaced_phi"] = float(phi_start)
    # The walls compress to the target box made taller by the press (_compress).
    h_target = _target_box(area, phi, p.aspect_ratio, 0.0, smooth_depth, 0.0, 0.0)[3] * 2.0
    phi_stage = phi * h_target / (h_target + 2.0 * press_travel(phi, p.press_layer))
    if phi_start > phi_stage - CORRECTION_AT[0]:
        # Denser than the target already: open the box, and spread the grains with it
        # (a uniform dilation about the bottom centre keeps convex grains apart); the
        # mixing phases of the compression then randomise the spread deposit.
        grow = math.sqrt(phi_start / (phi_stage - 2.0 * CORRECTION_AT[0]))
        start = np.array([0.5 * width * (1 - grow), 0.0, 0.5 * width * (1 + grow), top * grow])
        centres = np.column_stack((0.5 * width + grow * (centres[:, 0] - 0.5 * width),
                                   grow * centres[:, 1]))
    scene = _scene(spec, (0.0, 0.0), solver.alert_distance)
    scene.set_friction("grain", "grain", p.friction)
    scene.set_friction("grain", "wall", p.friction)
    for k in range(n):
        if isinstance(shapes[k], float):
            scene.add_disc(shapes[k], centres[k], material="grain", density=density)
        else:
            scene.add_polygon(shapes[k], centres[k], angle=angles[k], material="grain",
                              density=density)
    walls = _Walls(scene, *start)
    phases["replace"] = {"wall_time_s": clock() - t0, "steps": 0}

    # 3. compress with mixing phases.
    t0 = clock()
    stats = _compress(scene, walls, n, area, spec, rng, progress, start, phi)
    phases["compress"] = {"wall_time_s": clock() - t0, "steps": stats.pop("steps"),
                          "mix_steps": stats.pop("mix_steps")}
    info.update(stats)

    # 4. smooth.
    t0 = clock()
    faces = walls.faces()
    pos, ang = scene.positions[:n], scene.angles[:n]
    lo, hi = grain_extent(shapes, pos, ang, faces)
    if (faces[3] - hi) + (lo - faces[1]) > LOOSE_GAP:
        pos, faces, info["loose_dilation"] = _fit_loose(shapes, pos, ang, faces, area,
                                                        phi, smooth_depth)
    contacts = scene.contacts()
    grain = (contacts.body_i < n) & (contacts.body_j < n)
    contacts = contacts[grain][["body_i", "body_j", "nx", "ny"]].to_numpy()
    new_shapes, new_pos, (y_lo, y_hi), clipped, cut = smooth(shapes, pos, ang, faces,
                                                             smooth_depth)
    info["n_clipped"] = int(len(clipped))
    info["n_bottom_platen"], info["n_top_platen"] = platen_grains(new_shapes, new_pos, ang,
                                                                  clipped, (y_lo, y_hi))
    info["area_cut"] = float(cut)
    phases["smooth"] = {"wall_time_s": clock() - t0, "steps": 0}
    box = (float(faces[0]), float(y_lo), float(faces[2]), float(y_hi))
    return Packed(shapes=new_shapes, positions=new_pos, angles=ang, density=density,
                  box=box, contacts=contacts, phases=phases, info=info, disc_share=disc_share)


# Shapes whose grains are drawn one by one and deposited themselves (pack_sample).
DEPOSITED_GRAINS = ("random_convex", "mixture")
# Expected solid fraction of a frictional deposit of such grains (only sizes the first
# box; a denser deposit opens the box, pack_sample).
GRAIN_DEPOSIT_PHI = 0.7
# Highest grain phi [-] a deposited sample is packed to: above the jamming point of every
# random packing of convex grains this protocol was run on (regular pentagons 0.84);
# denser rocks are tessellations (shape: voronoi).
PHI_REACH = 0.90


def check_reach(p, phi_grain) -> None:
    """Refuse (:class:`cdem.errors.SpecError`, one line) a grain fraction beyond the
    deposited shapes' reach :data:`PHI_REACH` (the spec checks the regular shapes; this
    is for those whose disc share is known only once drawn)."""
    from cdem.errors import SpecError

    if phi_grain > PHI_REACH:
        raise SpecError([f"packing.phi: a grain fraction of {phi_grain:.4f} is beyond the "
                         f"reach of deposited grains ({PHI_REACH}; denser: shape voronoi) "
                         f"(got {p.phi})"])


def irregular_grains(p, n, rng):
    """The grains of a ``random_convex`` or ``mixture`` packing, their angles and their
    circumscribed discs' diameters: diameters uniform in ``size_range`` x D, each grain's
    template drawn (:func:`cdem.prep.shapes.templates_for`) and scaled into its disc, D
    such that the grains' mean equivalent diameter is exactly 1 (docs/model.md section
    1), and the orientation (``same``: pi/2; ``random``: uniform over the shape's
    period; ``aligned``: 0, the elongated grains' long axes horizontal and the regular
    ones at pi/2)."""
    from cdem.prep.shapes import templates_for

    lo, hi = p.size_range
    d = rng.uniform(lo, hi, n)
    t = templates_for(p, n, rng)
    d = d / np.mean(d * np.sqrt(t.disc_share))
    shapes = [float(0.5 * d[k]) if v is None else v * (0.5 * d[k])
              for k, v in enumerate(t.templates)]
    if p.orientation == "random":
        angles = rng.uniform(0.0, t.turn)
    elif p.orientation == "aligned":
        elongated = t.turn == 2.0 * math.pi
        angles = np.where(elongated, 0.0, 0.5 * math.pi)
    else:
        angles = np.full(n, 0.5 * math.pi)
    return shapes, np.asarray(angles, float), d


def voronoi_sample(spec, rng, clock) -> Packed:
    """A voronoi rock (:mod:`cdem.prep.tessellation`) as a packed sample: the shrunk
    cells about their centroids, angle 0, mean mass 1, the box's faces the platens
    (the cells on them are flat by construction), no contacts, and the tessellation's
    adjacency for the network. Raises :class:`cdem.errors.SpecError` when the gap
    empties a cell."""
    from cdem.errors import SpecError
    from cdem.prep.tessellation import RSA_FILL, TessellationError, voronoi_rock

    p = spec.packing
    t0 = clock()
    try:
        rock = voronoi_rock(p, rng)
    except TessellationError as err:
        raise SpecError([str(err)]) from None
    shapes, positions = [], []
    for v in rock["shapes"]:
        local, _, centroid, _ = polygon_properties(v)
        shapes.append(local)
        positions.append(centroid)
    n = len(shapes)
    area = float(sum(shape_area(s) for s in shapes))
    w, h = rock["box"]
    bottom = sum(bool(v[:, 1].min() <= CLIP_TOL * h) for v in rock["shapes"])
    top = sum(bool(v[:, 1].max() >= h * (1.0 - CLIP_TOL)) for v in rock["shapes"])
    tess = rock["tessellation"]
    info = {"cell_gap": float(rock["gap"]), "tessellation_scale": float(rock["scale"]),
            "rsa_fill": RSA_FILL, "n_clipped": 0, "area_cut": 0.0, "max_overlap": 0.0,
            "final_overlap": 0.0, "n_bottom_platen": int(bottom), "n_top_platen": int(top)}
    phases = {"tessellate": {"wall_time_s": clock() - t0, "steps": 0}}
    return Packed(shapes=shapes, positions=np.array(positions), angles=np.zeros(n),
                  density=n / area, box=(0.0, 0.0, float(w), float(h)),
                  contacts=np.zeros((0, 4)), phases=phases, info=info,
                  disc_share=math.nan, adjacency=(tess.pairs, tess.edge * rock["scale"]))


def _cut_per_width(scene, n, walls, depth):
    """Area the smoothing would cut, per unit width, if the sample were smoothed now."""
    faces = walls.faces()
    shapes = [scene.shape(b) for b in range(n)]
    pos, ang = scene.positions[:n], scene.angles[:n]
    _, _, _, _, cut = smooth(shapes, pos, ang, faces, depth)
    return cut / (faces[2] - faces[0])


def _compress(scene, walls, n, area, spec, rng, progress, start, phi_target):
    """Drive the walls to the box of the grain fraction ``phi_target``; returns
    statistics. Raises :class:`PackingError` on a stall."""
    p, solver = spec.packing, spec.solver
    dt = solver.dt
    # The box shrinks about its centre: each wall travels half its side's change.
    x_mid, y_mid = 0.5 * (start[0] + start[2]), 0.5 * (start[1] + start[3])
    cut_per_width = 0.0
    # The press (packing.press_layer): the walls compress to a box taller by the press's
    # travel at each platen; the platens then close it alone (_press).
    travel = press_travel(phi_target, p.press_layer)
    widen = np.array([0.0, -travel, 0.0, travel])

    def box_for(cut):
        return _target_box(area, phi_target, p.aspect_ratio, cut, p.smooth_depth,
                           x_mid, y_mid) + widen

    target = box_for(cut_per_width)
    corrections = list(CORRECTION_AT)
    steps = mix_steps = since_mix = 0
    mix_speed = min(MIX_TRAVEL / (p.mix_steps * dt), 0.5 * solver.alert_distance / dt) \
        if p.mix_steps else 0.0
    max_overlap = 0.0
    best_jam, attempts, n_jams = 0.0, 0, 0
    # The final mixing (packing.final_mix): walls pressing grains into force chains leave
    # them touching; a long last shake opens the contacts. Touching pairs on the demo:
    # 27 % of the interactions without, 15 % after 200 steps, 3 % after 3000 (the paper
    # reports about 2 %). It runs 0.002 in phi before the target (see below).
    final = (p.final_mix_steps or p.mix_steps) if p.final_mix else 0
    final_speed = min(p.final_mix_travel / (final * dt), 0.5 * solver.alert_distance / dt) \
        if final else 0.0

    def remaining_steps(now):
        travel = np.abs(target - now).max()
        return max(int(math.ceil(travel / (p.wall_speed * dt))), 1)

    def phi_now():
        f = walls.faces()
        return area / ((f[2] - f[0]) * (f[3] - f[1]))

    def phi_smoothed(c, f=None):
        """phi after smoothing, with ``c`` the area cut per unit width (of the walls'
        box ``f``, the current one by default)."""
        f = walls.faces() if f is None else f
        w = f[2] - f[0]
        return (area - c * w) / (w * (f[3] - f[1] - 2.0 * p.smooth_depth))

    total = steps + remaining_steps(walls.faces())
    progress.start("pack", total)  # (the box closed to phi: "compress" is the run)
    while True:
        left = remaining_steps(walls.faces())
        if np.abs(target - walls.faces()).max() < 1e-9:
            break
        m = min(CHECK_EVERY, left, max(p.mix_every - since_mix, 1))
        walls.move_to(walls.faces() + (target - walls.faces()) * (m / left), m, dt)
        scene.step(m)
        steps += m
        since_mix += m
        c = scene.contacts()
        overlap = float(-c.gap.min()) if len(c) else 0.0
        max_overlap = max(max_overlap, overlap)
        phi = phi_now()
        if overlap > STALL_OVERLAP:
            # Jammed: back the walls off, shake, and compress again. A stall is a jam that
            # comes back STALL_ATTEMPTS times without a denser packing in between.
            if phi > best_jam + JAM_PROGRESS:
                best_jam, attempts = phi, 0
            attempts += 1
            if attempts > STALL_ATTEMPTS or not p.mix_steps:
                raise PackingError(
                    f"packing.phi: compression stalled at phi = {best_jam:.4f} (target "
                    f"{p.phi}): the packing jams there ({attempts} tries, overlap "
                    f"{overlap:.3f} d > {STALL_OVERLAP} d); lower the target or mix more "
                    "(packing.mix_every, packing.mix_steps)", best_jam)
            f = walls.faces()
            grow = math.sqrt(phi / (phi - BACKOFF))
            back = np.array([x_mid - grow * (x_mid - f[0]), y_mid - grow * (y_mid - f[1]),
                             x_mid + grow * (f[2] - x_mid), y_mid + grow * (f[3] - y_mid)])
            walls.move_to(back, RELAX_STEPS, dt)
            scene.step(RELAX_STEPS)
            walls.stop()
            _mix(scene, n, mix_speed, p.mix_steps, rng, spec)
            steps += RELAX_STEPS + p.mix_steps
            mix_steps += p.mix_steps
            since_mix = 0
            n_jams += 1
            continue
        progress.update(steps, f"phi {phi_smoothed(cut_per_width):.4f}")
        # The box the walls compress to has phi_stage (phi_target without a press).
        phi_stage = phi_smoothed(cut_per_width, target)
        if corrections and phi_smoothed(cut_per_width) >= phi_stage - corrections[0]:
            corrections.pop(0)
            if not corrections and p.final_mix and final:
                # The last shake, 0.002 before the target: the grains' final places
                # (and so the smoothing's cut, measured next) come from it.
                walls.stop()
                _mix(scene, n, final_speed, final, rng, spec)
                mix_steps += final
                steps += final
                since_mix = 0
            cut_per_width = _cut_per_width(scene, n, walls, p.smooth_depth)
            target = box_for(cut_per_width)
        if since_mix >= p.mix_every and p.mix_steps and left > m:
            walls.stop()
            _mix(scene, n, mix_speed, p.mix_steps, rng, spec)
            mix_steps += p.mix_steps
            since_mix = 0
    walls.stop()
    pressed = {}
    if travel > 0.0:
        _grain_velocities(scene, n, np.zeros((n, 2)), np.zeros(n))
        pressed = _press(scene, walls, n, travel, lambda c: box_for(c) - widen, spec)
        steps += pressed.pop("steps")
        cut_per_width = pressed.pop("cut_per_width")
    _grain_velocities(scene, n, np.zeros((n, 2)), np.zeros(n))
    scene.step(1)  # one still step: the contact forces of the final state
    _grain_velocities(scene, n, np.zeros((n, 2)), np.zeros(n))
    c = scene.contacts()
    final_overlap = float(-c.gap.min()) if len(c) else 0.0
    progress.done()
    return {"steps": steps + 1, "mix_steps": mix_steps, "max_overlap": max_overlap,
            "n_jams": n_jams, "final_overlap": max(final_overlap, 0.0),
            "cut_per_width": cut_per_width, **pressed}


# Passes of the press's last approach: each measures the cut of the current box and
# moves the platens onto the box that cut gives (the cut changes little between passes).
PRESS_PASSES = 2


def _press(scene, walls, n, travel, final_box, spec):
    """The platens alone close the box by ``travel`` each at ``wall_speed``, the side
    walls (nearly) still: the grains they meet are swept into a jammed layer on each platen, so
    the smoothing cuts a flat face of many grains also on a sample below its jamming
    point (docs/model.md section 7, smoothing; docs/packing.md). ``final_box(cut)`` is the box
    of the target phi and aspect ratio for a cut ``cut`` per unit width; the last
    passes land on it with the cut measured there. Returns statistics."""
    p, dt = spec.packing, spec.solver.dt
    steps, max_overlap = 0, 0.0
    cut = _cut_per_width(scene, n, walls, p.smooth_depth)
    for _ in range(1 + PRESS_PASSES):
        target = final_box(cut)  # the side walls move only by the cut's correction
        left = max(int(math.ceil(np.abs(target - walls.faces()).max() / (p.wall_speed * dt))), 1)
        while left > 0:
            m = min(CHECK_EVERY, left)
            walls.move_to(walls.faces() + (target - walls.faces()) * (m / left), m, dt)
            scene.step(m)
            steps += m
            left -= m
            c = scene.contacts()
            if len(c):
                max_overlap = max(max_overlap, float(-c.gap.min()))
        walls.stop()
        _grain_velocities(scene, n, np.zeros((n, 2)), np.zeros(n))
        cut = _cut_per_width(scene, n, walls, p.smooth_depth)
    return {"steps": steps, "cut_per_width": cut, "press_travel": travel,
            "press_max_overlap": max_overlap}


def _mix(scene, n, speed, n_steps, rng, spec):
    """Frictionless, fully elastic shaking with random velocities, then rest."""
    p = spec.packing
    for a, b in (("grain", "grain"), ("grain", "wall")):
        scene.set_friction(a, b, 0.0)
        scene.set_restitution(a, b, 1.0)
    # No overlap recovery while elastic: the push-out velocity would be kept as energy.
    recovery = scene.recovery_speed
    scene.set_recovery(0.0)
    angle = rng.uniform(0.0, 2.0 * math.pi, n)
    v = speed * np.column_stack((np.cos(angle), np.sin(angle)))
    _grain_velocities(scene, n, v, np.zeros(n))
    ke0 = scene.kinetic_energy()
    done = 0
    while done < n_steps:
        m = min(CHECK_EVERY, n_steps - done)
        scene.step(m)
        done += m
        if scene.kinetic_energy() > MIX_KE_GROWTH * ke0:
            break  # Newton's law at many simultaneous impacts gains energy: stop shaking
    _grain_velocities(scene, n, np.zeros((n, 2)), np.zeros(n))
    scene.set_recovery(recovery)
    for a, b in (("grain", "grain"), ("grain", "wall")):
        scene.set_friction(a, b, p.friction)
        scene.set_restitution(a, b, 0.0)
