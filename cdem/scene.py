"""The Python scripting API: build a 2D scene of rigid bodies and step it.

Units are the caller's (cdem's own experiments use the dimensionless units of
SPEC section 1). Lengths, masses and times must be consistent; densities are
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
from collections.abc import Callable

import numpy as np

from cdem import solver
from cdem.kernels.broadphase import KIND_DISC, KIND_POLYGON
from cdem.kernels.contact import GAP, NX, NY, PX, PY, RN, RT
from cdem.state import edge_normals, empty_contacts, empty_pairs, polygon_properties

# Default alert distance and Verlet skin, in mean equivalent diameters of the free bodies.
DEFAULT_ALERT_FACTOR = 0.05
DEFAULT_SKIN_FACTOR = 0.1
# Bodies whose bounding radius exceeds this multiple of the median are kept out of the grid.
LARGE_BODY_FACTOR = 4.0
# Initial pair capacity per body; grown on overflow.
PAIRS_PER_BODY = 4
STAT_NAMES = ("iterations", "change", "residual", "rows", "active", "pairs", "rebuilt")


def _finite_vector(name, value, size):
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (size,):
        raise ValueError(f"{name}: expected {size} numbers (got {value!r})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite (got {value!r})")
    return arr


def _finite_scalar(name, value):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number (got {value!r})") from None
    if not math.isfinite(x):
        raise ValueError(f"{name}: must be finite (got {value!r})")
    return x


def _positive(name, value):
    x = _finite_scalar(name, value)
    if x <= 0.0:
        raise ValueError(f"{name}: must be > 0 (got {value!r})")
    return x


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
    Python callbacks.
    """

    def __init__(self, dt=1e-3, gravity=(0.0, 0.0), theta=0.5, tol=1e-6, max_iter=10_000, *,
                 alert_distance=None, skin=None, recovery_speed=0.0, recovery_rate=0.2,
                 seed=0, steps_per_chunk=1000):
        self.dt = _positive("dt", dt)
        self.gravity = _finite_vector("gravity", gravity, 2)
        theta = _finite_scalar("theta", theta)
        if not 0.5 <= theta <= 1.0:
            raise ValueError(f"theta: must be in [0.5, 1] (got {theta!r})")
        self.theta = theta
        self.tol = _positive("tol", tol)
        if int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"max_iter: must be an integer >= 1 (got {max_iter!r})")
        self.max_iter = int(max_iter)
        self._alert = None if alert_distance is None else self._nonnegative(
            "alert_distance", alert_distance)
        self._skin = None if skin is None else _positive("skin", skin)
        self.recovery_speed = self._nonnegative("recovery_speed", recovery_speed)
        rate = _finite_scalar("recovery_rate", recovery_rate)
        if not 0.0 <= rate <= 1.0:
            raise ValueError(f"recovery_rate: must be in [0, 1] (got {recovery_rate!r})")
        self.recovery_rate = rate
        if int(seed) != seed or seed < 0:
            raise ValueError(f"seed: must be an integer >= 0 (got {seed!r})")
        self.seed = int(seed)
        if int(steps_per_chunk) != steps_per_chunk or steps_per_chunk < 1:
            raise ValueError(f"steps_per_chunk: must be an integer >= 1 (got {steps_per_chunk!r})")
        self.steps_per_chunk = int(steps_per_chunk)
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
        self._arrays = None  # compiled state (tuples of the kernels), None when stale
        self.step_stats = np.zeros((0, len(STAT_NAMES)))

    # ------------------------------------------------------------------ set-up

    @staticmethod
    def _nonnegative(name, value):
        x = _finite_scalar(name, value)
        if x < 0.0:
            raise ValueError(f"{name}: must be >= 0 (got {value!r})")
        return x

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

    def set_friction(self, material_a: str, material_b: str, mu: float) -> None:
        """Coulomb coefficient between two materials (symmetric; default 0)."""
        mu = _finite_scalar("mu", mu)
        if mu < 0.0:
            raise ValueError(f"mu: friction must be >= 0 (got {mu!r})")
        a, b = self._material_id(material_a), self._material_id(material_b)
        self._friction[(min(a, b), max(a, b))] = mu
        self._refresh_tables()

    def set_restitution(self, material_a: str, material_b: str, e: float) -> None:
        """Normal restitution (Newton) between two materials, in [0, 1] (default 0)."""
        e = _finite_scalar("e", e)
        if not 0.0 <= e <= 1.0:
            raise ValueError(f"e: restitution must be in [0, 1] (got {e!r})")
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
        density = _positive("density", density)
        pos = _finite_vector("position", position, 2)
        ang = _finite_scalar("angle", angle)
        vel = _finite_vector("velocity", velocity, 2)
        om = _finite_scalar("omega", omega)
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
        pos = _finite_vector("position", position, 2)
        ang = _finite_scalar("angle", angle)
        c, s = math.cos(ang), math.sin(ang)
        shifted = pos + np.array([c * centroid[0] - s * centroid[1],
                                  s * centroid[0] + c * centroid[1]])
        return self._add_body(KIND_POLYGON, local, area, polar, shifted, ang, velocity, omega,
                              density, material, driven)

    def add_disc(self, radius, position=(0.0, 0.0), angle=0.0, velocity=(0.0, 0.0), omega=0.0,
                 density=1.0, material="default", driven=False) -> int:
        """Add a disc of the given radius; returns its body index."""
        r = _positive("radius", radius)
        area = math.pi * r * r
        return self._add_body(KIND_DISC, r, area, 0.5 * area * r * r, position, angle, velocity,
                              omega, density, material, driven)

    def _check_body(self, body):
        if not isinstance(body, (int, np.integer)) or not 0 <= body < len(self._kind):
            raise ValueError(f"body: no body with index {body!r} (scene has {len(self._kind)})")
        return int(body)

    def set_velocity(self, body, velocity, omega=0.0) -> None:
        """Set a body's velocity (the prescribed motion of a driven body)."""
        b = self._check_body(body)
        v = _finite_vector("velocity", velocity, 2)
        om = _finite_scalar("omega", omega)
        if self._arrays is not None:
            self._arrays["bodies"][2][b] = (v[0], v[1], om)
        self._vel[b] = np.array([v[0], v[1], om])

    def apply_force(self, body, force, torque=0.0) -> None:
        """Constant external force and torque on a body until changed."""
        b = self._check_body(body)
        f = _finite_vector("force", force, 2)
        t = _finite_scalar("torque", torque)
        self._force[b] = np.array([f[0], f[1], t])
        if self._arrays is not None:
            self._refresh_acceleration()

    # -------------------------------------------------------------- compiling

    def _invalidate(self):
        self._sync_from_arrays()
        self._arrays = None

    def _sync_from_arrays(self):
        """Copy the dynamic state back into the per-body lists before editing."""
        if self._arrays is None:
            return
        pos, ang, vel = self._arrays["bodies"][:3]
        for b in range(pos.shape[0]):
            self._pos[b] = pos[b].copy()
            self._ang[b] = float(ang[b])
            self._vel[b] = vel[b].copy()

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
        if self._arrays is not None:
            self._arrays["mu"], self._arrays["e"] = self._tables()

    def _refresh_acceleration(self):
        bodies = self._arrays["bodies"]
        invm, acc = bodies[3], bodies[4]
        force = np.array(self._force).reshape(-1, 3)
        acc[:, :] = invm * force
        acc[:, 0:2] += self.gravity * (invm[:, 0:2] > 0)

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
        bodies = (np.array(self._pos).reshape(n, 2), np.array(self._ang, dtype=float),
                  np.array(self._vel).reshape(n, 3), invm, np.zeros((n, 3)), radius, kind,
                  vstart, vcount, np.array(self._material_of, dtype=np.int64), is_large,
                  is_fixed, np.zeros((n, 3)))
        shapes = (verts, normals, np.zeros_like(verts), np.zeros_like(normals))
        cap = PAIRS_PER_BODY * n + 16
        istate = np.zeros(solver.N_INT_STATE, np.int64)
        istate[solver.S_NPAIRS] = -1  # forces a first build
        istate[solver.S_RNG] = self.seed * 2654435761 + 12345
        fparams = np.zeros(solver.N_FLOAT_PARAMS)
        fparams[solver.P_DT] = self.dt
        fparams[solver.P_THETA] = self.theta
        fparams[solver.P_TOL] = self.tol
        fparams[solver.P_ALERT] = self.alert_distance
        fparams[solver.P_SKIN] = skin
        fparams[solver.P_REC_RATE] = self.recovery_rate
        fparams[solver.P_REC_SPEED] = self.recovery_speed
        mu, e = self._tables()
        self._arrays = {
            "bodies": bodies, "shapes": shapes, "pairs": empty_pairs(cap, n),
            "contacts": empty_contacts(2 * cap), "mu": mu, "e": e, "fparams": fparams,
            "istate": istate, "pos_m": np.zeros((n, 2)), "ang_m": np.zeros(n),
        }
        self._refresh_acceleration()

    def _area(self, b):
        if self._kind[b] == KIND_DISC:
            return math.pi * self._shape[b] ** 2
        return polygon_properties(self._shape[b])[1]

    def _grow(self, needed):
        """Reallocate the pair and contact arrays for ``needed`` pairs (keeps nothing:
        the overflowing rebuild is redone, and warm starts of the old list are carried)."""
        a = self._arrays
        n = len(self._kind)
        cap = int(needed * 1.5) + 16
        old = a["pairs"]
        new = empty_pairs(cap, n)
        n_old = max(int(a["istate"][solver.S_NPAIRS]), 0)
        for field, (src, dst) in enumerate(zip(old, new, strict=True)):
            if field < 5:
                dst[:n_old] = src[:n_old]
            else:
                dst[...] = src  # ref_pos, ref_ang are per body
        a["pairs"] = new
        a["contacts"] = empty_contacts(2 * cap)

    # ---------------------------------------------------------------- running

    def step(self, n_steps: int = 1, callback: Callable[[Scene], None] | None = None) -> None:
        """Advance ``n_steps`` time steps, in compiled chunks of ``steps_per_chunk``.

        ``callback(scene)`` runs after every chunk. Per-step solver statistics
        of this call are left in ``step_stats`` (columns :data:`STAT_NAMES`).
        Raises ``RuntimeError`` if the state becomes non-finite.
        """
        if int(n_steps) != n_steps or n_steps < 0:
            raise ValueError(f"n_steps: must be an integer >= 0 (got {n_steps!r})")
        if self._arrays is None:
            self._compile()
        a = self._arrays
        stats = np.zeros((int(n_steps), len(STAT_NAMES)))
        done = 0
        while done < n_steps:
            chunk = min(self.steps_per_chunk, n_steps - done)
            got, status = solver.run_chunk(chunk, a["bodies"], a["shapes"], a["pairs"],
                                           a["contacts"], a["mu"], a["e"], a["fparams"],
                                           self.max_iter, a["istate"], a["pos_m"], a["ang_m"],
                                           stats[done:done + chunk])
            done += got
            self.n_steps += got
            self.time = self.n_steps * self.dt
            if status == solver.STATUS_PAIR_OVERFLOW:
                self._grow(int(a["istate"][solver.S_NEEDED]))
                continue
            self._check_finite()
            if callback is not None:
                callback(self)
        self.step_stats = stats

    def _check_finite(self):
        pos, ang, vel = self._arrays["bodies"][:3]
        bad = ~(np.isfinite(pos).all(axis=1) & np.isfinite(ang) & np.isfinite(vel).all(axis=1))
        if bad.any():
            b = int(np.flatnonzero(bad)[0])
            raise RuntimeError(f"instability at step {self.n_steps} (time {self.time:g}): "
                               f"body {b} has a non-finite position or velocity")

    # ----------------------------------------------------------------- output

    def _state(self):
        if self._arrays is None:
            self._compile()
        return self._arrays

    @property
    def n_bodies(self) -> int:
        return len(self._kind)

    @property
    def positions(self) -> np.ndarray:
        """Centroids (n, 2), a copy."""
        return self._state()["bodies"][0].copy()

    @property
    def angles(self) -> np.ndarray:
        return self._state()["bodies"][1].copy()

    @property
    def velocities(self) -> np.ndarray:
        """Centroid velocities (n, 2), a copy."""
        return self._state()["bodies"][2][:, 0:2].copy()

    @property
    def omegas(self) -> np.ndarray:
        return self._state()["bodies"][2][:, 2].copy()

    @property
    def masses(self) -> np.ndarray:
        return np.array(self._mass)

    @property
    def inertias(self) -> np.ndarray:
        return np.array(self._inertia)

    def reaction(self, body) -> np.ndarray:
        """(fx, fy, torque) exerted on ``body`` by contacts in the last step."""
        b = self._check_body(body)
        return self._state()["bodies"][12][b].copy()

    def kinetic_energy(self) -> float:
        """Kinetic energy of the free degrees of freedom."""
        a = self._state()
        invm, vel = a["bodies"][3], a["bodies"][2]
        m = np.column_stack((self._mass, self._mass, self._inertia))
        return float(0.5 * np.sum(np.where(invm > 0, m * vel * vel, 0.0)))

    def critical_dt(self) -> float:
        """Largest stable step of the explicit forces; contacts alone impose none."""
        return math.inf

    def contacts(self):
        """DataFrame of the active contact points (r_n > 0) of the last step.

        Forces (impulse / dt): ``rn`` normal (compression positive), ``rt`` along
        ``t = (-ny, nx)``; ``fx, fy`` the force on ``body_j``.
        """
        import pandas as pd

        a = self._state()
        cf, cb = a["contacts"][0], a["contacts"][1]
        nc = int(a["istate"][solver.S_NCONTACTS])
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
