"""The Python scripting API in 3D: build a scene of rigid spheres, convex polyhedra and
fixed planes and step it under Moreau-Jean NSCD (``docs/engine.md``, "Three
dimensions").

Example::

    from cdem import Scene3D
    from cdem.geometry3d import cube
    s = Scene3D(dt=1e-3, gravity=(0.0, 0.0, -9.81))
    s.set_friction("grain", "wall", 0.5)
    s.add_plane(point=(0, 0, 0), normal=(0, 0, 1), material="wall")
    s.add_polyhedron(cube(1.0), position=(0, 0, 0.5), material="grain")
    s.step(1000)

Frames: positions are centroids; orientations are unit quaternions ``(w, x, y, z)`` of
the frame the body's vertices were given in (a sphere's: its own); angular velocities
``omega`` are in the world frame. Internally a polyhedron is stored in its principal
frame (:mod:`cdem.geometry3d`); ``orientations`` converts back. Units are the caller's.

Cohesive bonds (``bond``, ``bond_pairs``, ``bond_delaunay``, ``bonds``, ``breakages``,
``critical_dt``): three interactions a bonded pair, the law of ``laws.cohesion``
(docs/model.md section 11.1), explicit or implicit own-body dashpots as in 2D.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from cdem.args import finite_scalar, finite_vector, nonnegative, positive
from cdem.bondset import BondSet
from cdem.engine import layout as L
from cdem.engine.arrays import bond_arrays3, empty_contacts3, empty_pairs3
from cdem.engine.laws.cohesion import (
    CohesionParams,
    bond_rows3,
    cohesion_of,
    interaction_state3,
    one_bond,
    pair_bond_args,
)
from cdem.engine.layout import (
    GAP3,
    KIND_PLANE,
    KIND_POLYHEDRON,
    KIND_SPHERE,
    MAX_PATCH,
    N3,
    PX3,
    R13,
    R23,
    RN3,
    STAT_NAMES,
    T13,
    T23,
    Bodies3D,
    Engine3D,
    Shapes3D,
)
from cdem.engine.step import RUNAWAY
from cdem.engine.step3d import run_chunk3_for
from cdem.geometry3d import (
    Polyhedron,
    matrix_to_quat,
    polyhedron_properties,
    quat_conjugate,
    quat_multiply,
    quat_to_matrix,
    sphere_properties,
)
from cdem.materials import MaterialTable
from cdem.scene import BOND_MODES, DAMPING_TREATMENTS

# As in 2D (cdem.scene): alert distance and skin in mean equivalent diameters of the free
# bodies (the diameter of the sphere of equal volume), the large-body factor, and the
# initial pair capacity per body.
DEFAULT_ALERT_FACTOR = 0.05
DEFAULT_SKIN_FACTOR = 0.1
LARGE_BODY_FACTOR = 4.0
PAIRS_PER_BODY = 8
# A given orientation must be a unit quaternion to this tolerance; it is then normalised.
QUAT_NORM_TOL = 1e-6


def _unit_quaternion(value) -> np.ndarray:
    q = finite_vector("orientation", value, 4)
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise ValueError(f"orientation: must be a unit quaternion (w, x, y, z) "
                         f"(got {value!r}, norm {norm:g})")
    return q / norm


def _plane_quaternion(normal) -> np.ndarray:
    """A unit quaternion turning +z onto ``normal`` (unit)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ normal)
    if c < -1.0 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])  # half a turn about x
    axis = np.cross(z, normal)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


