"""Sample preparation in 3D, first protocol (docs/model.md section 11.2): spheres, the
regular solids and random convex polyhedra.

:func:`pack_grains` (``shape`` one of :data:`GRAIN_SHAPES_3D`), in this order:

0. ``shapes``: each grain is a sphere of diameter ``d`` (uniform in ``size_range``) or
   the polyhedron inscribed in it (every vertex on that sphere): a regular solid in a
   uniformly random orientation, or the hull of ``n_vertices`` points uniform on the
   sphere (:func:`inscribed_shapes`). The diameters are scaled so that the grains' mean
   equivalent diameter (of the sphere of the same volume) is exactly 1, as in 2D.
1. ``deposit``: the grains start on a loose jittered lattice (of their circumscribed
   spheres) above a square prism of the final width ``W`` (four fixed side planes and a
   fixed bottom plane) and fall under gravity with friction ``deposit_mu`` until at rest
   (the rms speed below :data:`REST_SPEED` of the largest fall speed); gravity is set so
   that no sphere travels more than :data:`DEPOSIT_TRAVEL_PER_STEP` a step (the alert
   distance is larger).
   Polyhedra are deposited as themselves, not as spheres replaced afterwards: inscribed
   in the deposit of their spheres they would start at that deposit's fraction times
   their volume share (tetrahedra: about 0.58 x 0.12 = 0.07), and the press would travel
   several sample heights.
2. ``press``: no gravity, no friction; a driven top platen descends at ``wall_speed``
   from the deposit's top to the height ``H`` of the target solid fraction (``phi``: the
   grains' volume over the box ``W x W x H``, ``H = aspect_ratio W``); every
   ``mix_every`` steps it stops for :data:`MIX_STEPS` steps of frictionless mixing
   (random velocities of :data:`MIX_TRAVEL` diameters a phase), then the velocities are
   zeroed. An overlap beyond :data:`STALL_OVERLAP` while pressing is a jam: the target
   is refused.
3. ``final mix``: at the final box, ``final_mix_travel`` diameters of frictionless, fully
   elastic shaking (2D's final mix), then rest: a pressed sample has many grain pairs in
   contact (19 % of its bonded pairs within 1e-4 d at 500 spheres, phi 0.56), and the
   rigid contacts of such a skeleton, not the bonds, carry a compression; the paper's
   samples have few (about 2 %, docs/model.md section 7.1).
4. ``ends``, so that the platens load many grains, as 2D's smoothing makes them (without
   it the platens of a 1000-sphere sample touched 1 and 7 grains under load, its platen
   modulus was 0.75 against 1.06 from the central third's strain, and at 5000 spheres
   86 % of the breakages lay within 3 d of a platen):

   - polyhedra are cut flat, as 2D cuts its grains (:func:`_cut_ends`): every grain
     crossing a plane about :data:`END_CUT` inside the floor or the lid loses its part
     beyond it, and the sample moves onto the planes; the depth is the one that leaves
     exactly ``phi`` (:func:`_cut_depth`; the box was sized for it, so ``H/W`` comes out
     within a few per cent of ``aspect_ratio``, nearer for more grains);
   - spheres, which a cut would make polyhedra, are seated (:func:`_seat_ends`): every
     sphere within ``end_depth`` of the floor or the lid is pulled onto it
     (frictionless, no bounce, the others held), and one that would rest on another
     grain or touch a held one goes back where it was (it would make a chain of rigid
     contacts into the sample: pulled and let push the others, a 300-sphere sample's
     E_M went from 1.03 to 5.65); on a 1000-sphere sample 51 of the 63 spheres near the
     floor and all 55 near the lid were seated.

Both stages push overlaps out at up to 4 times the wall speed (2D's packing's
``PACKING_RECOVERY_OVER_WALL_SPEED``).

Not yet the full protocol of 2D: only the top wall presses (the side walls stay at
``W``), and spheres are seated, not cut. Units: lengths in the grains' mean equivalent
diameter (before the cut, as 2D).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cdem.errors import PackingError
from cdem.geometry3d import (
    MIN_CLIP_SHARE,
    clip_convex,
    cube,
    platonic,
    polyhedron_properties,
    random_convex,
    random_rotation,
)
from cdem.scene3d import Scene3D
from cdem.spec import PACKING_RECOVERY_OVER_WALL_SPEED

DEPOSIT_TRAVEL_PER_STEP = 0.25
DEPOSIT_ALERT = 0.3
REST_SPEED = 0.01
DEPOSIT_MAX_FALL_TIMES = 4.0
MIX_STEPS = 100
MIX_TRAVEL = 0.3
MIX_KE_GROWTH = 2.0
STALL_OVERLAP = 0.02
CHECK_EVERY = 50
# The densest random packing of spheres is about 0.64; a target above this is refused.
SPHERE_JAMMING = 0.64
REGULAR_SOLIDS = ("tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron")
GRAIN_SHAPES_3D = ("sphere", *REGULAR_SOLIDS, "random_convex")
# A random hull of points on a sphere is redrawn while its volume is below this share of
# the sphere's (four points nearly on a great circle make a sliver).
MIN_HULL_SHARE = 0.05
WALL_THICKNESS = 2.0
# The spheres' ends (:func:`_seat_ends`): the spheres within this distance [d] of the
# floor or the lid are pulled onto it, falling that distance in END_SEAT_FALL_STEPS steps,
# for at most END_SEAT_STEPS steps a round and END_SEAT_ROUNDS rounds.
END_DEPTH = 0.5
END_SEAT_FALL_STEPS = 200
END_SEAT_STEPS = 2000
END_SEAT_ROUNDS = 8
# Polyhedra are cut flat instead (:func:`_cut_ends`, 2D's ``smooth_depth``): the slabs of
# this thickness [d] inside the floor and the lid are cut off; the box is sized for the
# grains left, reckoning END_CUT_SHARE x phi for the solid fraction of a slab on a wall.
END_CUT = 0.2
END_CUT_SHARE = 0.5
END_CUT_GRID = 8


@dataclass
class Packed3D:
    """A packed 3D sample in the box ``(0, 0, 0, W, W, H)`` [d]: ``positions (n, 3)`` the
    grains' centroids, ``radii (n,)`` their bounding radii about the centroid (a sphere's
    own radius); ``vertices`` None for spheres, else a list of ``(k_i, 3)`` arrays, each
    grain's vertices about its centroid in the world frame; ``stats`` how it was made."""

    radii: np.ndarray
    positions: np.ndarray
    box: tuple
    stats: dict = field(default_factory=dict)
    vertices: list | None = None

    def volumes(self) -> np.ndarray:
        """Each grain's volume (the hull's, exact, for a polyhedron)."""
        if self.vertices is None:
            return 4.0 / 3.0 * math.pi * self.radii ** 3
        return np.array([polyhedron_properties(v).volume for v in self.vertices])

    @property
    def phi(self) -> float:
        w, h = self.box[3], self.box[5]
        return float(self.volumes().sum() / (w * w * h))


