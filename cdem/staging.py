"""A scene's bodies before its engine is built, and the one path that builds it.

A :class:`cdem.Scene` holds its model in exactly one place at a time: the
:class:`Staging` lists while bodies are being added, then the compiled state
(:class:`cdem.engine.layout.Engine`) from the first step (or the first read) on. The
staging is consumed by :meth:`Staging.build` and dropped; adding a body to a scene whose
engine exists takes the engine apart into a new staging (:meth:`Staging.of`) and builds
again through the same :meth:`Staging.build` (docs/architecture.md, *One source of
truth*). The per-body derived arrays (inverse masses, the external force, which bodies
are fixed) come from :func:`motion_arrays`, which the scene's setters call too.
"""

from __future__ import annotations

import math

import numpy as np

from cdem.bondset import BondSet
from cdem.engine import layout as L
from cdem.engine.arrays import empty_contacts, empty_pairs
from cdem.engine.layout import KIND_POLYGON, Bodies, Engine, Shapes
from cdem.geometry import edge_normals, polygon_properties

# Default alert distance and Verlet skin, in mean equivalent diameters of the free bodies.
DEFAULT_ALERT_FACTOR = 0.05
DEFAULT_SKIN_FACTOR = 0.1
# Bodies whose bounding radius exceeds this multiple of the median are kept out of the grid.
LARGE_BODY_FACTOR = 4.0
# Initial pair capacity per body; grown on overflow.
PAIRS_PER_BODY = 4


def motion_arrays(mass, driven, force, gravity):
    """``(invm, fext, is_fixed)`` of bodies of masses ``mass (n, 3)`` (mass, mass, polar
    inertia), prescribed degrees of freedom ``driven (n, 3)``, applied force and torque
    ``force (n, 3)`` under ``gravity``: the inverse masses (0 where prescribed), the
    external force (0 where prescribed) and the bodies with no free degree of
    freedom."""
    invm = 1.0 / mass
    invm[driven] = 0.0
    fext = np.array(force, dtype=float).reshape(-1, 3)
    fext[:, 0:2] += np.outer(mass[:, 0], gravity)
    fext[invm == 0.0] = 0.0
    return invm, fext, ~np.any(invm > 0, axis=1)


def area_of(shape) -> float:
    """Area of a body's shape: a disc's radius or a polygon's body-frame vertices."""
    if isinstance(shape, float):
        return math.pi * shape ** 2
    return polygon_properties(shape)[1]