class Scene3D:
    """A 3D scene of rigid spheres, convex polyhedra and fixed planes under Moreau-Jean
    NSCD: the 2D :class:`cdem.Scene`'s parameters (``dt``, ``gravity`` (3 numbers),
    ``theta``, ``tol``, ``max_iter``, ``alert_distance``, ``skin``, ``recovery_speed``,
    ``recovery_rate``, ``seed``, ``steps_per_chunk``, ``bond_displacement``,
    ``bond_damping``), with the same meaning. Not in 3D: ``watch_distance``,
    ``relaxation``, ``narrow_skip`` and ``sleeping_pairs`` (every candidate pair is tested
    every step)."""

    def __init__(self, dt=1e-3, gravity=(0.0, 0.0, 0.0), theta=0.5, tol=1e-6, max_iter=10_000,
                 *, alert_distance=None, skin=None, recovery_speed=0.0, recovery_rate=0.2,
                 seed=0, steps_per_chunk=1000, bond_displacement="objective",
                 bond_damping="auto"):
        self.dt = positive("dt", dt)
        self.gravity = finite_vector("gravity", gravity, 3)
        theta = finite_scalar("theta", theta)
        if not 0.5 <= theta <= 1.0:
            raise ValueError(f"theta: must be in [0.5, 1] (got {theta!r})")
        self.theta = theta
        self.tol = positive("tol", tol)
        if int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"max_iter: must be an integer >= 1 (got {max_iter!r})")
        self.max_iter = int(max_iter)
        self._alert = None if alert_distance is None else nonnegative(
            "alert_distance", alert_distance)
        self._skin = None if skin is None else positive("skin", skin)
        self.recovery_speed = nonnegative("recovery_speed", recovery_speed)
        rate = finite_scalar("recovery_rate", recovery_rate)
        if not 0.0 <= rate <= 1.0:
            raise ValueError(f"recovery_rate: must be in [0, 1] (got {recovery_rate!r})")
        self.recovery_rate = rate
        if int(seed) != seed or seed < 0:
            raise ValueError(f"seed: must be an integer >= 0 (got {seed!r})")
        self.seed = int(seed)
        if int(steps_per_chunk) != steps_per_chunk or steps_per_chunk < 1:
            raise ValueError(f"steps_per_chunk: must be an integer >= 1 (got {steps_per_chunk!r})")
        self.steps_per_chunk = int(steps_per_chunk)
        if bond_displacement not in BOND_MODES:
            raise ValueError(f"bond_displacement: must be one of {', '.join(BOND_MODES)} "
                             f"(got {bond_displacement!r})")
        self.bond_displacement = bond_displacement
        if bond_damping not in DAMPING_TREATMENTS:
            raise ValueError(f"bond_damping: must be one of {', '.join(DAMPING_TREATMENTS)} "
                             f"(got {bond_damping!r})")
        self.bond_damping = bond_damping
        self._damping_used = None   # chosen at the first step after the bonds change
        self._bondset = BondSet.empty(3)
        self._bonds_stepped = False  # the bonds' last pass input is the engine's
        self.time = 0.0
        self.n_steps = 0
        self._materials = MaterialTable()
        self._kind: list[int] = []
        self._shape: list[Polyhedron | float | None] = []
        self._mass: list[float] = []
        self._inertia: list[np.ndarray] = []
        self._frame: list[np.ndarray] = []   # quaternion: given frame -> principal frame
        self._material_of: list[int] = []
        self._driven: list[bool] = []
        self._force: list[np.ndarray] = []
        self._pos: list[np.ndarray] = []
        self._quat: list[np.ndarray] = []    # of the principal frame
        self._vel: list[np.ndarray] = []
        self._engine = None
        self._step_stats = np.zeros((0, len(STAT_NAMES)))
        self._tracked = np.zeros(0, np.int64)
        self._reaction_sum = np.zeros((0, 6))
        self._reaction_steps = 0

    # ------------------------------------------------------------------ materials

    def set_friction(self, material_a: str, material_b: str, mu: float) -> None:
        """Coulomb coefficient between two materials (symmetric; default 0)."""
        self._materials.set_friction(material_a, material_b, mu)
        self._refresh_tables()

    def set_restitution(self, material_a: str, material_b: str, e: float) -> None:
        """Normal restitution (Newton) between two materials, in [0, 1] (default 0)."""
        self._materials.set_restitution(material_a, material_b, e)
        self._refresh_tables()

    def friction(self, material_a: str, material_b: str) -> float:
        return self._materials.get_friction(material_a, material_b)

    def restitution(self, material_a: str, material_b: str) -> float:
        return self._materials.get_restitution(material_a, material_b)

    def _refresh_tables(self):
        if self._engine is not None:
            if len(self._materials.ids) != self._engine.mu.shape[0]:
                self._invalidate()
                return
            mu, e = self._materials.tables()
            self._engine = self._engine._replace(mu=mu, e=e)

    # ------------------------------------------------------------------ bodies

    def _add_body(self, kind, shape, mass, inertia, frame, position, quat, velocity, omega,
                  material, driven):
        vel = finite_vector("velocity", velocity, 3)
        om = finite_vector("omega", omega, 3)
        if not isinstance(driven, (bool, np.bool_)):
            raise ValueError(f"driven: expected a bool (got {driven!r})")
        mat = self._materials.id(material)
        self._sync_from_arrays()
        self._kind.append(kind)
        self._shape.append(shape)
        self._mass.append(mass)
        self._inertia.append(np.asarray(inertia, dtype=float))
        self._frame.append(frame)
        self._material_of.append(mat)
        self._driven.append(bool(driven))
        self._force.append(np.zeros(6))
        self._pos.append(np.asarray(position, dtype=float))
        self._quat.append(quat)
        self._vel.append(np.concatenate((vel, om)))
        self._engine = None
        return len(self._kind) - 1

    def add_sphere(self, radius, position=(0.0, 0.0, 0.0), orientation=(1.0, 0.0, 0.0, 0.0),
                   velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), density=1.0,
                   material="default", driven=False) -> int:
        """Add a sphere; returns its body index."""
        r = positive("radius", radius)
        density = positive("density", density)
        pos = finite_vector("position", position, 3)
        q = _unit_quaternion(orientation)
        volume, second = sphere_properties(r)
        return self._add_body(KIND_SPHERE, r, density * volume, np.full(3, density * second),
                              np.array([1.0, 0.0, 0.0, 0.0]), pos, q, velocity, omega,
                              material, driven)

    def add_polyhedron(self, vertices, position=(0.0, 0.0, 0.0),
                       orientation=(1.0, 0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0),
                       omega=(0.0, 0.0, 0.0), density=1.0, material="default",
                       driven=False) -> int:
        """Add the convex hull of ``vertices (k >= 4, 3)`` (body frame); returns its index.

        ``position`` is where the body-frame origin goes and ``orientation`` the unit
        quaternion (w, x, y, z) of the body frame (a quaternion off unit length by more
        than 1e-6 is refused, one within it normalised); the body is stored about its
        centroid in its principal axes (``positions`` reports the centroid). ``driven``:
        the velocity is prescribed (``set_velocity``), infinite mass in the solve.
        """
        hull = polyhedron_properties(vertices)
        density = positive("density", density)
        pos = finite_vector("position", position, 3)
        q = _unit_quaternion(orientation)
        given = quat_to_matrix(q)
        centroid = pos + given @ hull.centroid
        frame = matrix_to_quat(hull.rotation)
        principal = quat_multiply(q, frame)
        return self._add_body(KIND_POLYHEDRON, hull, density * hull.volume,
                              density * hull.inertia, frame, centroid,
                              principal / np.linalg.norm(principal), velocity, omega,
                              material, driven)

    def add_plane(self, point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
                  material="default") -> int:
        """Add a fixed half-space: the bodies stay on the side ``normal`` points to.
        Returns its body index (its ``positions`` row is ``point``)."""
        p = finite_vector("point", point, 3)
        n = finite_vector("normal", normal, 3)
        length = float(np.linalg.norm(n))
        if length == 0.0:
            raise ValueError(f"normal: must be a nonzero vector (got {normal!r})")
        q = _plane_quaternion(n / length)
        return self._add_body(KIND_PLANE, None, math.inf, np.full(3, math.inf),
                              np.array([1.0, 0.0, 0.0, 0.0]), p, q, (0.0, 0.0, 0.0),
                              (0.0, 0.0, 0.0), material, True)

    def _check_body(self, body):
        if not isinstance(body, (int, np.integer)) or not 0 <= body < len(self._kind):
            raise ValueError(f"body: no body with index {body!r} (scene has {len(self._kind)})")
        return int(body)

    def shape(self, body):
        """Body ``body``'s shape: its :class:`~cdem.geometry3d.Polyhedron` (principal
        frame), a sphere's radius, or None for a plane."""
        return self._shape[self._check_body(body)]

    def world_vertices(self, body) -> np.ndarray:
        """A polyhedron's vertices ``(k, 3)`` where they are now, in the world frame."""
        b = self._check_body(body)
        if self._kind[b] != KIND_POLYHEDRON:
            raise ValueError(f"body: {b} is not a polyhedron")
        rot = quat_to_matrix(self.principal_orientations[b])
        return self._shape[b].vertices @ rot.T + self.positions[b]

    def set_velocity(self, body, velocity, omega=(0.0, 0.0, 0.0)) -> None:
        """Set a body's velocity and world angular velocity (a driven body's motion)."""
        b = self._check_body(body)
        v = np.concatenate((finite_vector("velocity", velocity, 3),
                            finite_vector("omega", omega, 3)))
        if self._engine is not None:
            self._engine.bodies.vel[b] = v
        self._vel[b] = v

    def apply_force(self, body, force, torque=(0.0, 0.0, 0.0)) -> None:
        """Constant external force and torque (world frame) on a body until changed."""
        b = self._check_body(body)
        self._force[b] = np.concatenate((finite_vector("force", force, 3),
                                         finite_vector("torque", torque, 3)))
        if self._engine is not None:
            self._refresh_external_force()

    def set_recovery(self, speed: float) -> None:
        """Change the overlap recovery speed from the next step on (0: pure Moreau-Jean),
        as 2D's ``Scene.set_recovery``."""
        self.recovery_speed = nonnegative("recovery_speed", speed)
        if self._engine is not None:
            self._engine.fparams[L.P_REC_SPEED] = self.recovery_speed

    def set_gravity(self, gravity) -> None:
        self.gravity = finite_vector("gravity", gravity, 3)
        if self._engine is not None:
            self._refresh_external_force()

    # ------------------------------------------------------------------ bonds

    def equivalent_radius(self, body) -> float:
        """The radius of the sphere of the same volume (a sphere's own radius); planes have
        none."""
        b = self._check_body(body)
        if self._kind[b] == KIND_PLANE:
            raise ValueError(f"body: {b} is a plane (no radius)")
        return (3.0 * self._volume(b) / (4.0 * math.pi)) ** (1.0 / 3.0)

    def bond(self, body_i, body_j, cohesion: CohesionParams | None = None, *, section=None,
             replace=False, **constants) -> np.ndarray:
        """Bond two bodies with three cohesive interactions (docs/model.md section 11) of
        the constants ``cohesion`` (or given one by one, as in 2D's ``Scene.bond``).

        The points: on the circle of radius ``R = R_over_r min(r_i, r_j)`` (``r`` the
        equivalent radius) about the centre line, in the plane orthogonal to it, 120
        degrees apart, the first along ``n0 x e`` (``e`` the world axis least aligned with
        ``n0``), the same world offsets on both bodies. ``section``: ``S`` per interaction
        (None: ``pi R^2 / 3``). ``cohesion.n_pts`` is 2D's: a 3D pair has three (``n_pts =
        1`` is refused). Taken in the current configuration; returns the new
        interactions' indices."""
        i, j = self._check_body(body_i), self._check_body(body_j)
        cohesion, sections = one_bond(i, j, cohesion, constants, section)
        return self.bond_pairs([[i, j]], cohesion, section=sections, replace=replace)

    def bond_pairs(self, pairs, cohesion: CohesionParams | None = None, *, section=None,
                   replace=False, **constants) -> np.ndarray:
        """:meth:`bond` for each row of ``pairs (p, 2)``; ``section`` None or ``(p,)``
        values. Returns the new interactions' indices (three a pair, pair-major)."""
        cohesion = cohesion_of(cohesion, constants, "bond_pairs")
        if cohesion.n_pts != CohesionParams().n_pts and cohesion.n_pts != L.N_PTS3:
            raise ValueError(f"n_pts: a 3D bond has {L.N_PTS3} interactions (n_pts is 2D's; "
                             f"got {cohesion.n_pts})")
        n = self.n_bodies
        pairs, section = pair_bond_args(pairs, n, section)
        planes = [int(b) for b in np.unique(pairs) if self._kind[b] == KIND_PLANE]
        if planes:
            raise ValueError(f"pairs: body {planes[0]} is a plane (a plane cannot be bonded)")
        a = self._state()
        i, j = pairs[:, 0], pairs[:, 1]
        radii = np.zeros(n)
        for b in np.unique(pairs):
            radii[b] = self.equivalent_radius(int(b))
        invm = a.bodies.invm
        inv = invm[i] + invm[j]
        m_eff = np.where(inv > 0.0, 1.0 / np.where(inv > 0.0, inv, 1.0), np.inf)
        rows = bond_rows3(a.bodies.pos[i], a.bodies.pos[j], a.bodies.quat[i], a.bodies.quat[j],
                          radii[i], radii[j], m_eff, section, cohesion)
        self._bondset = self._current_bonds().with_pairs(pairs, L.N_PTS3, rows, n,
                                                         replace=replace)
        self._damping_used = None
        a.iparams[L.I_IMPLICIT_DAMPING] = 0
        self._engine = a._replace(bonds=self._bond_arrays())
        self._bonds_stepped = False
        total = len(self._bondset)
        return np.arange(total - L.N_PTS3 * len(pairs), total) if total else np.zeros(0, int)

    def _bond_arrays(self, bodies=None):
        s = self._bondset
        b = self._engine.bodies if bodies is None else bodies
        return bond_arrays3(s.bb, s.bf, self.n_bodies, b.invm, b.iinv,
                            self._damping_used == "implicit", s.state, s.events, s.out)

    @property
    def bond_damping_used(self) -> str | None:
        """``"explicit"`` or ``"implicit"``: the dashpots' treatment chosen at the last
        step; None with no bonds, or before the first step after bonds were added."""
        return self._damping_used if self.n_interactions else None

    def _choose_damping(self):
        """The treatment of ``bond_damping`` for the bonds as they are (``auto``: explicit
        if ``dt`` is within its predicted limit), the engine's bonds rebuilt for it; a
        warning if ``dt`` exceeds the predicted limit of the treatment used."""
        from cdem.stability import choose_damping

        a = self._engine
        used = choose_damping(self.bond_damping, self.dt, self.critical_dt)
        self._damping_used = used
        a.iparams[L.I_IMPLICIT_DAMPING] = int(used == "implicit")
        a.istate[L.S_DAMP_DIRTY] = 1
        self._bondset = BondSet.of(a.bonds)
        self._engine = a._replace(bonds=self._bond_arrays())

    def _current_bonds(self) -> BondSet:
        """The bonds where the engine keeps them (a view), else the scene's own."""
        if self._engine is not None:
            return BondSet.of(self._engine.bonds)
        return self._bondset

    def bond_delaunay(self, cohesion: CohesionParams | None = None, *, bodies=None,
                      section="voronoi", z=None, seed=0, box=None, rule="mirror",
                      max_bond_length_factor=2.5, replace=False, **constants) -> dict:
        """Bond the Delaunay neighbours (the tetrahedralisation of the centres) among
        ``bodies`` (default: every free sphere and polyhedron), as 2D's
        :func:`cdem.prep.network.bond_delaunay`: hull slivers dropped (``rule``), sections
        ``voronoi`` (the clipped Voronoi facet's area / 3), ``diameter`` (``pi min(r_i,
        r_j)^2 / 3``) or ``radius`` (``pi R^2 / 3``), reduced at random to mean
        coordination ``z`` (seeded). Returns the network's statistics."""
        from cdem.prep.network import bond_delaunay
        cohesion = cohesion_of(cohesion, constants, "bond_delaunay")
        return bond_delaunay(self, cohesion, bodies=bodies, section=section, z=z, seed=seed,
                             box=box, rule=rule, max_bond_length_factor=max_bond_length_factor,
                             replace=replace)

    @property
    def driven(self) -> np.ndarray:
        """(n,) bool: the bodies whose motion is prescribed (driven bodies and planes)."""
        return np.array(self._driven, dtype=bool)

    @property
    def n_interactions(self) -> int:
        return len(self._current_bonds())

    def bonds(self):
        """DataFrame, one row per cohesive interaction (the state of the last step's pass;
        before any step, at the current configuration): ``body_i, body_j, point, alive,
        delta_n, delta_t (|Delta_t|), fn (tension positive), ft (|F_t|), nx, ny, nz, fx, fy,
        fz`` (the force on ``body_j``)."""
        a = self._state()
        bonds = a.bonds
        objective = self.bond_displacement == "objective"
        if len(bonds.bb):
            if self._bonds_stepped:
                interaction_state3(a.pos_m, a.quat_m, bonds.bvel, bonds.bb, bonds.bf,
                                   bonds.b_state, bonds.bout, objective)
            else:
                interaction_state3(a.bodies.pos, a.bodies.quat, a.bodies.vel, bonds.bb,
                                   bonds.bf, bonds.b_state, bonds.bout, objective)
        return BondSet.of(bonds).table()

    def bond_states(self) -> np.ndarray:
        """Each interaction's state (``layout.ALIVE``, ``BROKEN_TENSION``, ``BROKEN_SHEAR``),
        a copy; cheaper than :meth:`bonds` when only the counts are wanted."""
        return self._current_bonds().state.copy()

    def breakages(self):
        """DataFrame of every breakage: step, time, bodies, interaction, x, y, z (the
        midpoint of the two points then), mode (tension or shear)."""
        return self._current_bonds().breakages(self.dt)

    def critical_dt(self, damping: str | None = None) -> float:
        """Predicted largest stable step of the cohesive forces (``math.inf`` without
        alive bonds): ``damping`` ``"explicit"``, ``"implicit"`` or ``"none"`` (the
        springs alone); default the treatment this scene uses
        (:func:`cdem.stability.critical_dt3`)."""
        from cdem.stability import critical_dt3

        if damping is None:
            damping = self.bond_damping_used or "explicit"
        if damping not in ("explicit", "implicit", "none"):
            raise ValueError(f"damping: must be explicit, implicit or none (got {damping!r})")
        a = self._state()
        b = a.bodies
        return critical_dt3(b.pos, b.quat, b.invm, b.iinv, a.bonds.bb, a.bonds.bf,
                            a.bonds.b_state == L.ALIVE, self.bond_displacement, damping)

    # ------------------------------------------------------------------ compiling

    def _invalidate(self):
        self._sync_from_arrays()
        self._engine = None

    def _sync_from_arrays(self):
        if self._engine is None:
            return
        self._bondset = BondSet.of(self._engine.bonds)
        b = self._engine.bodies
        for k in range(b.pos.shape[0]):
            self._pos[k] = b.pos[k].copy()
            self._quat[k] = b.quat[k].copy()
            self._vel[k] = b.vel[k].copy()

    def _refresh_external_force(self):
        bodies = self._engine.bodies
        fext = bodies.fext
        fext[:, :] = np.array(self._force).reshape(-1, 6)
        free = ~np.array(self._driven)
        fext[free, 0:3] += np.outer(np.array(self._mass)[free], self.gravity)
        fext[~free] = 0.0

    def _volume(self, b):
        shape = self._shape[b]
        if self._kind[b] == KIND_SPHERE:
            return sphere_properties(shape)[0]
        return shape.volume

    def _compile(self):
        n = len(self._kind)
        if n == 0:
            raise ValueError("scene: add at least one body before stepping")
        kind = np.array(self._kind, dtype=np.int64)
        driven = np.array(self._driven)
        mass = np.array(self._mass)
        inertia = np.array(self._inertia).reshape(n, 3)
        invm = np.where(driven, 0.0, 1.0 / mass)
        iinv = np.where(driven[:, None], 0.0, 1.0 / inertia)
        inertia_free = np.where(driven[:, None], 0.0, inertia)
        counts = np.zeros((n, 3), np.int64)  # vertices, faces, edges
        radius = np.zeros(n)
        verts, fnormals, face_vcount, face_verts, edges, edge_faces = [], [], [], [], [], []
        nv = nf = 0
        for b in range(n):
            if kind[b] == KIND_POLYHEDRON:
                hull = self._shape[b]
                counts[b] = (len(hull.vertices), len(hull.faces), len(hull.edges))
                radius[b] = hull.radius
                verts.append(hull.vertices)
                fnormals.append(hull.normals)
                for face in hull.faces:
                    face_vcount.append(len(face))
                    face_verts.append(face + nv)
                edges.append(hull.edges + nv)
                edge_faces.append(hull.edge_faces + nf)
                nv += len(hull.vertices)
                nf += len(hull.faces)
            elif kind[b] == KIND_SPHERE:
                radius[b] = self._shape[b]
        starts = np.zeros((n, 3), np.int64)
        starts[1:] = np.cumsum(counts, axis=0)[:-1]
        verts = np.concatenate(verts) if verts else np.zeros((1, 3))
        fnormals = np.concatenate(fnormals) if fnormals else np.zeros((1, 3))
        face_vcount = np.array(face_vcount or [0], dtype=np.int64)
        face_vstart = np.concatenate(([0], np.cumsum(face_vcount)[:-1])).astype(np.int64)
        face_verts = (np.concatenate(face_verts).astype(np.int64) if face_verts
                      else np.zeros(1, np.int64))
        edges = np.concatenate(edges).astype(np.int64) if edges else np.zeros((1, 2), np.int64)
        edge_faces = (np.concatenate(edge_faces).astype(np.int64) if edge_faces
                      else np.zeros((1, 2), np.int64))
        grains = kind != KIND_PLANE
        is_large = (kind == KIND_PLANE) | (
            radius > LARGE_BODY_FACTOR * np.median(radius[grains]) if grains.any() else False)
        free = ~driven
        counted = np.flatnonzero(free & grains) if np.any(free & grains) else np.flatnonzero(
            grains)
        eq_diam = (2.0 * float(np.mean([(3.0 * self._volume(b) / (4.0 * math.pi)) ** (1 / 3)
                                        for b in counted])) if len(counted) else 1.0)
        self.alert_distance = (self._alert if self._alert is not None
                               else DEFAULT_ALERT_FACTOR * eq_diam)
        self.skin = self._skin if self._skin is not None else DEFAULT_SKIN_FACTOR * eq_diam
        bodies = Bodies3D(
            pos=np.array(self._pos).reshape(n, 3), quat=np.array(self._quat).reshape(n, 4),
            vel=np.array(self._vel).reshape(n, 6), invm=invm, iinv=iinv,
            inertia=inertia_free, iw=np.zeros((n, 6)), fext=np.zeros((n, 6)), radius=radius,
            kind=kind, vstart=starts[:, 0].copy(), vcount=counts[:, 0].copy(),
            fstart=starts[:, 1].copy(), fcount=counts[:, 1].copy(),
            estart=starts[:, 2].copy(), ecount=counts[:, 2].copy(),
            material=np.array(self._material_of, dtype=np.int64), is_large=is_large,
            is_fixed=driven.copy(), reaction=np.zeros((n, 6)))
        shapes = Shapes3D(verts=verts, face_vstart=face_vstart, face_vcount=face_vcount,
                          face_verts=face_verts, fnormals=fnormals, edges=edges,
                          edge_faces=edge_faces, wverts=np.zeros_like(verts),
                          wfnormals=np.zeros_like(fnormals))
        cap = PAIRS_PER_BODY * n + 16
        iparams = np.zeros(L.N_INT_PARAMS, np.int64)
        iparams[L.I_MAX_ITER] = self.max_iter
        istate = np.zeros(L.N_INT_STATE, np.int64)
        istate[L.S_NPAIRS] = -1  # forces a first build
        istate[L.S_RNG] = self.seed * 2654435761 + 12345
        istate[L.S_STEP] = self.n_steps   # breakage events carry the scene's step count
        fparams = np.zeros(L.N_FLOAT_PARAMS)
        fparams[L.P_DT] = self.dt
        fparams[L.P_THETA] = self.theta
        fparams[L.P_TOL] = self.tol
        fparams[L.P_ALERT] = self.alert_distance
        fparams[L.P_SKIN] = self.skin
        fparams[L.P_REC_RATE] = self.recovery_rate
        fparams[L.P_REC_SPEED] = self.recovery_speed
        fparams[L.P_RELAX] = 1.0
        mu, e = self._materials.tables()
        self._bonds_stepped = False
        iparams[L.I_IMPLICIT_DAMPING] = int(self._damping_used == "implicit")
        istate[L.S_DAMP_DIRTY] = 1
        iparams[L.I_BOND_MODE] = (L.MODE_OBJECTIVE if self.bond_displacement == "objective"
                                  else L.MODE_PAPER)
        self._engine = Engine3D(bodies=bodies, shapes=shapes, pairs=empty_pairs3(cap, n),
                                contacts=empty_contacts3(MAX_PATCH * cap),
                                bonds=self._bond_arrays(bodies), mu=mu, e=e,
                                fparams=fparams, iparams=iparams, istate=istate,
                                pos_m=np.zeros((n, 3)), quat_m=np.zeros((n, 4)))
        self._refresh_external_force()

    def grow_pairs(self, needed: int) -> None:
        """Reallocate the pair and row arrays for ``needed`` pairs (after
        STATUS_PAIR_OVERFLOW), the pair list and its warm start copied over."""
        a = self._state()
        n = len(self._kind)
        cap = int(needed * 1.5) + 16
        old = a.pairs
        new = empty_pairs3(cap, n)
        n_old = max(int(a.istate[L.S_NPAIRS]), 0)
        for field in new._fields:
            src, dst = getattr(old, field), getattr(new, field)
            if field in L.PER_PAIR3_FIELDS:
                dst[:n_old] = src[:n_old]
            else:
                dst[...] = src
        self._engine = a._replace(pairs=new, contacts=empty_contacts3(MAX_PATCH * cap))

    def _state(self) -> Engine3D:
        if self._engine is None:
            self._compile()
        return self._engine

    @property
    def engine(self) -> Engine3D:
        """The compiled state (:class:`cdem.engine.layout.Engine3D`), compiled on first
        access; its arrays are the scene's own until the scene replaces a group (bodies
        added, bonds added, the dashpots' treatment chosen at the first step after that):
        read it again after those."""
        return self._state()

    # ------------------------------------------------------------------ running

    def step(self, n_steps: int = 1, callback: Callable[[Scene3D], None] | None = None) -> None:
        """Advance ``n_steps`` steps in compiled chunks of ``steps_per_chunk``;
        ``callback(scene)`` after every chunk; statistics in ``step_stats``. Raises
        ``RuntimeError`` if the state becomes non-finite."""
        if int(n_steps) != n_steps or n_steps < 0:
            raise ValueError(f"n_steps: must be an integer >= 0 (got {n_steps!r})")
        self._state()
        if self.n_interactions and self._damping_used is None:
            self._choose_damping()
        stats = np.zeros((int(n_steps), len(STAT_NAMES)))
        threads = numba.get_num_threads()
        self._engine.iparams[L.I_THREADS] = threads
        run_chunk3 = run_chunk3_for(threads > 1)  # one thread compiles no parallel kernel
        done = 0
        while done < n_steps:
            chunk = min(self.steps_per_chunk, n_steps - done)
            got, status = run_chunk3(chunk, self._engine, stats[done:done + chunk],
                                     self._tracked, self._reaction_sum)
            done += got
            self.n_steps += got
            self._reaction_steps += got
            self.time = self.n_steps * self.dt
            if status == L.STATUS_PAIR_OVERFLOW:
                self.grow_pairs(int(self._engine.istate[L.S_NEEDED]))
                continue
            self._bonds_stepped = True
            self._check_finite()
            if callback is not None:
                callback(self)
        self._step_stats = stats

    def _check_finite(self):
        b = self._engine.bodies
        state = np.column_stack((b.pos, b.quat, b.vel))
        bad = ~(np.abs(state) < RUNAWAY).all(axis=1)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise RuntimeError(f"instability at step {self.n_steps} (time {self.time:g}): "
                               f"body {k} has a non-finite or runaway position or velocity")

    # ------------------------------------------------------------------ output

    @property
    def n_bodies(self) -> int:
        return len(self._kind)

    @property
    def positions(self) -> np.ndarray:
        """Centroids (n, 3) (a plane's point), a copy."""
        return self._state().bodies.pos.copy()

    @property
    def orientations(self) -> np.ndarray:
        """Unit quaternions (n, 4), (w, x, y, z), of the frames the bodies were given in."""
        quat = self._state().bodies.quat
        return np.array([quat_multiply(quat[b], quat_conjugate(self._frame[b]))
                         for b in range(len(self._kind))]).reshape(-1, 4)

    @property
    def principal_orientations(self) -> np.ndarray:
        """Unit quaternions (n, 4) of the bodies' principal frames (the engine's)."""
        return self._state().bodies.quat.copy()

    @property
    def velocities(self) -> np.ndarray:
        return self._state().bodies.vel[:, 0:3].copy()

    @property
    def omegas(self) -> np.ndarray:
        """World-frame angular velocities (n, 3)."""
        return self._state().bodies.vel[:, 3:6].copy()

    @property
    def masses(self) -> np.ndarray:
        return np.array(self._mass)

    def reaction(self, body) -> np.ndarray:
        """(fx, fy, fz, tx, ty, tz) on ``body`` from its contacts and bonds in the last step
        (the torque about its centroid, or a plane's point)."""
        b = self._check_body(body)
        return self._state().bodies.reaction[b].copy()

    def track_reactions(self, bodies) -> None:
        """Sum the reactions of ``bodies`` at every step from now on (mean_reaction)."""
        self._tracked = np.array([self._check_body(b) for b in bodies], np.int64)
        self._reaction_sum = np.zeros((len(self._tracked), 6))
        self._reaction_steps = 0

    def mean_reaction(self, body) -> np.ndarray:
        b = self._check_body(body)
        where = np.flatnonzero(self._tracked == b)
        if len(where) == 0:
            raise ValueError(f"body: {body!r} is not tracked (track_reactions)")
        if self._reaction_steps == 0:
            return self.reaction(b)
        return self._reaction_sum[where[0]] / self._reaction_steps

    def layout_problem(self, engine=None) -> str | None:
        """Why this scene's compiled state (say, unpickled from a checkpoint of another
        cdem), or the given ``engine`` state, does not fit this engine's layout, whose
        kernels index it without bounds checks; None if it fits (2D's
        ``Scene.layout_problem``)."""
        if not all(hasattr(self, k) for k in ("_engine", "_tracked", "_vel")):
            return "a scene of an earlier cdem"
        a = self._engine if engine is None else engine
        if a is None:
            return None   # built from the scene's own staging at the next step
        groups = {"engine": (a, L.ENGINE3_FIELDS), "bodies": (a.bodies, L.BODY3_FIELDS),
                  "shapes": (a.shapes, L.SHAPE3_FIELDS), "pairs": (a.pairs, L.PAIR3_FIELDS)}
        if a.bonds is not None:
            groups["bonds"] = (a.bonds, L.BOND3_FIELDS)
        for name, (group, fields) in groups.items():
            if tuple(getattr(group, "_fields", ())) != fields:
                return f"its {name} of another layout"
        expected = {"fparams": (L.N_FLOAT_PARAMS,), "iparams": (L.N_INT_PARAMS,),
                    "istate": (L.N_INT_STATE,), "contacts": L.N_CONTACT3_FIELDS}
        got = {k: getattr(a, k).shape for k in ("fparams", "iparams", "istate")}
        got["contacts"] = a.contacts.cf.shape[1]
        if a.bonds is not None:
            expected["bonds"] = (L.N_BOND3_FIELDS, L.N_BOND3_OUT)
            got["bonds"] = (a.bonds.bf.shape[1], a.bonds.bout.shape[1])
        if got != expected:
            return f"state arrays {got}; this version expects {expected}"
        return None

    def kinetic_energy(self) -> float:
        """Kinetic energy of the free bodies, ``m v^2 / 2 + w . I(q) w / 2``."""
        a = self._state().bodies
        total = 0.0
        for b in np.flatnonzero(a.invm > 0.0):
            rot = quat_to_matrix(a.quat[b])
            w_body = rot.T @ a.vel[b, 3:6]
            total += 0.5 * self._mass[b] * float(a.vel[b, 0:3] @ a.vel[b, 0:3])
            total += 0.5 * float(w_body @ (self._inertia[b] * w_body))
        return total

    @property
    def step_stats(self):
        """DataFrame of the last :meth:`step` call (columns ``layout.STAT_NAMES``)."""
        import pandas as pd

        return pd.DataFrame(self._step_stats, columns=list(STAT_NAMES))

    def contacts(self):
        """DataFrame of the active contact points (r_n > 0) of the last step: ``body_i,
        body_j, x, y, z, nx, ny, nz, gap, rn`` (normal force, compression positive),
        ``rt`` (the tangential force's magnitude), ``fx, fy, fz`` (the force on
        ``body_j``); forces are impulses / dt."""
        import pandas as pd

        a = self._state()
        nc = int(a.istate[L.S_NCONTACTS])
        rows = a.contacts.cf[:nc]
        keep = rows[:, RN3] > 0.0
        rows = rows[keep]
        bodies = a.contacts.cb[:nc][keep]
        order = np.lexsort((rows[:, PX3 + 2], rows[:, PX3 + 1], rows[:, PX3], bodies[:, 1],
                            bodies[:, 0]))
        rows, bodies = rows[order], bodies[order]
        rn, r1, r2 = rows[:, RN3] / self.dt, rows[:, R13] / self.dt, rows[:, R23] / self.dt
        force = (rn[:, None] * rows[:, N3:N3 + 3] + r1[:, None] * rows[:, T13:T13 + 3]
                 + r2[:, None] * rows[:, T23:T23 + 3])
        return pd.DataFrame({
            "body_i": bodies[:, 0], "body_j": bodies[:, 1], "x": rows[:, PX3],
            "y": rows[:, PX3 + 1], "z": rows[:, PX3 + 2], "nx": rows[:, N3],
            "ny": rows[:, N3 + 1], "nz": rows[:, N3 + 2], "gap": rows[:, GAP3], "rn": rn,
            "rt": np.hypot(r1, r2), "fx": force[:, 0], "fy": force[:, 1], "fz": force[:, 2],
        })