def inscribed_shapes(shape, n, rng, n_vertices=None):
    """``n`` unit-circumradius grains of ``shape`` (vertex arrays about the sphere's
    centre), or None for spheres: a regular solid in a uniformly random orientation, or
    (``random_convex``) the hull of ``n_vertices`` points uniform on the unit sphere,
    redrawn while its volume is below :data:`MIN_HULL_SHARE` of the sphere's."""
    if shape == "sphere":
        return None
    if shape in REGULAR_SOLIDS:
        base = platonic(shape, 1.0)
        return [base @ random_rotation(rng).T for _ in range(n)]
    if shape != "random_convex":
        raise ValueError(f"packing.shape: {shape!r} is not a 3D shape (one of "
                         f"{', '.join(GRAIN_SHAPES_3D)})")
    if n_vertices is None or int(n_vertices) != n_vertices or n_vertices < 4:
        raise ValueError("packing.n_vertices: a random convex polyhedron needs an integer "
                         f">= 4 (got {n_vertices!r})")
    out = []
    sphere = 4.0 / 3.0 * math.pi
    while len(out) < n:
        v = random_convex(int(n_vertices), rng, radius=1.0, squash=0.0)
        try:
            if polyhedron_properties(v).volume >= MIN_HULL_SHARE * sphere:
                out.append(v)
        except ValueError:
            pass   # a degenerate draw: drawn again
    return out