class Staging:
    """Bodies (one entry a body in each list), the bonds and the step count of a scene
    whose engine is not built."""

    def __init__(self, n_steps=0, bonds: BondSet | None = None):
        self.kind: list[int] = []
        self.shape: list[np.ndarray | float] = []
        self.mass: list[np.ndarray] = []      # (mass, mass, polar inertia)
        self.material: list[int] = []
        self.driven: list[np.ndarray] = []    # 3 bools
        self.force: list[np.ndarray] = []     # applied force and torque
        self.pos: list[np.ndarray] = []
        self.ang: list[float] = []
        self.vel: list[np.ndarray] = []       # (vx, vy, omega)
        self.bonds = BondSet.empty() if bonds is None else bonds
        self.n_steps = int(n_steps)

    def __len__(self) -> int:
        return len(self.kind)

    def add(self, kind, shape, mass, inertia, material, driven, pos, ang, vel) -> int:
        self.kind.append(kind)
        self.shape.append(shape)
        self.mass.append(np.array([mass, mass, inertia]))
        self.material.append(material)
        self.driven.append(np.asarray(driven, bool))
        self.force.append(np.zeros(3))
        self.pos.append(pos)
        self.ang.append(ang)
        self.vel.append(vel)
        return len(self.kind) - 1

    @classmethod
    def of(cls, engine: Engine, bonds: BondSet) -> Staging:
        """The staging an engine was built from, with its current state (the bonds'
        given, their last states up to date): what adding a body starts from."""
        b, s = engine.bodies, engine.shapes
        out = cls(n_steps=int(engine.istate[L.S_STEP]), bonds=bonds)
        for k in range(len(b.kind)):
            if b.kind[k] == KIND_POLYGON:
                first = b.vstart[k]
                shape = s.verts[first:first + b.vcount[k]].copy()
            else:
                shape = float(b.radius[k])
            out.add(int(b.kind[k]), shape, 0.0, 0.0, int(b.material[k]), b.invm[k] == 0.0,
                    b.pos[k].copy(), float(b.ang[k]), b.vel[k].copy())
            out.mass[k] = b.mass[k].copy()
            out.force[k] = b.force[k].copy()
        return out

    def build(self, fparams, iparams, mu, e, gravity, alert, skin, seed) -> Engine:
        """The engine of these bodies (the scene's parameters ``fparams``, ``iparams`` and
        material tables ``mu``, ``e`` are taken as they are, not copied; the alert
        distance and skin, None for the defaults, are resolved here into ``fparams``),
        with a fresh pair list and contact rows, and the bonds of :func:`build_bonds`."""
        n = len(self.kind)
        if n == 0:
            raise ValueError("scene: add at least one body before stepping")
        kind = np.array(self.kind, dtype=np.int64)
        mass = np.array(self.mass).reshape(n, 3)
        driven = np.array(self.driven).reshape(n, 3)
        force = np.array(self.force).reshape(n, 3)
        invm, fext, is_fixed = motion_arrays(mass, driven, force, gravity)
        vcount = np.zeros(n, np.int64)
        radius = np.zeros(n)
        verts = []
        for b in range(n):
            if kind[b] == KIND_POLYGON:
                v = self.shape[b]
                vcount[b] = len(v)
                radius[b] = np.hypot(v[:, 0], v[:, 1]).max()
                verts.append(v)
            else:
                radius[b] = self.shape[b]
        vstart = np.concatenate(([0], np.cumsum(vcount)[:-1])).astype(np.int64)
        verts = np.concatenate(verts) if verts else np.zeros((1, 2))
        normals = np.concatenate([edge_normals(self.shape[b]) for b in range(n)
                                  if kind[b] == KIND_POLYGON]) if vcount.sum() else np.zeros((1, 2))
        is_large = radius > LARGE_BODY_FACTOR * np.median(radius)
        free = ~is_fixed
        counted = np.flatnonzero(free) if np.any(free) else np.arange(n)
        eq_diam = 2.0 * float(np.mean([math.sqrt(area_of(self.shape[b]) / math.pi)
                                       for b in counted]))
        fparams[L.P_ALERT] = alert if alert is not None else DEFAULT_ALERT_FACTOR * eq_diam
        fparams[L.P_SKIN] = skin if skin is not None else DEFAULT_SKIN_FACTOR * eq_diam
        bodies = Bodies(pos=np.array(self.pos).reshape(n, 2),
                        ang=np.array(self.ang, dtype=float),
                        vel=np.array(self.vel).reshape(n, 3), invm=invm, fext=fext,
                        radius=radius, kind=kind, vstart=vstart, vcount=vcount,
                        material=np.array(self.material, dtype=np.int64), is_large=is_large,
                        is_fixed=is_fixed, reaction=np.zeros((n, 3)), mass=mass, force=force)
        shapes = Shapes(verts=verts, normals=normals, wverts=np.zeros_like(verts),
                        wnormals=np.zeros_like(normals), wstamp=np.full(n, -1, np.int64))
        cap = PAIRS_PER_BODY * n + 16
        istate = np.zeros(L.N_INT_STATE, np.int64)
        istate[L.S_NPAIRS] = -1  # forces a first build
        istate[L.S_RNG] = seed * 2654435761 + 12345
        istate[L.S_STEP] = self.n_steps
        engine = Engine(
            bodies=bodies, shapes=shapes, pairs=empty_pairs(cap, n),
            contacts=empty_contacts(2 * cap), bonds=None, mu=mu, e=e, fparams=fparams,
            iparams=iparams, istate=istate, pos_m=np.zeros((n, 2)), ang_m=np.zeros(n))
        return build_bonds(engine, self.bonds)


def build_bonds(engine: Engine, bonds: BondSet) -> Engine:
    """The engine with the cohesive interactions ``bonds`` (its ``Bonds`` rebuilt), the
    damping treatment left to choose (``iparams[I_IMPLICIT_DAMPING] = DAMPING_TO_CHOOSE``
    when there are interactions; ``Scene`` chooses it before the next step, once for
    any number of bonds added) and the step they are built at recorded
    (``istate[S_BONDS_BUILT]``: their last states are those stored until a step is
    taken)."""
    invm = engine.bodies.invm
    engine.iparams[L.I_IMPLICIT_DAMPING] = L.DAMPING_TO_CHOOSE if len(bonds) else 0
    engine.istate[L.S_DAMP_DIRTY] = 0
    engine.istate[L.S_BONDS_BUILT] = engine.istate[L.S_STEP]
    return engine._replace(bonds=bonds.arrays(len(invm), invm))
