"""The Python scripting API: build a 2D scene of rigid bodies and step it.

Units are the caller's (cdem's own experiments use the dimensionless units of
docs/model.md section 1). Lengths, masses and times must be consistent; densities are
areal (mass per unit area, unit thickness).

Example::

    from cdem import Scene
    scene = Scene(dt=1e-3, gravity=(0.0, -9.81))
    scene.set_friction("grain", "wall", 0.5)
    floor = scene.add_polygon(box(10, 1), position=(0, -0.5), material="wall", driven=True)
    grain = scene.add_disc(0.5, position=(0, 2), material="grain")
    scene.step(1000)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numba
import numpy as np

from cdem.args import finite_scalar, finite_vector, nonnegative, positive
from cdem.engine import layout as L
from cdem.engine.arrays import bond_arrays, empty_contacts, empty_pairs
from cdem.engine.laws.cohesion import (
    CohesionParams,
    bond_rows,
    interaction_state,
    interaction_state_units,
)
from cdem.engine.laws.contact import CONTACT_PARAMETERS, RECOVERY_PARAMETERS, ContactParams
from cdem.engine.layout import (
    ALIVE,
    BROKEN_TENSION,
    GAP,
    KIND_DISC,
    KIND_POLYGON,
    MODE_OBJECTIVE,
    MODE_PAPER,
    N_BOND_FIELDS,
    N_BOND_OUT,
    NX,
    NY,
    PER_PAIR_FIELDS,
    PX,
    PY,
    RN,
    RT,
    STAT_NAMES,
    Bodies,
    Engine,
    Shapes,
)
from cdem.engine.step import RUNAWAY, run_chunk
from cdem.geometry import edge_normals, polygon_properties

# Default alert distance and Verlet skin, in mean equivalent diameters of the free bodies.
DEFAULT_ALERT_FACTOR = 0.05
DEFAULT_SKIN_FACTOR = 0.1
# Bodies whose bounding radius exceeds this multiple of the median are kept out of the grid.
LARGE_BODY_FACTOR = 4.0
# Initial pair capacity per body; grown on overflow.
PAIRS_PER_BODY = 4
BOND_MODES = ("objective", "paper")
DAMPING_TREATMENTS = ("auto", "explicit", "implicit")


class Scene:
    """A 2D scene of rigid convex polygons and discs under Moreau-Jean NSCD.

    Parameters: ``dt`` time step; ``gravity`` acceleration vector; ``theta``
    in [0.5, 1]; ``tol`` and ``max_iter`` of the Gauss-Seidel solver;
    ``alert_distance`` (default 0.05 mean equivalent diameter of the free
    bodies) and ``skin`` (Verlet skin, default 0.1 diameter); ``recovery_speed``
    and ``recovery_rate`` (overlap correction: an overlapping contact is given
    the separation speed ``min(rate * overlap / (theta dt), recovery_speed)``;
    0 = pure Moreau-Jean, overlaps never grow but stay); ``seed`` of the
    Gauss-Seidel order; ``steps_per_chunk`` steps run in compiled code between
    Python callbacks. ``narrow_skip`` (default on) lets the narrow phase skip
    a pair until the bodies have moved far enough to close the separation it
    last found (bit-identical results; off only to check that). ``sleeping_pairs``
    (default on): grain pairs whose skip bound keeps them beyond the row limit for a
    while are not visited until the grains' motion could bring them there
    (``cdem.engine.detect.pairs``; bit-identical results, off only to check that).
    ``watch_distance`` (default None: off) below the alert distance: contact
    points farther apart than it get no rows unless the solved velocities show
    they could close within the step (checked every step, then solved with
    them): the same contact problem, with far fewer rows in a slow scene.
    ``relaxation`` in (0, 2) scales each Gauss-Seidel local update (1: plain
    Gauss-Seidel; below 1 under-, above 1 over-relaxation, projected back on
    the friction cone): the same solution, reached in a different number of
    sweeps.
    """

    def __init__(self, dt=1e-3, gravity=(0.0, 0.0), theta=0.5, tol=1e-6, max_iter=10_000, *,
                 alert_distance=None, skin=None, recovery_speed=0.0, recovery_rate=0.2,
                 seed=0, steps_per_chunk=1000, bond_displacement="objective",
                 bond_damping="auto", narrow_skip=True, watch_distance=None, relaxation=1.0,
                 sleeping_pairs=True):
        self.dt = positive("dt", dt)
        self.gravity = finite_vector("gravity", gravity, 2)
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
        self.recovery_speed = RECOVERY_PARAMETERS["recovery_speed"].check("recovery_speed",
                                                                          recovery_speed)
        self.recovery_rate = RECOVERY_PARAMETERS["recovery_rate"].check("recovery_rate",
                                                                        recovery_rate)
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
        self.narrow_skip = bool(narrow_skip)
        self.sleeping_pairs = bool(sleeping_pairs)
        self.watch_distance = (None if watch_distance is None
                               else nonnegative("watch_distance", watch_distance))
        relaxation = finite_scalar("relaxation", relaxation)
        if not 0.0 < relaxation < 2.0:
            raise ValueError(f"relaxation: must be in (0, 2) (got {relaxation!r})")
        self.relaxation = relaxation
        self.bond_damping_used = None  # "explicit" or "implicit" once compiled with bonds
        self._bonds_evaluated = False  # the cohesion pass's input (bpk) holds a step
        self.time = 0.0
        self.n_steps = 0
        self._materials: dict[str, int] = {}
        self._friction: dict[tuple[int, int], float] = {}
        self._restitution: dict[tuple[int, int], float] = {}
        # Per-body records: static data and the initial state, until compiled.
        self._kind: list[int] = []
        self._shape: list[np.ndarray | float] = []
        self._mass: list[float] = []
        self._inertia: list[float] = []
        self._material_of: list[int] = []
        self._driven: list[np.ndarray] = []
        self._force: list[np.ndarray] = []
        self._pos: list[np.ndarray] = []
        self._ang: list[float] = []
        self._vel: list[np.ndarray] = []
        self._bond_ij = np.zeros((0, 2), np.int64)   # cohesive interactions, until compiled
        self._bond_rows = np.zeros((0, N_BOND_FIELDS))
        self._bond_out = np.zeros((0, N_BOND_OUT))  # last state: Delta, F, normal
        self._bonds_dirty = False
        self._bond_state = np.zeros(0, np.int64)
        self._bond_events = np.zeros((0, 3))
        self._engine = None  # compiled state (layout.Engine), None when stale
        self._step_stats = np.zeros((0, len(STAT_NAMES)))
        # Bodies whose reactions are summed at every step (track_reactions).
        self._tracked = np.zeros(0, np.int64)
        self._reaction_sum = np.zeros((0, 3))
        self._reaction_steps = 0

    # ------------------------------------------------------------------ set-up

    def _material_id(self, name, create=True):
        if not isinstance(name, str) or not name:
            raise ValueError(f"material: expected a non-empty name (got {name!r})")
        if name not in self._materials:
            if not create:
                raise ValueError(f"material: unknown material {name!r} "
                                 f"(known: {sorted(self._materials)})")
            self._materials[name] = len(self._materials)
            self._invalidate()
        return self._materials[name]

    def set_contact(self, material_a: str, material_b: str, contact: ContactParams) -> None:
        """The contact law between two materials (symmetric): friction and restitution."""
        if not isinstance(contact, ContactParams):
            raise ValueError(f"contact: expected a ContactParams (got {contact!r})")
        a, b = self._material_id(material_a), self._material_id(material_b)
        self._friction[(min(a, b), max(a, b))] = contact.mu
        self._restitution[(min(a, b), max(a, b))] = contact.e
        self._refresh_tables()

    def set_friction(self, material_a: str, material_b: str, mu: float) -> None:
        """Coulomb coefficient between two materials (symmetric; default 0)."""
        mu = CONTACT_PARAMETERS["mu"].check("mu", mu)
        a, b = self._material_id(material_a), self._material_id(material_b)
        self._friction[(min(a, b), max(a, b))] = mu
        self._refresh_tables()

    def set_restitution(self, material_a: str, material_b: str, e: float) -> None:
        """Normal restitution (Newton) between two materials, in [0, 1] (default 0)."""
        e = CONTACT_PARAMETERS["e"].check("e", e)
        a, b = self._material_id(material_a), self._material_id(material_b)
        self._restitution[(min(a, b), max(a, b))] = e
        self._refresh_tables()

    def friction(self, material_a: str, material_b: str) -> float:
        """Coulomb coefficient between two known materials."""
        a = self._material_id(material_a, create=False)
        b = self._material_id(material_b, create=False)
        return self._friction.get((min(a, b), max(a, b)), 0.0)

    def restitution(self, material_a: str, material_b: str) -> float:
        """Normal restitution between two known materials."""
        a = self._material_id(material_a, create=False)
        b = self._material_id(material_b, create=False)
        return self._restitution.get((min(a, b), max(a, b)), 0.0)

    def _add_body(self, kind, shape, area, polar, position, angle, velocity, omega, density,
                  material, driven):
        density = positive("density", density)
        pos = finite_vector("position", position, 2)
        ang = finite_scalar("angle", angle)
        vel = finite_vector("velocity", velocity, 2)
        om = finite_scalar("omega", omega)
        if isinstance(driven, (bool, np.bool_)):
            flags = np.array([bool(driven)] * 3)
        else:
            flags = np.asarray(driven, dtype=bool).reshape(-1)
            if flags.shape != (3,):
                raise ValueError(f"driven: expected a bool or 3 bools (got {driven!r})")
        mat = self._material_id(material)
        self._sync_from_arrays()
        self._kind.append(kind)
        self._shape.append(shape)
        self._mass.append(density * area)
        self._inertia.append(density * polar)
        self._material_of.append(mat)
        self._driven.append(flags)
        self._force.append(np.zeros(3))
        self._pos.append(pos)
        self._ang.append(ang)
        self._vel.append(np.array([vel[0], vel[1], om]))
        self._invalidate()
        return len(self._kind) - 1

    def add_polygon(self, vertices, position=(0.0, 0.0), angle=0.0, velocity=(0.0, 0.0),
                    omega=0.0, density=1.0, material="default", driven=False) -> int:
        """Add a convex polygon; returns its body index.

        ``vertices`` (k, 2) are counter-clockwise in the body frame; ``position``
        is where the body-frame origin goes. The body is stored about its
        centroid, so a polygon whose vertices are not centred keeps its place
        in the world (``positions`` then reports the centroid). ``driven``
        (bool, or 3 bools for x, y, rotation) prescribes the motion.
        """
        local, area, centroid, polar = polygon_properties(vertices)
        pos = finite_vector("position", position, 2)
        ang = finite_scalar("angle", angle)
        c, s = math.cos(ang), math.sin(ang)
        shifted = pos + np.array([c * centroid[0] - s * centroid[1],
                                  s * centroid[0] + c * centroid[1]])
        return self._add_body(KIND_POLYGON, local, area, polar, shifted, ang, velocity, omega,
                              density, material, driven)

    def add_disc(self, radius, position=(0.0, 0.0), angle=0.0, velocity=(0.0, 0.0), omega=0.0,
                 density=1.0, material="default", driven=False) -> int:
        """Add a disc of the given radius; returns its body index."""
        r = positive("radius", radius)
        area = math.pi * r * r
        return self._add_body(KIND_DISC, r, area, 0.5 * area * r * r, position, angle, velocity,
                              omega, density, material, driven)

    def shape(self, body):
        """Body ``body``'s shape: its vertices ``(k, 2)`` in the body frame (about the
        centroid), or a disc's radius."""
        b = self._check_body(body)
        shape = self._shape[b]
        return shape if isinstance(shape, float) else shape.copy()

    def _check_body(self, body):
        if not isinstance(body, (int, np.integer)) or not 0 <= body < len(self._kind):
            raise ValueError(f"body: no body with index {body!r} (scene has {len(self._kind)})")
        return int(body)

    def set_velocity(self, body, velocity, omega=0.0) -> None:
        """Set a body's velocity (the prescribed motion of a driven body)."""
        b = self._check_body(body)
        v = finite_vector("velocity", velocity, 2)
        om = finite_scalar("omega", omega)
        if self._engine is not None:
            self._engine.bodies.vel[b] = (v[0], v[1], om)
        self._vel[b] = np.array([v[0], v[1], om])

    def set_velocities(self, velocities, omegas=None) -> None:
        """Set every body's velocity at once: ``velocities (n, 2)``, ``omegas (n,)``
        (default 0). Driven bodies take it as their prescribed motion."""
        n = len(self._kind)
        v = np.asarray(velocities, dtype=float)
        om = np.zeros(n) if omegas is None else np.asarray(omegas, dtype=float)
        if v.shape != (n, 2) or om.shape != (n,):
            raise ValueError(f"velocities: expected shapes ({n}, 2) and ({n},) "
                             f"(got {v.shape} and {om.shape})")
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(om))):
            raise ValueError("velocities: must be finite (got NaN or infinity)")
        full = np.column_stack((v, om))
        if self._engine is not None:
            self._engine.bodies.vel[:] = full
        self._vel = [row.copy() for row in full]

    def freeze(self, bodies) -> None:
        """Stop ``bodies`` for good: zero velocity and prescribed (driven) from now on.

        For debris far from everything (a fragment that flew off a broken sample): it
        can no longer interact, and a frozen body no longer forces Verlet rebuilds.
        The compiled state is changed in place (no recompilation)."""
        for body in np.atleast_1d(bodies):
            b = self._check_body(int(body))
            self._driven[b] = np.array([True, True, True])
            self._vel[b] = np.zeros(3)
            if self._engine is None:
                continue
            bodies_state = self._engine.bodies
            bodies_state.vel[b] = 0.0
            bodies_state.invm[b] = 0.0
            bodies_state.fext[b] = 0.0
            bodies_state.is_fixed[b] = True  # no pair with another fixed body
            self._engine.bonds.invm_eff[b] = 0.0  # the step's effective inverse mass

    def set_recovery(self, speed: float, rate: float | None = None) -> None:
        """Change the overlap recovery (``recovery_speed``, ``recovery_rate``) from the
        next step on; ``speed = 0`` is pure Moreau-Jean."""
        self.recovery_speed = RECOVERY_PARAMETERS["recovery_speed"].check("recovery_speed",
                                                                          speed)
        if rate is not None:
            self.recovery_rate = RECOVERY_PARAMETERS["recovery_rate"].check("recovery_rate",
                                                                            rate)
        if self._engine is not None:
            self._engine.fparams[L.P_REC_SPEED] = self.recovery_speed
            self._engine.fparams[L.P_REC_RATE] = self.recovery_rate

    def set_watch_distance(self, distance: float | None) -> None:
        """Change the watch distance (see the class) from the next step on; None: off."""
        self.watch_distance = (None if distance is None
                               else nonnegative("watch_distance", distance))
        if self._engine is not None:
            self._engine.fparams[L.P_WATCH] = self.watch_distance or 0.0

    def set_gravity(self, gravity) -> None:
        """Change the gravity vector (acceleration) from the next step on."""
        self.gravity = finite_vector("gravity", gravity, 2)
        if self._engine is not None:
            self._refresh_external_force()

    def apply_force(self, body, force, torque=0.0) -> None:
        """Constant external force and torque on a body until changed."""
        b = self._check_body(body)
        f = finite_vector("force", force, 2)
        t = finite_scalar("torque", torque)
        self._force[b] = np.array([f[0], f[1], t])
        if self._engine is not None:
            self._refresh_external_force()

    # -------------------------------------------------------------- compiling

    def _invalidate(self):
        self._sync_from_arrays()
        self._engine = None

    def _sync_from_arrays(self):
        """Copy the dynamic state back into the per-body lists before editing."""
        if self._engine is None:
            return
        pos, ang, vel = self._engine.bodies.pos, self._engine.bodies.ang, self._engine.bodies.vel
        for b in range(pos.shape[0]):
            self._pos[b] = pos[b].copy()
            self._ang[b] = float(ang[b])
            self._vel[b] = vel[b].copy()
        self._sync_bonds()

    def _sync_bonds(self):
        if self._engine is None or self._engine.bonds is None or self._bonds_dirty:
            return  # the lists hold the truth (not compiled, or bonds added since)
        bonds = self._engine.bonds
        if self._bonds_evaluated:
            # The kernel keeps the last evaluation's input (bpk), not the interactions'
            # state: recompute it, the same numbers as in that step.
            mode = int(self._engine.iparams[L.I_BOND_MODE])
            if mode == MODE_OBJECTIVE:
                interaction_state_units(bonds.bpk, bonds.bb, bonds.unit_rows, bonds.units,
                                        bonds.b_state, bonds.bout, 1.0)
            else:
                interaction_state(bonds.bpk, bonds.bb, bonds.bf, bonds.b_state, bonds.bout,
                                  mode, 1.0)
        self._bond_ij, self._bond_rows = bonds.bb.copy(), bonds.bf.copy()
        self._bond_state, self._bond_events = bonds.b_state.copy(), bonds.b_event.copy()
        self._bond_out = bonds.bout.copy()

    def _tables(self):
        nm = max(len(self._materials), 1)
        mu = np.zeros((nm, nm))
        e = np.zeros((nm, nm))
        for (a, b), val in self._friction.items():
            mu[a, b] = mu[b, a] = val
        for (a, b), val in self._restitution.items():
            e[a, b] = e[b, a] = val
        return mu, e

    def _refresh_tables(self):
        if self._engine is not None:
            mu, e = self._tables()
            self._engine = self._engine._replace(mu=mu, e=e)

    def _refresh_external_force(self):
        bodies = self._engine.bodies
        invm, fext = bodies.invm, bodies.fext
        fext[:, :] = np.array(self._force).reshape(-1, 3)
        fext[:, 0:2] += np.outer(self._mass, self.gravity)
        fext[invm == 0.0] = 0.0

    def _compile(self):
        n = len(self._kind)
        if n == 0:
            raise ValueError("scene: add at least one body before stepping")
        kind = np.array(self._kind, dtype=np.int64)
        mass = np.array(self._mass)
        inertia = np.array(self._inertia)
        driven = np.array(self._driven).reshape(n, 3)
        invm = np.column_stack((1.0 / mass, 1.0 / mass, 1.0 / inertia))
        invm[driven] = 0.0
        vcount = np.zeros(n, np.int64)
        radius = np.zeros(n)
        verts = []
        for b in range(n):
            if kind[b] == KIND_POLYGON:
                v = self._shape[b]
                vcount[b] = len(v)
                radius[b] = np.hypot(v[:, 0], v[:, 1]).max()
                verts.append(v)
            else:
                radius[b] = self._shape[b]
        vstart = np.concatenate(([0], np.cumsum(vcount)[:-1])).astype(np.int64)
        verts = np.concatenate(verts) if verts else np.zeros((1, 2))
        normals = np.concatenate([edge_normals(self._shape[b]) for b in range(n)
                                  if kind[b] == KIND_POLYGON]) if vcount.sum() else np.zeros((1, 2))
        is_fixed = ~np.any(invm > 0, axis=1)
        is_large = radius > LARGE_BODY_FACTOR * np.median(radius)
        free = ~is_fixed
        counted = np.flatnonzero(free) if np.any(free) else np.arange(n)
        eq_diam = 2.0 * float(np.mean([math.sqrt(self._area(b) / math.pi) for b in counted]))
        self.alert_distance = (self._alert if self._alert is not None
                               else DEFAULT_ALERT_FACTOR * eq_diam)
        skin = self._skin if self._skin is not None else DEFAULT_SKIN_FACTOR * eq_diam
        self.skin = skin
        bodies = Bodies(pos=np.array(self._pos).reshape(n, 2),
                        ang=np.array(self._ang, dtype=float),
                        vel=np.array(self._vel).reshape(n, 3), invm=invm,
                        fext=np.zeros((n, 3)), radius=radius, kind=kind, vstart=vstart,
                        vcount=vcount, material=np.array(self._material_of, dtype=np.int64),
                        is_large=is_large, is_fixed=is_fixed, reaction=np.zeros((n, 3)))
        shapes = Shapes(verts=verts, normals=normals, wverts=np.zeros_like(verts),
                        wnormals=np.zeros_like(normals), wstamp=np.full(n, -1, np.int64))
        cap = PAIRS_PER_BODY * n + 16
        iparams = np.zeros(L.N_INT_PARAMS, np.int64)
        iparams[L.I_MAX_ITER] = self.max_iter
        iparams[L.I_NARROW_SKIP] = int(self.narrow_skip)
        iparams[L.I_SLEEP] = int(self.sleeping_pairs)
        iparams[L.I_LAZY_WORLD] = 1
        iparams[L.I_BOND_MODE] = (MODE_OBJECTIVE if self.bond_displacement == "objective"
                                       else MODE_PAPER)
        istate = np.zeros(L.N_INT_STATE, np.int64)
        istate[L.S_NPAIRS] = -1  # forces a first build
        istate[L.S_RNG] = self.seed * 2654435761 + 12345
        fparams = np.zeros(L.N_FLOAT_PARAMS)
        fparams[L.P_DT] = self.dt
        fparams[L.P_THETA] = self.theta
        fparams[L.P_TOL] = self.tol
        fparams[L.P_ALERT] = self.alert_distance
        fparams[L.P_SKIN] = skin
        fparams[L.P_REC_RATE] = self.recovery_rate
        fparams[L.P_REC_SPEED] = self.recovery_speed
        fparams[L.P_WATCH] = self.watch_distance or 0.0
        fparams[L.P_RELAX] = self.relaxation
        mu, e = self._tables()
        self._engine = Engine(
            bodies=bodies, shapes=shapes, pairs=empty_pairs(cap, n),
            contacts=empty_contacts(2 * cap), bonds=None, mu=mu, e=e, fparams=fparams,
            iparams=iparams, istate=istate, pos_m=np.zeros((n, 2)), ang_m=np.zeros(n))
        self._refresh_external_force()
        self._compile_bonds()

    def _compile_bonds(self):
        """(Re)build the cohesion tuple; choose the damping treatment for ``auto``
        (explicit when ``dt`` is within its predicted limit); warn when ``dt``
        exceeds the predicted limit of the treatment used."""
        a = self._engine
        invm = a.bodies.invm
        implicit = False
        self._bonds_dirty = False
        if len(self._bond_ij):
            limit = None
            if self.bond_damping == "auto":
                limit = self._critical_dt_arrays("explicit")
                implicit = self.dt > limit
            else:
                implicit = self.bond_damping == "implicit"
            self.bond_damping_used = "implicit" if implicit else "explicit"
            if implicit or limit is None:
                limit = self._critical_dt_arrays(self.bond_damping_used)
            if self.dt > limit:
                warnings.warn(f"dt = {self.dt:g} exceeds the predicted critical step "
                              f"{limit:.3g} of the cohesive forces with {self.bond_damping_used}"
                              " damping: the run is expected to blow up", RuntimeWarning,
                              stacklevel=3)
        bonds = bond_arrays(self._bond_ij, self._bond_rows, len(self._kind), invm, implicit,
                            self._bond_state, self._bond_events, self._bond_out)
        self._engine = a._replace(bonds=bonds)
        a.iparams[L.I_IMPLICIT_DAMPING] = int(implicit)
        a.istate[L.S_DAMP_DIRTY] = int(implicit)
        self._bonds_evaluated = False  # bpk holds no evaluation yet

    def _critical_dt_arrays(self, damping):
        from cdem.stability import critical_dt

        bodies = self._engine.bodies
        free = bodies.invm > 0
        return critical_dt(bodies.pos, bodies.ang, np.array(self._mass), np.array(self._inertia),
                           free, self._bond_ij, self._bond_rows,
                           self._bond_state == ALIVE, self.bond_displacement, damping)

    def _area(self, b):
        if self._kind[b] == KIND_DISC:
            return math.pi * self._shape[b] ** 2
        return polygon_properties(self._shape[b])[1]

    def grow_pairs(self, needed: int) -> None:
        """Reallocate the pair and contact arrays for ``needed`` pairs (what a chunk
        that stopped on STATUS_PAIR_OVERFLOW asks for in ``istate[S_NEEDED]``).

        The current pair list and its warm-start memory are copied over; the step
        whose rebuild overflowed is then redone by the caller. The contact rows are
        rebuilt every step, so they start empty.
        """
        a = self._state()
        n = len(self._kind)
        cap = int(needed * 1.5) + 16
        old = a.pairs
        new = empty_pairs(cap, n)
        n_old = max(int(a.istate[L.S_NPAIRS]), 0)
        for field in new._fields:
            src, dst = getattr(old, field), getattr(new, field)
            if field in PER_PAIR_FIELDS:
                dst[:n_old] = src[:n_old]
            else:
                dst[...] = src  # ref_pos, ref_ang, odometer, prev_m are per body
        self._engine = a._replace(pairs=new, contacts=empty_contacts(2 * cap))

    # ---------------------------------------------------------------- running

    def step(self, n_steps: int = 1, callback: Callable[[Scene], None] | None = None) -> None:
        """Advance ``n_steps`` time steps, in compiled chunks of ``steps_per_chunk``.

        ``callback(scene)`` runs after every chunk. Per-step solver statistics
        of this call are left in ``step_stats`` (columns :data:`STAT_NAMES`).
        Raises ``RuntimeError`` if the state becomes non-finite.
        """
        if int(n_steps) != n_steps or n_steps < 0:
            raise ValueError(f"n_steps: must be an integer >= 0 (got {n_steps!r})")
        if self._engine is None:
            self._compile()
        elif self._bonds_dirty:
            self._compile_bonds()
        stats = np.zeros((int(n_steps), len(STAT_NAMES)))
        self._engine.iparams[L.I_THREADS] = numba.get_num_threads()
        done = 0
        while done < n_steps:
            chunk = min(self.steps_per_chunk, n_steps - done)
            got, status = run_chunk(chunk, self._engine, stats[done:done + chunk],
                                    self._tracked, self._reaction_sum)
            done += got
            self.n_steps += got
            self._reaction_steps += got
            if got:
                self._bonds_evaluated = True
            self.time = self.n_steps * self.dt
            if status == L.STATUS_PAIR_OVERFLOW:
                self.grow_pairs(int(self._engine.istate[L.S_NEEDED]))
                continue
            self._check_finite()  # raises on STATUS_NONFINITE
            if callback is not None:
                callback(self)
        self._step_stats = stats

    def _check_finite(self):
        b = self._engine.bodies
        state = np.column_stack((b.pos, b.ang, b.vel))
        bad = ~(np.abs(state) < RUNAWAY).all(axis=1)
        if bad.any():
            b = int(np.flatnonzero(bad)[0])
            raise RuntimeError(f"instability at step {self.n_steps} (time {self.time:g}): "
                               f"body {b} has a non-finite or runaway position or velocity")

    # ----------------------------------------------------------------- output

    def layout_problem(self, engine: Engine | None = None) -> str | None:
        """Why this scene's compiled state (say, unpickled from a checkpoint of another
        cdem), or the given ``engine`` state, does not fit this engine's layout; None
        if it fits."""
        if not hasattr(self, "_engine") or not hasattr(self, "_tracked"):
            return "a scene of an earlier cdem"
        a = self._engine if engine is None else engine
        if a is None:
            return None  # rebuilt from the scene's own description at the next step
        if (type(a) is not Engine or len(a.pairs) != len(L.PAIR_FIELDS)
                or a.bonds is not None and len(a.bonds) != len(L.BOND_FIELDS)):
            return "state groups of another layout"
        expected = {"fparams": (L.N_FLOAT_PARAMS,), "iparams": (L.N_INT_PARAMS,),
                    "istate": (L.N_INT_STATE,)}
        got = {k: getattr(a, k).shape for k in expected}
        skip = a.pairs.pair_skip.shape[1:]
        if got != expected or skip != (L.N_SKIP_FIELDS,):
            return (f"state arrays {got}, pair cache {skip}; this version expects {expected}, "
                    f"({L.N_SKIP_FIELDS},)")
        return None

    def _state(self) -> Engine:
        if self._engine is None:
            self._compile()
        return self._engine

    @property
    def engine(self) -> Engine:
        """The compiled state (:class:`cdem.engine.layout.Engine`), compiled on first
        access: for scripts and tests that call the kernels themselves. Its arrays are
        the scene's own (writes change the scene); adding bodies or bonds, or changing
        materials, replaces it."""
        if self._bonds_dirty and self._engine is not None:
            self._compile_bonds()
        return self._state()

    @property
    def step_stats(self):
        """DataFrame of the last :meth:`step` call, one row per step: Gauss-Seidel
        sweeps, relative impulse change, Coulomb residual, contact rows, active contacts,
        candidate pairs, list rebuilt (0/1), interactions broken."""
        import pandas as pd

        return pd.DataFrame(self._step_stats, columns=list(STAT_NAMES))

    @property
    def last_step_stats(self) -> np.ndarray:
        """The last step's statistics (the columns of :attr:`step_stats`), zeros before
        any step."""
        if len(self._step_stats):
            return self._step_stats[-1].copy()
        return np.zeros(len(STAT_NAMES))

    @property
    def n_bodies(self) -> int:
        return len(self._kind)

    @property
    def positions(self) -> np.ndarray:
        """Centroids (n, 2), a copy."""
        return self._state().bodies.pos.copy()

    @property
    def angles(self) -> np.ndarray:
        return self._state().bodies.ang.copy()

    @property
    def velocities(self) -> np.ndarray:
        """Centroid velocities (n, 2), a copy."""
        return self._state().bodies.vel[:, 0:2].copy()

    @property
    def omegas(self) -> np.ndarray:
        return self._state().bodies.vel[:, 2].copy()

    @property
    def masses(self) -> np.ndarray:
        return np.array(self._mass)

    @property
    def inertias(self) -> np.ndarray:
        return np.array(self._inertia)

    def reaction(self, body) -> np.ndarray:
        """(fx, fy, torque) exerted on ``body`` by contacts in the last step."""
        b = self._check_body(body)
        return self._state().bodies.reaction[b].copy()

    def track_reactions(self, bodies) -> None:
        """Sum the reactions of ``bodies`` at every step from now on (for
        :meth:`mean_reaction`); replaces the tracked set and clears the sums."""
        self._tracked = np.array([self._check_body(b) for b in bodies], np.int64)
        self._reaction_sum = np.zeros((len(self._tracked), 3))
        self._reaction_steps = 0

    def mean_reaction(self, body) -> np.ndarray:
        """(fx, fy, torque) on a tracked ``body``, averaged over the steps since
        :meth:`track_reactions` or :meth:`reset_mean_reactions`: the impulse over
        those steps divided by their duration. With no step yet, the last step's
        :meth:`reaction`."""
        b = self._check_body(body)
        where = np.flatnonzero(self._tracked == b)
        if len(where) == 0:
            raise ValueError(f"body: {body!r} is not tracked (track_reactions)")
        if self._reaction_steps == 0:
            return self.reaction(b)
        return self._reaction_sum[where[0]] / self._reaction_steps

    def reset_mean_reactions(self) -> None:
        """Start the tracked bodies' sums again from the next step."""
        self._reaction_sum[:] = 0.0
        self._reaction_steps = 0

    def kinetic_energy(self) -> float:
        """Kinetic energy of the free degrees of freedom."""
        a = self._state()
        invm, vel = a.bodies.invm, a.bodies.vel
        m = np.column_stack((self._mass, self._mass, self._inertia))
        return float(0.5 * np.sum(np.where(invm > 0, m * vel * vel, 0.0)))

    def critical_dt(self, damping: str | None = None) -> float:
        """Predicted largest stable step of the cohesive forces (``math.inf`` without bonds).

        ``damping``: ``"explicit"``, ``"implicit"`` or ``"none"``; default the
        treatment this scene uses (see :mod:`cdem.stability` for the model).
        Contacts (non-smooth, implicit) impose no limit.
        """
        self._state()
        if damping is None:
            damping = self.bond_damping_used or "explicit"
        if damping not in ("explicit", "implicit", "none"):
            raise ValueError(f"damping: must be explicit, implicit or none (got {damping!r})")
        self._sync_bonds()
        return self._critical_dt_arrays(damping)

    # ------------------------------------------------------------------ bonds

    def equivalent_radius(self, body) -> float:
        """Radius of the disc of the same area, ``sqrt(A / pi)``."""
        b = self._check_body(body)
        return math.sqrt(self._area(b) / math.pi)

    def bond(self, body_i, body_j, cohesion: CohesionParams | None = None, *, section=None,
             replace=False) -> np.ndarray:
        """Bond two bodies with ``cohesion.n_pts`` cohesive interactions (docs/model.md
        section 5) of the constants ``cohesion`` (default ``CohesionParams()``).

        Cohesion points at ``+-R t0`` from both centres, ``R = R_over_r min(r_i,
        r_j)`` (``r`` the equivalent radius), ``t0`` the centre line turned by
        +90 degrees; ``section`` is ``S`` per interaction (``None``: ``2 R /
        n_pts``); the stiffnesses, dashpots and breakage thresholds are
        :func:`cdem.engine.laws.cohesion.interaction_constants`. The bond is taken
        in the current configuration. Returns the new interactions' indices.

        A pair bonded already raises ``ValueError``; ``replace=True`` removes its
        interactions (intact or broken) first, which renumbers the later ones.
        """
        i, j = self._check_body(body_i), self._check_body(body_j)
        if i == j:
            raise ValueError(f"body_j: a body cannot be bonded to itself (got {i} and {j})")
        if section is not None:
            section = finite_scalar("section", section)
            if section <= 0.0:
                raise ValueError(f"section: must be > 0 (got {section!r})")
        return self.bond_pairs([[i, j]], cohesion,
                               section=None if section is None else [section],
                               replace=replace)

    def bond_pairs(self, pairs, cohesion: CohesionParams | None = None, *, section=None,
                   replace=False) -> np.ndarray:
        """Bond many pairs at once: :meth:`bond` for each row of ``pairs (p, 2)``.

        ``section`` is ``None`` (``2 R / n_pts``) or ``(p,)`` values of ``S`` per
        interaction. Returns the new interactions' indices (``n_pts`` per pair,
        pair-major). A pair listed twice, or bonded already, raises ``ValueError``
        unless ``replace=True`` (see :meth:`bond`).
        """
        cohesion = CohesionParams() if cohesion is None else cohesion
        if not isinstance(cohesion, CohesionParams):
            raise ValueError(f"cohesion: expected a CohesionParams (got {cohesion!r})")
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        n = len(self._kind)
        if len(pairs) and (pairs.min() < 0 or pairs.max() >= n):
            raise ValueError(f"pairs: body indices must be in [0, {n}) "
                             f"(got {pairs.min()} to {pairs.max()})")
        if np.any(pairs[:, 0] == pairs[:, 1]):
            raise ValueError("pairs: a body cannot be bonded to itself")
        if section is not None:
            section = np.asarray(section, dtype=float).reshape(-1)
            if section.shape != (len(pairs),) or not np.all(section > 0):
                raise ValueError(f"section: expected {len(pairs)} values > 0 "
                                 f"(got shape {section.shape})")
        self._state()
        self._sync_bonds()
        pos, ang = self._engine.bodies.pos, self._engine.bodies.ang
        i, j = pairs[:, 0], pairs[:, 1]
        radii = np.zeros(n)
        for b in np.unique(pairs):
            radii[b] = self.equivalent_radius(int(b))
        rows = bond_rows(pos[i], pos[j], ang[i], ang[j], radii[i], radii[j],
                         self._effective_mass(i, j), section, cohesion)
        return self._append_bonds(pairs, cohesion.n_pts, rows, replace)

    @property
    def driven(self) -> np.ndarray:
        """``(n, 3)`` bools: which degrees of freedom (x, y, rotation) of each body are
        prescribed, a copy."""
        return self._state().bodies.invm == 0.0

    def _effective_mass(self, i, j):
        mass = np.array(self._mass)
        fixed = np.array([not np.any(~d) for d in self._driven])
        mi = np.where(fixed[i], np.inf, mass[i])
        mj = np.where(fixed[j], np.inf, mass[j])
        with np.errstate(invalid="ignore"):
            return np.where(np.isinf(mi), mj, np.where(np.isinf(mj), mi, mi * mj / (mi + mj)))

    def _pair_keys(self, ij):
        """One integer per row of ``ij (k, 2)``, the same for ``(i, j)`` and ``(j, i)``."""
        ij = np.asarray(ij, dtype=np.int64).reshape(-1, 2)
        return ij.min(axis=1) * len(self._kind) + ij.max(axis=1)

    def _append_bonds(self, pairs, n_pts, rows, replace=False):
        """Add ``n_pts`` interactions (``rows``, pair-major) to each of ``pairs (p, 2)``."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        new = self._pair_keys(pairs)
        if len(np.unique(new)) != len(new):
            raise ValueError("pairs: a pair is listed twice")
        old = np.isin(self._pair_keys(self._bond_ij), new)
        if old.any() and not replace:
            i, j = self._bond_ij[np.flatnonzero(old)[0]]
            raise ValueError(f"pairs: bodies {i} and {j} are bonded already ({int(old.sum())} "
                             "interactions of the pairs given); replace=True rebonds them")
        if old.any():  # replace: the pairs' interactions go, later ones move down
            keep = ~old
            self._bond_ij, self._bond_rows = self._bond_ij[keep], self._bond_rows[keep]
            self._bond_out, self._bond_state = self._bond_out[keep], self._bond_state[keep]
            self._bond_events = self._bond_events[keep]
        ij = np.repeat(pairs, n_pts, axis=0)
        first = len(self._bond_ij)
        self._bond_ij = np.vstack((self._bond_ij, ij)).astype(np.int64)
        self._bond_rows = np.vstack((self._bond_rows, rows))
        out = np.zeros((len(ij), N_BOND_OUT))
        out[:, L.NXC], out[:, L.NYC] = rows[:, L.N0X], rows[:, L.N0Y]
        self._bond_out = np.vstack((self._bond_out, out))
        self._bond_state = np.concatenate((self._bond_state, np.zeros(len(ij), np.int64)))
        self._bond_events = np.vstack((self._bond_events, np.full((len(ij), 3), np.nan)))
        self._bonds_dirty = True  # compiled (and checked against critical_dt) at the next step
        return np.arange(first, len(self._bond_ij))

    @property
    def n_interactions(self) -> int:
        return len(self._bond_ij)

    @property
    def bond_bodies(self) -> np.ndarray:
        """``(nb, 2)`` the bodies ``i, j`` of each cohesive interaction, a copy."""
        return self._bond_ij.copy()

    def bond_states(self) -> np.ndarray:
        """``(nb,)`` each interaction's state at the last step: ``layout.ALIVE``,
        ``BROKEN_TENSION`` or ``BROKEN_SHEAR``."""
        if self._bonds_dirty or self._engine is None or self._engine.bonds is None:
            return self._bond_state.copy()
        return self._engine.bonds.b_state.copy()

    def bonds(self):
        """DataFrame, one row per cohesive interaction (state at the last step).

        ``fn`` is positive in tension; ``nx, ny`` the interaction's normal from
        ``body_i`` to ``body_j``; ``fx, fy`` the force on ``body_j``; a broken
        interaction has ``alive = False`` and zero force.
        """
        import pandas as pd

        self._sync_bonds()
        out, ij = self._bond_out, self._bond_ij
        n_pts = np.zeros(len(ij), np.int64)
        if len(ij):
            same = np.concatenate(([False], np.all(ij[1:] == ij[:-1], axis=1)))
            for k in range(1, len(ij)):
                n_pts[k] = n_pts[k - 1] + 1 if same[k] else 0
        return pd.DataFrame({
            "body_i": ij[:, 0], "body_j": ij[:, 1], "point": n_pts,
            "alive": self._bond_state == ALIVE,
            "delta_n": out[:, L.DELTA_N], "delta_t": out[:, L.DELTA_T],
            "fn": -out[:, L.FN], "ft": out[:, L.FT],
            "nx": out[:, L.NXC], "ny": out[:, L.NYC],
            "fx": out[:, L.FN] * out[:, L.NXC] - out[:, L.FT] * out[:, L.NYC],
            "fy": out[:, L.FN] * out[:, L.NYC] + out[:, L.FT] * out[:, L.NXC],
        })

    def breakages(self):
        """DataFrame of every breakage so far: step, time, pair, interaction, x, y, mode."""
        import pandas as pd

        self._sync_bonds()
        broken = np.flatnonzero(self._bond_state != ALIVE)
        ev = self._bond_events[broken]
        order = np.lexsort((broken, ev[:, 0]))
        broken, ev = broken[order], ev[order]
        return pd.DataFrame({
            "step": ev[:, 0].astype(np.int64), "time": ev[:, 0] * self.dt,
            "body_i": self._bond_ij[broken, 0], "body_j": self._bond_ij[broken, 1],
            "interaction": broken, "x": ev[:, 1], "y": ev[:, 2],
            "mode": np.where(self._bond_state[broken] == BROKEN_TENSION, "tension", "shear"),
        })

    def contacts(self):
        """DataFrame of the active contact points (r_n > 0) of the last step.

        Forces (impulse / dt): ``rn`` normal (compression positive), ``rt`` along
        ``t = (-ny, nx)``; ``fx, fy`` the force on ``body_j``.
        """
        import pandas as pd

        a = self._state()
        cf, cb = a.contacts.cf, a.contacts.cb
        nc = int(a.istate[L.S_NCONTACTS])
        rows = cf[:nc]
        keep = rows[:, RN] > 0.0
        rows = rows[keep]
        bodies = cb[:nc][keep]
        order = np.lexsort((rows[:, PX], bodies[:, 1], bodies[:, 0]))
        rows, bodies = rows[order], bodies[order]
        rn = rows[:, RN] / self.dt
        rt = rows[:, RT] / self.dt
        nx, ny = rows[:, NX], rows[:, NY]
        return pd.DataFrame({
            "body_i": bodies[:, 0], "body_j": bodies[:, 1], "x": rows[:, PX], "y": rows[:, PY],
            "nx": nx, "ny": ny, "gap": rows[:, GAP], "rn": rn, "rt": rt,
            "fx": rn * nx - rt * ny, "fy": rn * ny + rt * nx,
        })

    def bodies_of_material(self, material: str) -> np.ndarray:
        m = self._material_id(material, create=False)
        return np.flatnonzero(np.array(self._material_of) == m)