def platen_box(width: float):
    """The vertices of a square platen, ``3 width`` wide and :data:`WALL_THICKNESS` thick,
    centred on the origin."""
    return cube(1.0) * np.array([3.0 * width, 3.0 * width, WALL_THICKNESS])


def _lattice(diameters, width, rng):
    """Loose jittered lattice start: cells of the largest diameter plus 10 %."""
    cell = 1.1 * float(diameters.max())
    per_row = max(1, int(width // cell))
    pitch = width / per_row
    n = len(diameters)
    idx = np.arange(n)
    layer, rest = np.divmod(idx, per_row * per_row)
    row, col = np.divmod(rest, per_row)
    pos = np.column_stack(((col + 0.5) * pitch, (row + 0.5) * pitch,
                           (layer + 0.5) * cell + 0.5 * cell))
    pos[:, :2] += rng.uniform(-0.04, 0.04, (n, 2)) * pitch
    return pos


def pack_spheres(n, phi, **kwargs) -> Packed3D:
    """:func:`pack_grains` of spheres."""
    return pack_grains(n, phi, "sphere", **kwargs)


def pack_grains(n, phi, shape="sphere", n_vertices=None, aspect_ratio=2.0,
                size_range=(0.5, 1.5), seed=0, dt=0.1, deposit_mu=0.5, wall_speed=0.02,
                mix_every=500, final_mix_travel=20.0, end_depth=END_DEPTH,
                progress=None) -> Packed3D:
    """Pack ``n`` grains of ``shape`` to solid fraction ``phi`` in a square prism of height
    over width ``aspect_ratio`` (the module docstring). ``end_depth``: the spheres' seating
    depth; 0 leaves the ends as the mix left them (no seating, no cut). ``progress(phase,
    done, total)`` is called now and then. Raises ``ValueError`` for a bad argument and
    ``PackingError`` when the target is beyond the press's reach."""
    if int(n) != n or n < 8:
        raise ValueError(f"packing.n_particles: must be an integer >= 8 (got {n!r})")
    if shape == "sphere" and not 0.0 < phi <= SPHERE_JAMMING:
        raise ValueError(f"packing.phi: {phi!r} is beyond the 3D jamming fraction of spheres "
                         f"({SPHERE_JAMMING}); give phi in (0, {SPHERE_JAMMING}]")
    if not 0.0 < phi < 1.0:
        raise ValueError(f"packing.phi: must be in (0, 1) (got {phi!r})")
    lo, hi = (float(v) for v in size_range)
    if not 0.0 < lo <= hi:
        raise ValueError(f"packing.size_range: must be 0 < low <= high (got {size_range!r})")
    if not aspect_ratio > 0:
        raise ValueError(f"packing.aspect_ratio: must be > 0 (got {aspect_ratio!r})")
    rng = np.random.default_rng(seed)
    d = rng.uniform(lo, hi, int(n))
    units = inscribed_shapes(shape, int(n), rng, n_vertices)
    share = (np.ones(int(n)) if units is None else      # grain over sphere volume
             np.array([polyhedron_properties(u).volume for u in units]) / (4.0 / 3.0 * math.pi))
    d /= (d * np.cbrt(share)).mean()   # the grains' mean equivalent diameter 1
    volume = float((math.pi / 6.0 * d ** 3 * share).sum())
    width = (volume / (phi * aspect_ratio)) ** (1.0 / 3.0)
    cut = END_CUT if units is not None and end_depth > 0 else 0.0
    for _ in range(50 if cut else 0):   # phi W^2 H = volume - the two slabs cut off
        width = ((volume - 2.0 * cut * END_CUT_SHARE * phi * width ** 2)
                 / (phi * aspect_ratio)) ** (1.0 / 3.0)
    height = aspect_ratio * width
    box_h = height + 2.0 * cut   # the press's box, the cut slabs included
    start = _lattice(d, width, rng)
    top0 = float((start[:, 2] + 0.5 * d).max())
    v_max = DEPOSIT_TRAVEL_PER_STEP / dt
    g = v_max ** 2 / (2.0 * top0)

    recovery = PACKING_RECOVERY_OVER_WALL_SPEED * wall_speed   # as 2D's packing
    scene = Scene3D(dt=dt, gravity=(0.0, 0.0, -g), tol=1e-4, max_iter=200,
                    alert_distance=DEPOSIT_ALERT, recovery_speed=recovery, seed=seed)
    scene.set_friction("grain", "grain", deposit_mu)
    scene.set_friction("grain", "wall", deposit_mu)
    add_grains(scene, start, 0.5 * d, _scaled(d, units))
    _prism(scene, width)
    grains = np.arange(int(n))
    fall_steps = int(DEPOSIT_MAX_FALL_TIMES * 2.0 * top0 / v_max / dt) + 1
    done = 0
    while done < fall_steps:
        scene.step(CHECK_EVERY)
        done += CHECK_EVERY
        rms = float(np.sqrt((scene.velocities[grains] ** 2).sum(axis=1).mean()))
        if progress is not None:
            progress("deposit", done, fall_steps)
        if done > 4 * CHECK_EVERY and rms < REST_SPEED * v_max:
            break
    deposit_steps = done
    deposit_overlap = _max_overlap(scene)
    pos = scene.positions[grains]
    if units is None:
        deposit_top = float((pos[:, 2] + 0.5 * d).max())
    else:   # as deposited: each grain's vertices about its centroid
        units = [(scene.world_vertices(int(b)) - pos[b]) / (0.5 * d[b]) for b in grains]
        deposit_top = max(float(pos[b, 2] + 0.5 * d[b] * units[b][:, 2].max()) for b in grains)
    deposit_phi = volume / (width * width * deposit_top)

    if deposit_phi > phi:
        raise PackingError(f"packing.phi: {phi:g} is below the deposit's {deposit_phi:.4f} "
                           f"(deposit_mu {deposit_mu:g}); raise deposit_mu or phi", deposit_phi)
    # press: a frictionless scene of the deposited grains, the side and bottom planes and
    # a driven top platen
    press = Scene3D(dt=dt, tol=1e-4, max_iter=1000, recovery_speed=recovery, seed=seed + 1)
    press.set_restitution("grain", "grain", 0.0)
    add_grains(press, pos, 0.5 * d, _scaled(d, units))
    _prism(press, width)
    lid_z = max(deposit_top, box_h) + 1e-6
    lid = press.add_polyhedron(platen_box(width), position=(0.5 * width, 0.5 * width,
                                                           lid_z + 0.5 * WALL_THICKNESS),
                               material="wall", driven=True)
    press_steps = 0
    max_overlap = 0.0
    travel = lid_z - box_h
    n_press = int(math.ceil(travel / (wall_speed * dt))) if travel > 0 else 0
    moved = 0
    while moved < n_press:
        chunk = min(mix_every, n_press - moved)
        press.set_velocity(lid, (0.0, 0.0, -travel / (n_press * dt)))
        for first in range(0, chunk, CHECK_EVERY):
            m = min(CHECK_EVERY, chunk - first)
            press.step(m)
            press_steps += m
            overlap = _max_overlap(press)
            max_overlap = max(max_overlap, overlap)
            if overlap > STALL_OVERLAP:
                reached = volume / (width * width * (press.positions[lid][2]
                                                     - 0.5 * WALL_THICKNESS))
                raise PackingError(f"packing.phi: {phi:g} is beyond reach: the press jammed "
                                   f"at phi {reached:.4f} (overlap {overlap:.3f} d)", reached)
        moved += chunk
        press.set_velocity(lid, (0.0, 0.0, 0.0))
        _mix(press, grains, rng, dt)
        if progress is not None:
            progress("press", moved, n_press)
    if final_mix_travel > 0:   # the grains shaken apart at the final box (2D's final mix)
        _mix(press, grains, rng, dt, int(round(final_mix_travel / MIX_TRAVEL * MIX_STEPS)),
             elastic=True)
    for b in grains:
        press.set_velocity(int(b), (0.0, 0.0, 0.0))
    press.step(CHECK_EVERY)
    for b in grains:
        press.set_velocity(int(b), (0.0, 0.0, 0.0))
    final = press.positions[grains]
    vertices = None if units is None else [press.world_vertices(int(b)) - final[b]
                                           for b in grains]
    seated = held = n_cut = 0
    settled, end_overlap = True, 0.0
    if cut:   # at the depth that leaves phi exactly
        cut = _cut_depth(final, vertices, box_h, width, phi)
        final, vertices, n_cut = _cut_ends(final, vertices, box_h, cut, phi, seed)
        height = box_h - 2.0 * cut
    elif end_depth > 0:
        final, vertices, seated, held, settled, end_overlap = _seat_ends(
            final, 0.5 * d, vertices, width, height, end_depth, dt, recovery, seed + 2)
    radii = 0.5 * d if vertices is None else np.array([np.linalg.norm(v, axis=1).max()
                                                        for v in vertices])
    packed = Packed3D(radii=radii, positions=final, box=(0.0, 0.0, 0.0, width, width, height),
                      vertices=vertices)
    packed.stats = {"n_particles": int(n), "shape": shape,
                    "n_vertices": int(n_vertices) if shape == "random_convex" else 0,
                    "phi_target": float(phi), "phi": packed.phi,
                    "width": width, "height": height, "aspect_ratio": height / width,
                    "deposit_steps": deposit_steps, "deposit_phi": deposit_phi,
                    "deposit_overlap": deposit_overlap, "press_steps": press_steps,
                    "max_overlap": max_overlap,
                    "final_overlap": _max_overlap(press), "final_mix_travel": final_mix_travel,
                    "end_depth": end_depth, "end_grains_seated": seated,
                    "end_grains_held": held, "end_seat_settled": settled,
                    "end_overlap": end_overlap, "end_cut": cut, "end_grains_cut": n_cut,
                    "seed": int(seed)}
    return packed


def add_grains(scene, positions, radii, vertices=None, material="grain", driven=None):
    """Spheres of ``radii`` at ``positions``, or (``vertices`` not None: one ``(k, 3)``
    array a grain, about its body-frame origin) the polyhedra with their origins there;
    ``driven`` (a boolean a grain) the grains held (driven at rest); the packing's and the
    compression's one way to put grains in a scene."""
    for k, p in enumerate(positions):
        held = bool(driven[k]) if driven is not None else False
        if vertices is None:
            scene.add_sphere(float(radii[k]), position=p, material=material, driven=held)
        else:
            scene.add_polyhedron(vertices[k], position=p, material=material, driven=held)


def _scaled(d, units):
    """The polyhedra ``0.5 d units`` (None for spheres)."""
    return None if units is None else [0.5 * dk * u for dk, u in zip(d, units, strict=True)]


def _prism(scene, width, bottom=True):
    """The four side planes of the square prism of width ``width`` and (``bottom``) its
    bottom plane."""
    planes = (((0, 0, 0), (1, 0, 0)), ((width, 0, 0), (-1, 0, 0)), ((0, 0, 0), (0, 1, 0)),
              ((0, width, 0), (0, -1, 0)))
    if bottom:
        planes = (((0, 0, 0), (0, 0, 1)), *planes)
    for point, normal in planes:
        scene.add_plane(point=point, normal=normal, material="wall")


def _cut_volume(pos, vertices, box_h, cut):
    """The grains' volume beyond the planes ``cut`` inside the floor and the lid."""
    total = 0.0
    for p, v in zip(pos, vertices, strict=True):
        z = v[:, 2] + p[2]
        if z.min() >= cut and z.max() <= box_h - cut:
            continue
        w = v + p
        whole = polyhedron_properties(w).volume
        for plane, normal in (((0.0, 0.0, cut), (0.0, 0.0, 1.0)),
                              ((0.0, 0.0, box_h - cut), (0.0, 0.0, -1.0))):
            if w is not None and ((w - plane) @ np.asarray(normal)).min() < -1e-12:
                w = clip_convex(w, plane, normal)
        total += whole - (polyhedron_properties(w).volume if w is not None else 0.0)
    return total


def _cut_depth(pos, vertices, box_h, width, phi):
    """The cut depth (within 1e-6 d) whose cut sample has solid fraction ``phi``: the
    grains' volume left over ``W^2 (box_h - 2 depth)``, on a grid of
    :data:`END_CUT_GRID` depths from ``END_CUT / 4`` to ``2 END_CUT`` (it need not grow
    with the depth: a slab on a wall can hold more than the bulk's fraction), then
    bisection in the first interval that crosses ``phi``. A target no depth reaches is a
    :class:`PackingError` naming the fractions reached."""
    volume = sum(polyhedron_properties(v).volume for v in vertices)

    def fraction(c):
        return (volume - _cut_volume(pos, vertices, box_h, c)) / (width ** 2 * (box_h - 2 * c))

    grid = np.linspace(0.25 * END_CUT, 2.0 * END_CUT, END_CUT_GRID)
    values = np.array([fraction(c) for c in grid]) - phi
    crossing = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    if values[0] == 0.0:
        return float(grid[0])
    if not len(crossing):
        raise PackingError(f"packing.phi: no cut of the ends leaves {phi:g} (the cut sample's "
                           f"fraction from {values.min() + phi:.4f} to {values.max() + phi:.4f}"
                           "); pack it again with another seed", float(values[0] + phi))
    lo, hi = grid[crossing[0]], grid[crossing[0] + 1]
    rising = values[crossing[0]] < 0
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        below = fraction(mid) < phi
        lo, hi = (mid, hi) if below == rising else (lo, mid)
    return 0.5 * (lo + hi)


def _cut_ends(pos, vertices, box_h, cut, phi=float("nan"), seed=0):
    """Cut the polyhedra flat: every grain crossing the plane ``cut`` above the floor or
    below the lid (at ``box_h``) loses its part beyond it (:func:`clip_convex`), and the
    sample is moved down by ``cut``, so that the platens rest on the cut faces at 0 and
    ``box_h - 2 cut``. Returns the centroids, the vertices about them and the number of
    grains cut. A grain that would keep less than :data:`MIN_CLIP_SHARE` of its volume
    (it lies within a cut slab) is a :class:`PackingError` (``phi``, ``seed``: the
    target's, for the message)."""
    new_pos, new_vertices, n_cut = pos.copy(), list(vertices), 0
    for b, (p, v) in enumerate(zip(pos, vertices, strict=True)):
        w = v + p
        changed = False
        for plane, normal in (((0.0, 0.0, cut), (0.0, 0.0, 1.0)),
                              ((0.0, 0.0, box_h - cut), (0.0, 0.0, -1.0))):
            side = (w - plane) @ np.asarray(normal)
            if side.min() < -1e-12:
                w = clip_convex(w, plane, normal)
                if w is None:
                    raise PackingError(
                        f"packing.seed: grain {b} lies within the {cut:.3f} d cut off an end "
                        f"of the sample (less than {MIN_CLIP_SHARE:.1%} of it would be left); "
                        f"pack it again with another seed (got {seed})", phi)
                changed = True
        if changed:
            n_cut += 1
            centroid = polyhedron_properties(w).centroid
            new_pos[b], new_vertices[b] = centroid, w - centroid
    new_pos[:, 2] -= cut
    return new_pos, new_vertices, n_cut


def _seat_ends(pos, radii, vertices, width, height, depth, dt, recovery, seed):
    """Bring the end grains onto the floor and the lid, touching no other grain: each grain
    whose lowest (highest) point is within ``depth`` of the floor (of the lid at
    ``height``) is pulled towards it, frictionless and without bounce, every other grain
    held where it is, until at rest (at most :data:`END_SEAT_STEPS` steps). A pulled grain
    that then does not rest on its platen, or touches another grain, goes back where it
    was and the rest are pulled again from the start, until every pulled grain rests on
    its platen alone (at most :data:`END_SEAT_ROUNDS` rounds; if they do not settle by
    then, every grain stays where it was). Returns the positions, the vertices (about the
    centroids, world frame; None for spheres), the number of grains seated, the number
    held back, whether the rounds settled and the largest overlap of the last round."""
    n = len(radii)
    if vertices is None:
        lo, hi = pos[:, 2] - radii, pos[:, 2] + radii
    else:
        lo = np.array([p[2] + v[:, 2].min() for p, v in zip(pos, vertices, strict=True)])
        hi = np.array([p[2] + v[:, 2].max() for p, v in zip(pos, vertices, strict=True)])
    side = np.zeros(n)
    side[hi > height - depth] = 1.0
    side[lo < depth] = -1.0   # (a grain near both ends, in a sample one grain tall: down)
    pull = side != 0
    candidates = int(pull.sum())
    g = 2.0 * depth / (END_SEAT_FALL_STEPS * dt) ** 2   # falls ``depth`` in that many steps
    for _ in range(END_SEAT_ROUNDS):
        scene = Scene3D(dt=dt, tol=1e-4, max_iter=1000, recovery_speed=recovery, seed=seed)
        scene.set_restitution("grain", "grain", 0.0)
        add_grains(scene, pos, radii, vertices, driven=~pull)
        floor = scene.add_plane(point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
                                material="wall")
        _prism(scene, width, bottom=False)
        lid = scene.add_plane(point=(0.0, 0.0, height), normal=(0.0, 0.0, -1.0),
                              material="wall")
        masses = scene.masses
        moving = np.flatnonzero(pull)
        for b in moving:
            scene.apply_force(int(b), (0.0, 0.0, side[b] * g * masses[b]))
        done = 0
        while done < END_SEAT_STEPS and len(moving):
            scene.step(CHECK_EVERY)
            done += CHECK_EVERY
            rms = float(np.sqrt((scene.velocities[moving] ** 2).sum(axis=1).mean()))
            if done >= END_SEAT_FALL_STEPS and rms < REST_SPEED * g * END_SEAT_FALL_STEPS * dt:
                break
        ij = scene.contacts()[["body_i", "body_j"]].to_numpy()
        on_platen = np.zeros(n, bool)
        for plane, sign in ((floor, -1.0), (lid, 1.0)):
            rows = ij[(ij == plane).any(axis=1)]
            others = rows[rows != plane]
            on_platen[others[side[others] == sign]] = True
        # Grains in contact: side by side on a platen is fine; otherwise the pulled grain
        # not on its platen is to blame (it rests on the other: a chain of rigid contacts
        # into the sample), or a pulled grain against a held one
        pairs = ij[(ij < n).all(axis=1)]
        blame = pull[pairs] & ~(on_platen[pairs] & pull[pairs]).all(axis=1)[:, None]
        either = blame & ~on_platen[pairs]          # the one off its platen, if any
        blame = np.where(either.any(axis=1)[:, None], either, blame)
        bad = np.zeros(n, bool)
        bad[pairs[blame]] = True
        held = pull & (bad | ~on_platen)
        if not held.any():
            break
        pull &= ~held
    else:   # not settled: the last round's grains moved beside ones now put back; none kept
        return pos, vertices, 0, candidates, False, 0.0
    new = scene.positions[:n].copy()
    new[~pull] = pos[~pull]
    new_vertices = None if vertices is None else [
        scene.world_vertices(int(b)) - new[b] if pull[b] else vertices[b] for b in range(n)]
    return (new, new_vertices, int(pull.sum()), candidates - int(pull.sum()), True,
            _max_overlap(scene))


def _max_overlap(scene) -> float:
    contacts = scene.contacts()
    return float(max(0.0, -contacts["gap"].min())) if len(contacts) else 0.0


def _mix(scene, grains, rng, dt, n_steps=MIX_STEPS, elastic=False):
    """``n_steps`` steps of random velocities (speed ``MIX_TRAVEL`` d per
    :data:`MIX_STEPS` steps), then rest. ``elastic``: frictionless restitution 1 with
    the overlap recovery off (its push-out would be kept as energy), stopped early if the
    kinetic energy grows by :data:`MIX_KE_GROWTH` (2D's ``_mix``)."""
    speed = MIX_TRAVEL / (MIX_STEPS * dt)
    recovery = scene.recovery_speed
    if elastic:
        scene.set_restitution("grain", "grain", 1.0)
        scene.set_restitution("grain", "wall", 1.0)
        scene.set_recovery(0.0)
    for b in grains:
        v = rng.normal(0.0, 1.0, 3)
        scene.set_velocity(int(b), speed * v / np.linalg.norm(v))
    ke0 = scene.kinetic_energy()
    done = 0
    while done < n_steps:
        m = min(CHECK_EVERY, n_steps - done)
        scene.step(m)
        done += m
        if elastic and scene.kinetic_energy() > MIX_KE_GROWTH * ke0:
            break
    for b in grains:
        scene.set_velocity(int(b), (0.0, 0.0, 0.0))
    if elastic:
        scene.set_restitution("grain", "grain", 0.0)
        scene.set_restitution("grain", "wall", 0.0)
        scene.set_recovery(recovery)
