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

Where the state is (docs/architecture.md, *One source of truth*): the bodies and bonds
are in a :class:`cdem.staging.Staging` until the engine is built (the first step, or the
first read of the state), and in the engine's arrays (:attr:`Scene.engine`) from then
on, never in both. The parameters (``fparams``, ``iparams``) and the material tables
(``mu``, ``e``) are arrays of the scene that the engine is built with, not copies.
Every setter writes where the state is, so it takes effect in the next step.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from cdem.args import finite_scalar, finite_vector, nonnegative, positive
from cdem.bondset import BondSet
from cdem.engine import layout as L
from cdem.engine.arrays import empty_contacts, empty_pairs
from cdem.engine.laws.cohesion import (
    CohesionParams,
    bond_rows,
    cohesion_of,
    interaction_state_of,
    one_bond,
    pair_bond_args,
)
from cdem.engine.laws.contact import CONTACT_PARAMETERS, RECOVERY_PARAMETERS, ContactParams
from cdem.engine.layout import (
    GAP,
    KIND_DISC,
    KIND_POLYGON,
    MODE_OBJECTIVE,
    MODE_PAPER,
    NX,
    NY,
    PER_PAIR_FIELDS,
    PX,
    PY,
    RN,
    RT,
    STAT_NAMES,
    Engine,
)
from cdem.engine.step import RUNAWAY, run_chunk_for
from cdem.geometry import polygon_properties
from cdem.staging import Staging, area_of, build_bonds, motion_arrays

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
        fp = np.zeros(L.N_FLOAT_PARAMS)
        ip = np.zeros(L.N_INT_PARAMS, np.int64)
        fp[L.P_DT] = positive("dt", dt)
        self.gravity = finite_vector("gravity", gravity, 2)
        theta = finite_scalar("theta", theta)
        if not 0.5 <= theta <= 1.0:
            raise ValueError(f"theta: must be in [0.5, 1] (got {theta!r})")
        fp[L.P_THETA] = theta
        fp[L.P_TOL] = positive("tol", tol)
        if int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"max_iter: must be an integer >= 1 (got {max_iter!r})")
        ip[L.I_MAX_ITER] = int(max_iter)
        # The alert distance and skin asked for (None: from the bodies, at each build).
        self._alert = None if alert_distance is None else nonnegative(
            "alert_distance", alert_distance)
        self._skin = None if skin is None else positive("skin", skin)
        fp[L.P_REC_SPEED] = RECOVERY_PARAMETERS["recovery_speed"].check("recovery_speed",
                                                                        recovery_speed)
        fp[L.P_REC_RATE] = RECOVERY_PARAMETERS["recovery_rate"].check("recovery_rate",
                                                                      recovery_rate)
        if int(seed) != seed or seed < 0:
            raise ValueError(f"seed: must be an integer >= 0 (got {seed!r})")
        self.seed = int(seed)  # of the Gauss-Seidel order, drawn from at each build
        if int(steps_per_chunk) != steps_per_chunk or steps_per_chunk < 1:
            raise ValueError(f"steps_per_chunk: must be an integer >= 1 (got {steps_per_chunk!r})")
        self.steps_per_chunk = int(steps_per_chunk)
        if bond_displacement not in BOND_MODES:
            raise ValueError(f"bond_displacement: must be one of {', '.join(BOND_MODES)} "
                             f"(got {bond_displacement!r})")
        ip[L.I_BOND_MODE] = MODE_OBJECTIVE if bond_displacement == "objective" else MODE_PAPER
        if bond_damping not in DAMPING_TREATMENTS:
            raise ValueError(f"bond_damping: must be one of {', '.join(DAMPING_TREATMENTS)} "
                             f"(got {bond_damping!r})")
        self.bond_damping = bond_damping  # what is asked; bond_damping_used what is used
        ip[L.I_NARROW_SKIP] = int(bool(narrow_skip))
        ip[L.I_SLEEP] = int(bool(sleeping_pairs))
        ip[L.I_LAZY_WORLD] = 1
        fp[L.P_WATCH] = (0.0 if watch_distance is None
                         else nonnegative("watch_distance", watch_distance))
        relaxation = finite_scalar("relaxation", relaxation)
        if not 0.0 < relaxation < 2.0:
            raise ValueError(f"relaxation: must be in (0, 2) (got {relaxation!r})")
        fp[L.P_RELAX] = relaxation
        self._fparams, self._iparams = fp, ip
        self._materials: dict[str, int] = {}
        self._mu = np.zeros((1, 1))  # friction and restitution per pair of materials
        self._e = np.zeros((1, 1))
        self._staged: Staging | None = Staging()  # the bodies until the engine is built
        self._engine: Engine | None = None         # then the engine, and no staging
        self._step_stats = np.zeros((0, len(STAT_NAMES)))
        # Bodies whose reactions are summed at every step (track_reactions).
        self._tracked = np.zeros(0, np.int64)
        self._reaction_sum = np.zeros((0, 3))
        self._reaction_steps = 0

    # -------------------------------------------------------------- parameters

    dt = property(lambda self: float(self._fparams[L.P_DT]), doc="time step")
    theta = property(lambda self: float(self._fparams[L.P_THETA]), doc="Moreau-Jean theta")
    tol = property(lambda self: float(self._fparams[L.P_TOL]), doc="Gauss-Seidel tolerance")
    relaxation = property(lambda self: float(self._fparams[L.P_RELAX]),
                          doc="Gauss-Seidel relaxation")
    recovery_speed = property(lambda self: float(self._fparams[L.P_REC_SPEED]),
                              doc="overlap recovery: speed cap (set_recovery)")
    recovery_rate = property(lambda self: float(self._fparams[L.P_REC_RATE]),
                             doc="overlap recovery: share of the overlap per step")
    watch_distance = property(
        lambda self: float(self._fparams[L.P_WATCH]) or None,
        doc="watch distance (set_watch_distance); None: off")
    max_iter = property(lambda self: int(self._iparams[L.I_MAX_ITER]),
                        doc="Gauss-Seidel sweeps per step, at most")
    narrow_skip = property(lambda self: bool(self._iparams[L.I_NARROW_SKIP]))

    @property
    def sleeping_pairs(self) -> bool:
        """Whether pairs that cannot close sleep (``detect.pairs``; bit-identical results
        either way). Settable, as the attribute it was: from the next step on."""
        return bool(self._iparams[L.I_SLEEP])

    @sleeping_pairs.setter
    def sleeping_pairs(self, on) -> None:
        self._iparams[L.I_SLEEP] = int(bool(on))

    bond_displacement = property(
        lambda self: BOND_MODES[int(self._iparams[L.I_BOND_MODE])],
        doc="the cohesive interactions' relative displacement (docs/model.md section 5.4)")

    @property
    def alert_distance(self) -> float:
        """The alert distance in use (the one given, else from the bodies)."""
        return float(self._state().fparams[L.P_ALERT])

    @property
    def skin(self) -> float:
        """The Verlet skin in use (the one given, else from the bodies)."""
        return float(self._state().fparams[L.P_SKIN])

    @property
    def n_steps(self) -> int:
        """Steps taken."""
        if self._engine is None:
            return self._staged.n_steps
        return int(self._engine.istate[L.S_STEP])

    @property
    def time(self) -> float:
        return self.n_steps * self.dt

    @property
    def bond_damping_used(self) -> str | None:
        """``"explicit"`` or ``"implicit"``: the dashpots' treatment chosen at the last
        step (``bond_damping``); None with no bonds, or before the first step after
        bonds were added."""
        if self._engine is None or not len(self._engine.bonds.bb):
            return None
        used = int(self._iparams[L.I_IMPLICIT_DAMPING])
        return None if used == L.DAMPING_TO_CHOOSE else ("implicit" if used else "explicit")

    # ------------------------------------------------------------------ set-up

    def _material_id(self, name, create=True):
        if not isinstance(name, str) or not name:
            raise ValueError(f"material: expected a non-empty name (got {name!r})")
        if name not in self._materials:
            if not create:
                raise ValueError(f"material: unknown material {name!r} "
                                 f"(known: {sorted(self._materials)})")
            self._materials[name] = len(self._materials)
            nm = len(self._materials)
            if nm > len(self._mu):  # the tables grow; the engine is given the new ones
                mu, e = np.zeros((nm, nm)), np.zeros((nm, nm))
                mu[:nm - 1, :nm - 1], e[:nm - 1, :nm - 1] = self._mu, self._e
                self._mu, self._e = mu, e
                if self._engine is not None:
                    self._engine = self._engine._replace(mu=mu, e=e)
        return self._materials[name]

    def set_contact(self, material_a: str, material_b: str, contact: ContactParams) -> None:
        """The contact law between two materials (symmetric): friction and restitution."""
        if not isinstance(contact, ContactParams):
            raise ValueError(f"contact: expected a ContactParams (got {contact!r})")
        a, b = self._material_id(material_a), self._material_id(material_b)
        self._mu[a, b] = self._mu[b, a] = contact.mu
        self._e[a, b] = self._e[b, a] = contact.e

    def set_friction(self, material_a: str, material_b: str, mu: float) -> None:
        """Coulomb coefficient between two materials (symmetric; default 0)."""
        mu = CONTACT_PARAMETERS["mu"].check("mu", mu)
        a, b = self._material_id(material_a), self._material_id(material_b)
        self._mu[a, b] = self._mu[b, a] = mu

    def set_restitution(self, material_a: str, material_b: str, e: float) -> None:
        """Normal restitution (Newton) between two materials, in [0, 1] (default 0)."""
        e = CONTACT_PARAMETERS["e"].check("e", e)
        a, b = self._material_id(material_a), self._material_id(material_b)
        self._e[a, b] = self._e[b, a] = e

    def friction(self, material_a: str, material_b: str) -> float:
        """Coulomb coefficient between two known materials."""
        a = self._material_id(material_a, create=False)
        b = self._material_id(material_b, create=False)
        return float(self._mu[a, b])

    def restitution(self, material_a: str, material_b: str) -> float:
        """Normal restitution between two known materials."""
        a = self._material_id(material_a, create=False)
        b = self._material_id(material_b, create=False)
        return float(self._e[a, b])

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
        if self._engine is not None:  # taken apart, built again at the next step
            self._staged = Staging.of(self._engine, self._current_bonds())
            self._engine = None
        return self._staged.add(kind, shape, density * area, density * polar, mat, flags, pos,
                                ang, np.array([vel[0], vel[1], om]))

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
        if self._engine is None:
            shape = self._staged.shape[b]
            return shape if isinstance(shape, float) else shape.copy()
        bodies = self._engine.bodies
        if bodies.kind[b] == KIND_DISC:
            return float(bodies.radius[b])
        first = bodies.vstart[b]
        return self._engine.shapes.verts[first:first + bodies.vcount[b]].copy()

    def _check_body(self, body):
        n = self.n_bodies
        if not isinstance(body, (int, np.integer)) or not 0 <= body < n:
            raise ValueError(f"body: no body with index {body!r} (scene has {n})")
        return int(body)

    def set_velocity(self, body, velocity, omega=0.0) -> None:
        """Set a body's velocity (the prescribed motion of a driven body)."""
        b = self._check_body(body)
        v = finite_vector("velocity", velocity, 2)
        om = finite_scalar("omega", omega)
        where = self._staged.vel if self._engine is None else self._engine.bodies.vel
        where[b] = np.array([v[0], v[1], om])

    def set_velocities(self, velocities, omegas=None) -> None:
        """Set every body's velocity at once: ``velocities (n, 2)``, ``omegas (n,)``
        (default 0). Driven bodies take it as their prescribed motion."""
        n = self.n_bodies
        v = np.asarray(velocities, dtype=float)
        om = np.zeros(n) if omegas is None else np.asarray(omegas, dtype=float)
        if v.shape != (n, 2) or om.shape != (n,):
            raise ValueError(f"velocities: expected shapes ({n}, 2) and ({n},) "
                             f"(got {v.shape} and {om.shape})")
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(om))):
            raise ValueError("velocities: must be finite (got NaN or infinity)")
        full = np.column_stack((v, om))
        if self._engine is None:
            self._staged.vel = [row.copy() for row in full]
        else:
            self._engine.bodies.vel[:] = full

    def freeze(self, bodies) -> None:
        """Stop ``bodies`` for good: zero velocity and prescribed (driven) from now on.

        For debris far from everything (a fragment that flew off a broken sample): it
        can no longer interact, and a frozen body no longer forces Verlet rebuilds.
        The engine's arrays are changed where they are (:func:`cdem.staging.motion_arrays`,
        as the build derives them)."""
        frozen = [self._check_body(int(b)) for b in np.atleast_1d(bodies)]
        if self._engine is None:
            for b in frozen:
                self._staged.driven[b] = np.array([True, True, True])
                self._staged.vel[b] = np.zeros(3)
            return
        state = self._engine.bodies
        state.vel[frozen] = 0.0
        driven = state.invm == 0.0
        driven[frozen] = True
        self._set_motion(driven)
        # The step's effective inverse mass: a prescribed degree of freedom's is 0 (as
        # effective_inverse_mass gives it), where implicit damping keeps its own copy.
        self._engine.bonds.invm_eff[frozen] = 0.0

    def _set_motion(self, driven=None) -> None:
        """The engine's inverse masses, external forces and fixed bodies from its masses,
        forces, the gravity and ``driven`` (default: as they are)."""
        state = self._engine.bodies
        driven = state.invm == 0.0 if driven is None else driven
        invm, fext, is_fixed = motion_arrays(state.mass, driven, state.force, self.gravity)
        state.invm[:] = invm
        state.fext[:] = fext
        state.is_fixed[:] = is_fixed

    def set_recovery(self, speed: float, rate: float | None = None) -> None:
        """Change the overlap recovery (``recovery_speed``, ``recovery_rate``) from the
        next step on; ``speed = 0`` is pure Moreau-Jean."""
        self._fparams[L.P_REC_SPEED] = RECOVERY_PARAMETERS["recovery_speed"].check(
            "recovery_speed", speed)
        if rate is not None:
            self._fparams[L.P_REC_RATE] = RECOVERY_PARAMETERS["recovery_rate"].check(
                "recovery_rate", rate)

    def set_watch_distance(self, distance: float | None) -> None:
        """Change the watch distance (see the class) from the next step on; None: off."""
        self._fparams[L.P_WATCH] = (0.0 if distance is None
                                    else nonnegative("watch_distance", distance))

    def set_gravity(self, gravity) -> None:
        """Change the gravity vector (acceleration) from the next step on."""
        self.gravity = finite_vector("gravity", gravity, 2)
        if self._engine is not None:
            self._set_motion()

    def apply_force(self, body, force, torque=0.0) -> None:
        """Constant external force and torque on a body until changed."""
        b = self._check_body(body)
        f = finite_vector("force", force, 2)
        t = finite_scalar("torque", torque)
        if self._engine is None:
            self._staged.force[b] = np.array([f[0], f[1], t])
        else:
            self._engine.bodies.force[b] = (f[0], f[1], t)
            self._set_motion()

    # -------------------------------------------------------------- building

    def _state(self) -> Engine:
        """The engine, built from the staging first if it is not."""
        if self._engine is None:
            self._engine = self._staged.build(self._fparams, self._iparams, self._mu, self._e,
                                              self.gravity, self._alert, self._skin, self.seed)
            self._staged = None
        return self._engine

    def _ready(self) -> Engine:
        """The engine, with the dashpots' treatment chosen (once after bonds are added):
        ``auto`` takes explicit dashpots when ``dt`` is within their predicted limit and
        implicit ones otherwise; a warning when ``dt`` exceeds the predicted limit of the
        treatment used."""
        from cdem.stability import choose_damping

        a = self._state()
        if a.iparams[L.I_IMPLICIT_DAMPING] != L.DAMPING_TO_CHOOSE:
            return a
        implicit = choose_damping(self.bond_damping, self.dt,
                                  self._critical_dt_arrays) == "implicit"
        if implicit:  # each body's own dashpot joins its mass: an array of its own
            self._engine = a = a._replace(bonds=a.bonds._replace(invm_eff=a.bodies.invm.copy()))
        a.iparams[L.I_IMPLICIT_DAMPING] = int(implicit)
        a.istate[L.S_DAMP_DIRTY] = int(implicit)
        return a

    def _critical_dt_arrays(self, damping):
        from cdem.stability import critical_dt

        a = self._state()
        b, bonds = a.bodies, a.bonds
        return critical_dt(b.pos, b.ang, b.mass[:, 0], b.mass[:, 2], b.invm > 0, bonds.bb,
                           bonds.bf, bonds.b_state == L.ALIVE, self.bond_displacement, damping)

    def grow_pairs(self, needed: int) -> None:
        """Reallocate the pair and contact arrays for ``needed`` pairs (what a chunk
        that stopped on STATUS_PAIR_OVERFLOW asks for in ``istate[S_NEEDED]``).

        The current pair list and its warm-start memory are copied over; the step
        whose rebuild overflowed is then redone by the caller. The contact rows are
        rebuilt every step, so they start empty.
        """
        a = self._state()
        cap = int(needed * 1.5) + 16
        old = a.pairs
        new = empty_pairs(cap, self.n_bodies)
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
        self._ready()
        stats = np.zeros((int(n_steps), len(STAT_NAMES)))
        threads = numba.get_num_threads()
        self._iparams[L.I_THREADS] = threads
        # The variant of the compiled loop these parameters ask for: only its kernels
        # compile (docs/architecture.md, *Compile time*).
        chunk_kernel = run_chunk_for(threads > 1, self._fparams[L.P_RELAX] != 1.0,
                                     self._iparams[L.I_BOND_MODE] == MODE_OBJECTIVE)
        done = 0
        while done < n_steps:
            chunk = min(self.steps_per_chunk, n_steps - done)
            got, status = chunk_kernel(chunk, self._engine, stats[done:done + chunk],
                                       self._tracked, self._reaction_sum)
            done += got
            self._reaction_steps += got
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
        if not all(hasattr(self, k) for k in ("_engine", "_staged", "_fparams", "_tracked")):
            return "a scene of an earlier cdem"
        a = self._engine if engine is None else engine
        if a is None:
            return None  # built from the scene's own staging at the next step
        if (type(a) is not Engine or len(a.pairs) != len(L.PAIR_FIELDS)
                or a.bodies.mass is None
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

    @property
    def engine(self) -> Engine:
        """The compiled state (:class:`cdem.engine.layout.Engine`), built on first
        access: for scripts and tests that call the kernels themselves. Its arrays are
        the scene's own (writes change the scene); adding bodies or bonds, or materials,
        replaces it."""
        return self._ready()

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
        if self._engine is None:
            return len(self._staged)
        return len(self._engine.bodies.kind)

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
        return self._state().bodies.mass[:, 0].copy()

    @property
    def inertias(self) -> np.ndarray:
        return self._state().bodies.mass[:, 2].copy()

    @property
    def driven(self) -> np.ndarray:
        """``(n, 3)`` bools: which degrees of freedom (x, y, rotation) of each body are
        prescribed."""
        return self._state().bodies.invm == 0.0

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
        b = self._state().bodies
        return float(0.5 * np.sum(np.where(b.invm > 0, b.mass * b.vel * b.vel, 0.0)))

    def critical_dt(self, damping: str | None = None) -> float:
        """Predicted largest stable step of the cohesive forces (``math.inf`` without bonds).

        ``damping``: ``"explicit"``, ``"implicit"`` or ``"none"``; default the
        treatment this scene uses (see :mod:`cdem.stability` for the model).
        Contacts (non-smooth, implicit) impose no limit.
        """
        if damping is None:
            damping = self.bond_damping_used or "explicit"
        if damping not in ("explicit", "implicit", "none"):
            raise ValueError(f"damping: must be explicit, implicit or none (got {damping!r})")
        return self._critical_dt_arrays(damping)

    # ------------------------------------------------------------------ bonds

    def equivalent_radius(self, body) -> float:
        """Radius of the disc of the same area, ``sqrt(A / pi)``."""
        return math.sqrt(area_of(self.shape(body)) / math.pi)

    def bond(self, body_i, body_j, cohesion: CohesionParams | None = None, *, section=None,
             replace=False, **constants) -> np.ndarray:
        """Bond two bodies with ``cohesion.n_pts`` cohesive interactions (docs/model.md
        section 5) of the constants ``cohesion`` (default ``CohesionParams()``). The
        constants may also be given one by one, as before issue 25 (``E=..., nu=...``:
        the fields of :class:`CohesionParams`, the others at their defaults), not beside
        ``cohesion``.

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
        cohesion, sections = one_bond(i, j, cohesion, constants, section)
        return self.bond_pairs([[i, j]], cohesion, section=sections, replace=replace)

    def bond_pairs(self, pairs, cohesion: CohesionParams | None = None, *, section=None,
                   replace=False, **constants) -> np.ndarray:
        """Bond many pairs at once: :meth:`bond` for each row of ``pairs (p, 2)`` (the
        constants as ``cohesion`` or one by one, as in :meth:`bond`).

        ``section`` is ``None`` (``2 R / n_pts``) or ``(p,)`` values of ``S`` per
        interaction. Returns the new interactions' indices (``n_pts`` per pair,
        pair-major). A pair listed twice, or bonded already, raises ``ValueError``
        unless ``replace=True`` (see :meth:`bond`). The engine's bonds are rebuilt at
        once (:func:`cdem.staging.build_bonds`); the dashpots' treatment is chosen at
        the next step.
        """
        cohesion = cohesion_of(cohesion, constants, "bond_pairs")
        n = self.n_bodies
        pairs, section = pair_bond_args(pairs, n, section)
        a = self._state()
        pos, ang = a.bodies.pos, a.bodies.ang
        i, j = pairs[:, 0], pairs[:, 1]
        radii = np.zeros(n)
        for b in np.unique(pairs):
            radii[b] = self.equivalent_radius(int(b))
        rows = bond_rows(pos[i], pos[j], ang[i], ang[j], radii[i], radii[j],
                         self._effective_mass(i, j), section, cohesion)
        bonds = self._current_bonds().with_pairs(pairs, cohesion.n_pts, rows, n, replace)
        self._engine = build_bonds(a, bonds)
        return np.arange(len(bonds) - len(rows), len(bonds))

    def unbond(self, pairs) -> int:
        """Remove every interaction (intact or broken) of each pair of ``pairs`` (one pair
        ``(i, j)`` or ``(p, 2)``), from the next step on; the later interactions move
        down. Returns how many went."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        for b in pairs.ravel():
            self._check_body(b)
        a = self._state()
        before = self._current_bonds()
        bonds = before.without_pairs(pairs, self.n_bodies)
        self._engine = build_bonds(a, bonds)
        return len(before) - len(bonds)

    def _effective_mass(self, i, j):
        b = self._state().bodies
        mass, fixed = b.mass[:, 0], b.is_fixed
        mi = np.where(fixed[i], np.inf, mass[i])
        mj = np.where(fixed[j], np.inf, mass[j])
        with np.errstate(invalid="ignore"):
            return np.where(np.isinf(mi), mj, np.where(np.isinf(mj), mi, mi * mj / (mi + mj)))

    def _current_bonds(self) -> BondSet:
        """The interactions where they are, their last states up to date: the engine's
        kernel keeps the last evaluation's input (``bpk``), not the interactions' state,
        which is recomputed from it (the same numbers as in that step) once a step has
        been taken since the bonds were built."""
        if self._engine is None:
            return self._staged.bonds
        a = self._engine
        bonds = a.bonds
        if len(bonds.bb) and a.istate[L.S_STEP] > a.istate[L.S_BONDS_BUILT]:
            interaction_state_of(bonds, int(a.iparams[L.I_BOND_MODE]),
                                 numba.get_num_threads() > 1)
        return BondSet.of(bonds)

    @property
    def n_interactions(self) -> int:
        return len(self._state().bonds.bb)

    @property
    def bond_bodies(self) -> np.ndarray:
        """``(nb, 2)`` the bodies ``i, j`` of each cohesive interaction, a copy."""
        return self._state().bonds.bb.copy()

    def bond_states(self) -> np.ndarray:
        """``(nb,)`` each interaction's state at the last step: ``layout.ALIVE``,
        ``BROKEN_TENSION`` or ``BROKEN_SHEAR``."""
        return self._state().bonds.b_state.copy()

    def bonds(self):
        """DataFrame, one row per cohesive interaction (state at the last step).

        ``fn`` is positive in tension; ``nx, ny`` the interaction's normal from
        ``body_i`` to ``body_j``; ``fx, fy`` the force on ``body_j``; a broken
        interaction has ``alive = False`` and zero force.
        """
        return self._current_bonds().table()

    def breakages(self):
        """DataFrame of every breakage so far: step, time, pair, interaction, x, y, mode."""
        return self._current_bonds().breakages(self.dt)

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
        return np.flatnonzero(self._state().bodies.material == m)
