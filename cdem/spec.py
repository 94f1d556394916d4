"""Experiment specs: the YAML a run is configured by, validated with pydantic.

``load_spec(path, overrides)`` is the one entry point: it reads the YAML, applies
dotted ``--set key=value`` overrides, validates, and raises :class:`SpecError`
with one line per problem, formatted ``path.to.key: message (got value)``.

All quantities are dimensionless (docs/model.md section 1): lengths in mean
equivalent diameters ``d``, masses in mean particle masses ``m``, stresses in
units of the paste's Young's modulus ``E_mu``, times in ``t0 = sqrt(m / (E_mu d))``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from collections.abc import Hashable, Iterable, Mapping
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from cdem.engine.laws.cohesion import COHESION_PARAMETERS as _COHESION
from cdem.engine.laws.cohesion import CohesionParams
from cdem.engine.laws.contact import CONTACT_PARAMETERS as _CONTACT
from cdem.engine.laws.contact import RECOVERY_PARAMETERS as _RECOVERY
from cdem.engine.laws.contact import ContactParams
from cdem.errors import SpecError
from cdem.units import Units, UnitsSpec, to_model_units

__all__ = [
    "CohesionSpec",
    "CompressionSpec",
    "PackingSpec",
    "ContactSpec",
    "ExperimentSpec",
    "SolverSpec",
    "SpecError",
    "config_hash",
    "load_spec",
    "read_yaml_mapping",
    "resolved_yaml",
]


# The error budget of solver.dt: auto when none is given [-].
DEFAULT_ERROR_BUDGET = 0.01

# strict: no silent str -> number or bool -> number coercion; int is still accepted as float.
_MODEL_CONFIG = ConfigDict(extra="forbid", strict=True)


# Three dimensions (docs/model.md section 11): the 3D shapes `cdem pack` builds
# (cdem.prep.packing3d.GRAIN_SHAPES_3D; a test keeps them equal), and the densest random
# packing of each, beyond which a target is refused at once: spheres' random close
# packing (cdem.prep.packing3d.SPHERE_JAMMING), the regular solids' maximally random
# jammed fractions in frictionless simulations (Jiao and Torquato, Phys. Rev. E 84,
# 041309, 2011, equal grains: about 0.763, 0.770, 0.697, 0.716, 0.707), rounded down, and
# for random convex polyhedra the spheres' (a hull of many points on a sphere nears one).
# The press refuses a target it cannot reach below these, with the fraction it reached
# (docs/model.md 11.2).
# ``random_convex`` is a polygon in 2D and a polyhedron in 3D.
SHAPES_3D = ("sphere", "tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron",
             "random_convex")
JAMMING_3D = {"sphere": 0.64, "tetrahedron": 0.76, "cube": 0.77, "octahedron": 0.69,
              "dodecahedron": 0.71, "icosahedron": 0.70, "random_convex": 0.64}
# packing.phi's default in 3D (the 3D study's, docs/study-3d.md).
PHI_3D = 0.56
# The 3D law has three cohesion points per pair (docs/model.md section 11.1).
N_PTS_3D = 3


class SolverSpec(BaseModel):
    """Time stepping and contact solver (docs/model.md sections 3 and 4)."""

    model_config = _MODEL_CONFIG

    dt: float | Literal["auto"] = Field(
        0.1, json_schema_extra={"allowed": "> 0, or auto"},
        description="time step [t0]; auto: the largest step whose error on E_M and the "
        "peak stress stays within error_budget (cdem.stability.auto_step; it sets tol too)")
    error_budget: float | None = Field(
        None, gt=0, le=0.1, allow_inf_nan=False,
        description="with dt: auto, the relative error allowed on E_M and the peak stress; "
        f"null: {DEFAULT_ERROR_BUDGET} (refused beside a fixed dt, which it could not "
        "change) [-]")
    theta: float = Field(0.5, ge=0.5, le=1, description="Moreau-Jean theta [-]")
    tol: float = Field(
        1.666e-4,
        gt=0,
        allow_inf_nan=False,
        description="Gauss-Seidel relative impulse-change tolerance (Quad norm) [-]",
    )
    max_iter: int = Field(200, ge=1, description="Gauss-Seidel iterations per step, at most")
    alert_distance: float = Field(
        0.05,
        ge=0,
        allow_inf_nan=False,
        description="gap below which a pair is a contact candidate [d]",
    )
    recovery_speed: float = _RECOVERY["recovery_speed"].field()
    recovery_rate: float = _RECOVERY["recovery_rate"].field()
    steps_per_chunk: int = Field(
        1000, ge=1, description="steps run in compiled code between Python callbacks"
    )
    seed: int = Field(0, ge=0, description="seed of the Gauss-Seidel contact order")
    watch_distance: float | None = Field(
        1e-4,
        ge=0,
        allow_inf_nan=False,
        description=(
            "contact points farther apart than this (and within alert_distance) enter the "
            "contact solve only if the solved velocities could close them in the step, "
            "checked every step [d]; null = every point within alert_distance is solved"
        ),
    )
    relaxation: float = Field(
        1.0,
        gt=0,
        lt=2,
        allow_inf_nan=False,
        description=(
            "relaxation of each Gauss-Seidel local update: 1 = plain Gauss-Seidel, "
            "< 1 under-, > 1 over-relaxation (projected on the friction cone) [-]"
        ),
    )

    @field_validator("dt", mode="before")
    @classmethod
    def _step_or_auto(cls, value: Any) -> Any:
        if value == "auto":
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError("must be a number or auto")
        if value != value or value in (float("inf"), -float("inf")):
            raise ValueError("must be a finite number or auto")
        if value <= 0:
            raise ValueError("must be > 0 or auto")
        return value

    @field_validator("error_budget")
    @classmethod
    def _budget_with_auto(cls, value: float | None, info) -> float | None:
        # A budget is what dt: auto meets; beside a fixed step it would be ignored.
        dt = info.data.get("dt")
        if value is not None and dt is not None and dt != "auto":
            raise ValueError(f"takes effect only with solver.dt: auto (solver.dt is {dt}): "
                             "set dt: auto or leave the budget out")
        return value


class ContactSpec(BaseModel):
    """Unilateral contact with Coulomb friction (docs/model.md section 4)."""

    model_config = _MODEL_CONFIG

    mu_pp: float = _CONTACT["mu"].field(0.3, "particle/particle friction")
    mu_pw: float = _CONTACT["mu"].field(0.5, "particle/wall friction")
    e_pp: float = _CONTACT["e"].field(0.0, "particle/particle normal restitution")
    e_pw: float = _CONTACT["e"].field(0.0, "particle/wall normal restitution")

    @property
    def grain_grain(self) -> ContactParams:
        """The law between two grains."""
        return ContactParams(mu=self.mu_pp, e=self.e_pp)

    @property
    def grain_wall(self) -> ContactParams:
        """The law between a grain and a wall or platen."""
        return ContactParams(mu=self.mu_pw, e=self.e_pw)


class CohesionSpec(BaseModel):
    """Cohesive paste and the cohesive network (docs/model.md sections 5 and 6).

    ``sigma_r_t`` left out (``None``) means the paper's choice
    ``sigma_r / (2 (1 + nu))``, which makes the tension and shear thresholds equal;
    :attr:`shear_strength` is the value either way. ``z`` left out means the full
    (filtered) Delaunay network.
    """

    model_config = _MODEL_CONFIG

    E: float = _COHESION["E"].field()
    nu: float = _COHESION["nu"].field()
    sigma_r: float = _COHESION["sigma_r"].field()
    sigma_r_t: float | None = _COHESION["sigma_r_t"].field()
    R_over_r: float = _COHESION["R_over_r"].field()
    z: float | None = Field(
        None,
        ge=0,
        allow_inf_nan=False,
        description="target mean coordination 2 n_pairs / N [-]; null: the full network",
    )
    section: Literal["diameter", "voronoi", "radius", "edge"] = Field(
        "diameter", validate_default=True,
        description="paste section per interaction: 2 min(r_i, r_j) / n_pts (diameter: "
        "independent of l0 and of R, the paper's phi and R/r studies, docs/packing.md), "
        "2 R / n_pts (radius; the same at R/r = 1), the clipped Voronoi edge of the "
        "centres / n_pts (voronoi), or a voronoi rock's shared cell edge / n_pts (edge; "
        "the default with packing.shape voronoi)",
    )
    damping_ratio: float = _COHESION["damping_ratio"].field()
    displacement: Literal["objective", "paper"] = Field(
        "paper",
        description="relative displacement: the paper's (Delta = d - l0 n0, the law its "
        "results were computed with; the default since issue 24, docs/model-choices.md "
        "section 2) or co-rotational (objective: a rigid rotation strains nothing)",
    )
    damping_treatment: Literal["auto", "explicit", "implicit"] = Field(
        "auto",
        description="dashpots: explicit, implicit in each body's own coefficient, or auto "
        "(explicit within its predicted stable step, else implicit; docs/engine.md)",
    )
    # 1 or 2 in 2D (the law's Bound), 3 in 3D (set by dimension 3): the per-dimension
    # rule is ExperimentSpec's.
    n_pts: int = Field(_COHESION["n_pts"].default, ge=1, le=N_PTS_3D,
                       description="cohesive interactions per pair: 1 or 2 in 2D, 3 in 3D "
                       "(its default there)")
    max_bond_length_factor: float = Field(
        2.5,
        gt=0,
        allow_inf_nan=False,
        description="sliver_rule length: longest pair in units of r_i + r_j [-]",
    )
    sliver_rule: Literal["mirror", "length", "none"] = Field(
        "mirror",
        description="hull-sliver filter of the Delaunay network (cdem.prep.network)",
    )

    @field_validator("section")
    @classmethod
    def _section_with_points(cls, value: str, info) -> str:
        # radius: S = 2 R / n_pts, no paste at all at R = 0 (a sample packed with another
        # R_over_r would otherwise compress with zero-stiffness bonds)
        if value == "radius" and info.data.get("R_over_r") == 0:
            raise ValueError("must be diameter or voronoi when R_over_r is 0 (radius takes "
                             "S = 2 R / n_pts, which is then 0)")
        return value

    @property
    def params(self) -> CohesionParams:
        """The bonds' constants of this section, as the law takes them."""
        return CohesionParams(E=self.E, nu=self.nu, sigma_r=self.sigma_r,
                              sigma_r_t=self.sigma_r_t, R_over_r=self.R_over_r,
                              damping_ratio=self.damping_ratio,
                              # 3D: the law places its own three points (Scene3D takes the
                              # 2D default as "unset")
                              n_pts=self.n_pts if self.n_pts < N_PTS_3D
                              else _COHESION["n_pts"].default)

    @property
    def shear_strength(self) -> float:
        """``sigma_r_t`` [E_mu], the paper's ``sigma_r / (2 (1 + nu))`` when not given."""
        return self.params.shear_strength


SHAPES = {"disc": 0, "triangle": 3, "square": 4, "pentagon": 5, "hexagon": 6}
# Shapes a mixture's entries may take (every deposited shape).
MIXABLE = ("disc", "triangle", "square", "pentagon", "hexagon", "polygon", "random_convex")
# Highest grain fraction [-] of a deposited sample (cdem.prep.packing.PHI_REACH), and the
# range of a voronoi rock's (cdem.prep.tessellation.PHI_RANGE): written here too so that
# the spec refuses a target beyond them before anything runs (a test keeps them equal).
PHI_REACH = 0.90
VORONOI_PHI_RANGE = (0.5, 0.995)
# Keys added to the packing section after the run ids of the paper's studies were made:
# left at their default (None), they are out of config_hash and packing_key, so those ids
# and the samples they name stay the same.
NEW_PACKING_KEYS = ("elongation", "mixture", "cell_gap")


def _refuse(model: str, loc: tuple, message: str, value: Any) -> ValidationError:
    """A one-line error at ``loc`` inside the model, for the checks that read several
    keys (model validators); :func:`error_line` prints ``loc: message (got value)``."""
    return ValidationError.from_exception_data(model, [InitErrorDetails(
        type=PydanticCustomError("value_error", message), loc=loc, input=value)])


def _elongation_problem(value) -> str | None:
    """What is wrong with an elongation (a number >= 1, or [min, max] with 1 <= min <=
    max), or None."""
    if isinstance(value, list):
        if len(value) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                      for v in value):
            return "must be a number >= 1 or a range [min, max]"
        lo, hi = value
        if not (1.0 <= lo <= hi < float("inf")):
            return "must be a range [min, max] with 1 <= min <= max, finite (the long axis " \
                   "over the short)"
        return None
    if not (1.0 <= value < float("inf")):
        return "must be >= 1 and finite (the long axis over the short)"
    return None


class MixtureEntry(BaseModel):
    """One shape of a mixture (``packing.mixture``): its share of the grains by number,
    and the keys its shape takes."""

    model_config = _MODEL_CONFIG

    shape: Literal["disc", "triangle", "square", "pentagon", "hexagon", "polygon",
                   "random_convex"] = Field(description="grain shape")
    fraction: float = Field(gt=0, le=1, description="share of the grains, by number [-]")
    n_vertices: int | None = Field(None, ge=3, description="with polygon or random_convex")
    elongation: float | list[float] | None = Field(
        None, description="with random_convex: as packing.elongation")

    @model_validator(mode="after")
    def _keys_of_its_shape(self):
        _shape_keys(self, "MixtureEntry", ())
        return self


def _shape_keys(m, model: str, where: tuple) -> None:
    """n_vertices and elongation against the shape (a packing section or a mixture
    entry ``m``)."""
    if m.shape in ("polygon", "random_convex") and m.n_vertices is None:
        raise _refuse(model, (*where, "n_vertices"), f"required when shape is {m.shape}",
                      None)
    if m.n_vertices is not None and m.shape not in ("polygon", "random_convex"):
        raise _refuse(model, (*where, "n_vertices"), "only with shape polygon or "
                      "random_convex (a named shape has its own count)", m.n_vertices)
    if m.elongation is not None:
        if m.shape != "random_convex":
            raise _refuse(model, (*where, "elongation"), "only with shape random_convex",
                          m.elongation)
        problem = _elongation_problem(m.elongation)
        if problem:
            raise _refuse(model, (*where, "elongation"), problem, m.elongation)


class PackingSpec(BaseModel):
    """Sample preparation (docs/model.md section 7), ``cdem pack``.

    ``shape`` is a name of :data:`SHAPES`, ``polygon`` (regular, ``n_vertices``),
    ``random_convex`` (``n_vertices``, ``elongation``), ``mixture`` (``mixture``: a list
    of shapes with fractions) or ``voronoi`` (a shrunk Laguerre tessellation, built in
    its box: docs/model.md section 7.2); diameters (of the discs the grains are drawn
    in) are uniform in ``size_range`` [d].
    """

    model_config = _MODEL_CONFIG

    n_particles: int = Field(500, ge=2, description="number of grains")
    shape: Literal["disc", "triangle", "square", "pentagon", "hexagon", "polygon",
                   "random_convex", "mixture", "voronoi", "sphere", "tetrahedron", "cube",
                   "octahedron", "dodecahedron", "icosahedron"] = Field(
        "pentagon", description="grain shape; polygon: regular with n_vertices; "
        "random_convex: a seeded random convex polygon of n_vertices vertices and "
        "elongation; mixture: the shapes of mixture; voronoi: the cells of a Laguerre "
        "tessellation of the box shrunk by a gap (docs/packing.md, Grain shapes); with "
        "dimension 3: sphere, a Platonic solid (tetrahedron, cube, octahedron, "
        "dodecahedron, icosahedron) inscribed in the sphere of the grain's diameter in a "
        "random orientation, or random_convex (the hull of n_vertices >= 4 random points "
        "on that sphere)")
    n_vertices: int | None = Field(
        None, ge=3, description="vertices when shape is polygon or random_convex")
    size_range: list[float] = Field(
        [0.5, 1.5],
        description="disc diameters, uniform in [min, max] x D; D makes the grains' mean "
        "equivalent diameter 1 (the circumscribed discs of the grains; a voronoi rock's "
        "generator discs, its cells' sizes) [-]")
    orientation: Literal["same", "random", "aligned"] = Field(
        "same", description="grain orientations: same (all at pi/2), random, or aligned "
        "(random_convex: the long axes horizontal, across the load)")
    phi: float | None = Field(0.84, gt=0, lt=1, description="target solid fraction, on the "
                              "basis phi_basis names (docs/model.md section 7.1); null only "
                              "for a voronoi rock whose cell_gap sets it [-]")
    phi_basis: Literal["grain", "disc"] = Field(
        "disc", description="area phi counts: disc (the deposited discs' area, the polygons' "
        "circumscribed discs: grain phi = phi x the grains' share of their discs; the "
        "reading that reproduces the paper, docs/packing.md) or grain (the grains' area "
        "over the box's; a voronoi rock's only basis, its default)")
    aspect_ratio: float = Field(1.2, gt=0, allow_inf_nan=False, description="H / W [-]")
    wall_speed: float = Field(5e-3, gt=0, allow_inf_nan=False, description="V [d / t0]")
    mix_every: int = Field(2000, ge=1, description="compression steps between mixings")
    mix_steps: int = Field(200, ge=0, description="steps of each elastic mixing phase")
    smooth_depth: float = Field(0.2, ge=0, allow_inf_nan=False,
                                description="grains crossing the lines this far inside the top and "
                                "bottom walls are clipped flat there [d]")
    friction: float = Field(
        0.0, ge=0, allow_inf_nan=False,
        description="Coulomb coefficient in the compression phase [-]")
    deposit_mu_pp: float = Field(0.3, ge=0, allow_inf_nan=False,
                                 description="grain/grain friction of the deposition [-]")
    deposit_mu_pw: float = Field(0.5, ge=0, allow_inf_nan=False,
                                 description="grain/wall friction of the deposition [-]")
    tol: float = Field(1e-3, gt=0, allow_inf_nan=False,
                       description="Gauss-Seidel tolerance while packing [-]")
    max_iter: int = Field(50, ge=1, description="Gauss-Seidel iterations per step while packing")
    dt: float | None = Field(
        None,
        gt=0,
        allow_inf_nan=False,
        description=(
            "time step while packing [t0]; null = solver.dt (set it so that a sweep over "
            "solver.dt compresses one sample)"
        ),
    )
    final_mix: bool = Field(
        True, description="a last mixing phase just before the target box: grains left "
        "apart, not pressed together by the walls (see docs/packing.md)")
    final_mix_steps: int | None = Field(
        3000, ge=1, description="steps of the final mixing phase; null: mix_steps")
    final_mix_travel: float = Field(
        75.0, gt=0, allow_inf_nan=False,
        description="distance the grains' random speed carries them in the final mixing "
        "phase, at most final_mix_steps dt times the speed limit alert_distance / (2 dt) "
        "(long enough to spread the deposit's loose top through the box; docs/packing.md) "
        "[d]")
    press_layer: float = Field(
        1.0, ge=0, allow_inf_nan=False,
        description="the press: after the last mixing the platens alone close the box, "
        "sweeping a jammed layer this thick onto each, so the smoothing cuts a flat face "
        "of many grains (travel press_layer (0.84 - phi) / phi each); 0: no press; 1 d "
        "since issue 24: a thicker crust left the sample weak under it, docs/packing.md [d]")
    elongation: float | list[float] | None = Field(
        None, json_schema_extra={"allowed": ">= 1, or [min, max] with 1 <= min <= max, or "
                                 "null"},
        description="random_convex: the grains' elongation, the aspect ratio of each "
        "grain's equivalent inertia ellipse, a number or uniform in [min, max]; null: 1 "
        "[-]")
    mixture: list[MixtureEntry] | None = Field(
        None, json_schema_extra={"allowed": "a list of {shape, fraction, n_vertices, "
                                 "elongation}, or null"},
        description="with shape mixture: the shapes (any but mixture and voronoi), each "
        "with its fraction of the grains by number (> 0, summing to 1) and its "
        "n_vertices (polygon, random_convex) and elongation (random_convex); the grains are "
        "deposited themselves")
    cell_gap: float | None = Field(
        None, gt=0, allow_inf_nan=False,
        description="voronoi: the gap between neighbouring cells [d] (each shared edge "
        "moves inward by half of it), which sets phi; null: the gap that gives phi")

    @field_validator("size_range")
    @classmethod
    def _increasing(cls, value: list[float]) -> list[float]:
        if len(value) != 2 or not (0 < value[0] < value[1] and value[1] < float("inf")):
            raise ValueError("must be two increasing finite sizes > 0")
        return value

    @model_validator(mode="before")
    @classmethod
    def _voronoi_defaults(cls, data: Any) -> Any:
        # A voronoi rock has no disc basis, and its cell_gap (when given) sets phi: the
        # defaults follow (phi_basis grain; phi null), so the resolved spec says so.
        if isinstance(data, Mapping) and data.get("shape") == "voronoi":
            data = dict(data)
            data.setdefault("phi_basis", "grain")
            if data.get("cell_gap") is not None and "phi" not in data:
                data["phi"] = None
        return data

    @model_validator(mode="after")
    def _keys_of_the_shape(self):
        name = "PackingSpec"
        if self.shape != "mixture":
            _shape_keys(self, name, ())
        if self.shape == "mixture":
            if self.mixture is None:
                raise _refuse(name, ("mixture",), "required when shape is mixture", None)
            for key in ("n_vertices", "elongation"):
                if getattr(self, key) is not None:
                    raise _refuse(name, (key,), "set per entry of packing.mixture",
                                  getattr(self, key))
            total = sum(e.fraction for e in self.mixture)
            if abs(total - 1.0) > 1e-9:
                raise _refuse(name, ("mixture",), f"the fractions must sum to 1 (they sum "
                              f"to {total:.6g})", [e.fraction for e in self.mixture])
        elif self.mixture is not None:
            raise _refuse(name, ("mixture",), "only with shape mixture", "[...]")
        if self.cell_gap is not None and self.shape != "voronoi":
            raise _refuse(name, ("cell_gap",), "only with shape voronoi", self.cell_gap)
        if self.orientation == "aligned" and not (self.shape == "random_convex" or (
                self.shape == "mixture" and any(e.shape == "random_convex"
                                                for e in self.mixture))):
            raise _refuse(name, ("orientation",), "aligned turns the long axes of elongated "
                          "grains: needs shape random_convex (or a mixture with it)",
                          self.orientation)
        if self.shape == "voronoi":
            if self.phi_basis == "disc":
                raise _refuse(name, ("phi_basis",), "a voronoi rock's cells were never "
                              "discs: its phi counts the grains (grain)", "disc")
            if self.phi is not None and self.cell_gap is not None:
                raise _refuse(name, ("cell_gap",), "sets the solid fraction itself: give "
                              "packing.cell_gap or packing.phi, not both", self.cell_gap)
            lo, hi = VORONOI_PHI_RANGE
            if self.phi is not None and not lo <= self.phi <= hi:
                raise _refuse(name, ("phi",), f"beyond a voronoi rock's reach: must be "
                              f"between {lo} and {hi}", self.phi)
        elif self.phi is None:
            raise _refuse(name, ("phi",), "must be a number (null only for a voronoi rock "
                          "whose cell_gap sets it)", None)
        elif self.shape in SHAPES or self.shape == "polygon":
            nv = SHAPES.get(self.shape, self.n_vertices)
            share = 1.0 if nv == 0 else nv * math.sin(2.0 * math.pi / nv) / (2.0 * math.pi)
            grain = self.phi * share if self.phi_basis == "disc" else self.phi
            if grain > PHI_REACH:
                raise _refuse(name, ("phi",), f"a grain fraction of {grain:.4f} is beyond the "
                              f"reach of deposited grains ({PHI_REACH}; denser: shape "
                              "voronoi)", self.phi)
        elif self.shape in SHAPES_3D and self.shape != "random_convex":
            pass  # a 3D shape: its reach is checked with the dimension (ExperimentSpec)
        elif self.phi_basis == "grain" and self.phi > PHI_REACH:
            raise _refuse(name, ("phi",), f"beyond the reach of deposited grains "
                          f"({PHI_REACH}; denser: shape voronoi)", self.phi)
        return self


class CompressionSpec(BaseModel):
    """Uniaxial compression (docs/model.md section 8), ``cdem compress``."""

    model_config = _MODEL_CONFIG

    velocity: float = Field(2e-5, gt=0, allow_inf_nan=False,
                            description="speed V_c of the top platen, driven down [d/t0]")
    ramp_time: float = Field(
        0.0, ge=0, allow_inf_nan=False, description="time over which the top platen's speed "
        "rises linearly from 0 to velocity (rounded up to whole steps); 0: full speed from "
        "the first step, as the paper [t0]")
    eps_max: float = Field(0.01, gt=0, lt=1, description="axial strain to stop at [-]")
    stop_fraction: float = Field(
        0.3, ge=0, lt=1, description="after the peak, stop once the stress falls below this "
        "fraction of the peak; 0: run to eps_max [-]")
    record_every: int = Field(100, ge=1, description="steps between recorded rows")
    snapshot_every: int = Field(5000, ge=1, description="steps between snapshots")
    checkpoint_every: int = Field(20000, ge=1, description="steps between checkpoints")
    max_steps: int = Field(1_000_000, ge=1, description="hard step limit")


_NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
# A name becomes a path component (runs/<name>, sweep run directories): at most this long.
MAX_NAME = 100


class ExperimentSpec(BaseModel):
    """A whole experiment: the top level of a config file.

    ``cohesion`` left out (``None``) means a cohesionless sample; ``packing`` and
    ``compression`` left out mean that part is not configured.
    """

    model_config = _MODEL_CONFIG

    name: str = Field("run", description="run name; the default output is runs/<name>")
    dimension: Literal[2, 3] = Field(
        2, description="2: polygons and discs in the plane; 3: spheres (and, to come, "
        "polyhedra) in a square prism (docs/model.md section 11)")
    seed: int = Field(1, ge=0, description="seed of the sample preparation")
    solver: SolverSpec = Field(default_factory=SolverSpec)
    contact: ContactSpec = Field(default_factory=ContactSpec)
    packing: PackingSpec | None = None
    cohesion: CohesionSpec | None = None
    compression: CompressionSpec | None = None
    # The physical units the file was written in (a units section, cdem.units), not a
    # field: the spec and its hash are those of the same config in model units.
    _units: Units | None = PrivateAttr(default=None)

    @property
    def units(self) -> Units | None:
        """The file's physical units (:class:`cdem.units.Units`), None for a config in
        model units."""
        return self._units

    @field_validator("name")
    @classmethod
    def _directory_safe(cls, name: str) -> str:
        if len(name) > MAX_NAME:
            raise ValueError(f"must be at most {MAX_NAME} characters (it names runs/<name>)")
        if not _NAME_PATTERN.fullmatch(name):
            raise ValueError("must be a directory name: letters, digits, '.', '_', '-'")
        return name

    @field_validator("solver", "contact", mode="before")
    @classmethod
    def _empty_section_means_defaults(cls, section: Any) -> Any:
        # A YAML section whose keys are all commented out loads as null.
        return {} if section is None else section

    @model_validator(mode="before")
    @classmethod
    def _edge_section_for_voronoi(cls, data: Any) -> Any:
        # A voronoi rock's natural paste section is its cells' shared edge (edge).
        if isinstance(data, Mapping):
            packing, cohesion = data.get("packing"), data.get("cohesion")
            if (isinstance(packing, Mapping) and packing.get("shape") == "voronoi"
                    and isinstance(cohesion, Mapping) and "section" not in cohesion):
                data = {**data, "cohesion": {**cohesion, "section": "edge"}}
        return data

    @model_validator(mode="before")
    @classmethod
    def _defaults_of_3d(cls, data: Any) -> Any:
        # In 3D a bonded pair has three cohesion points (n_pts 3), and the packing's
        # shape and phi default to spheres at PHI_3D (2D's pentagons at 0.84 do not exist
        # there); the resolved spec shows them.
        if isinstance(data, Mapping) and data.get("dimension") == 3:
            cohesion = data.get("cohesion")
            if isinstance(cohesion, Mapping) and "n_pts" not in cohesion:
                data = {**data, "cohesion": {**cohesion, "n_pts": N_PTS_3D}}
            packing = data.get("packing")
            if isinstance(packing, Mapping):
                packing = dict(packing)
                packing.setdefault("shape", "sphere")
                packing.setdefault("phi", PHI_3D)
                data = {**data, "packing": packing}
        return data

    @model_validator(mode="after")
    def _shape_of_the_dimension(self):
        name = "ExperimentSpec"
        p = self.packing
        shapes3 = ", ".join(SHAPES_3D)
        if self.dimension == 2:
            if self.cohesion is not None and not _COHESION["n_pts"].allows(self.cohesion.n_pts):
                raise _refuse(name, ("cohesion", "n_pts"), "1 or 2 in 2D (3 is the 3D law's: "
                              "dimension 3)", self.cohesion.n_pts)
            if p is not None and p.shape in SHAPES_3D and p.shape != "random_convex":
                raise _refuse(name, ("packing", "shape"), f"{p.shape} is a 3D shape: set "
                              "dimension: 3 (or a 2D shape with dimension 2)", p.shape)
            return self
        if p is not None:
            if p.shape not in SHAPES_3D:
                raise _refuse(name, ("packing", "shape"), f"{p.shape} is a 2D shape; with "
                              f"dimension 3 use one of {shapes3}", p.shape)
            reach = JAMMING_3D[p.shape]
            if p.phi is not None and p.phi > reach:
                raise _refuse(name, ("packing", "phi"), f"beyond the 3D jamming fraction of "
                              f"{p.shape} grains ({reach})", p.phi)
            if p.shape == "random_convex" and p.n_vertices is not None and p.n_vertices < 4:
                raise _refuse(name, ("packing", "n_vertices"), "a polyhedron has at least 4 "
                              "vertices", p.n_vertices)
            for key in ("orientation", "phi_basis", "elongation"):
                default = PackingSpec.model_fields[key].default
                if getattr(p, key) != default and key in p.model_fields_set:
                    raise _refuse(name, ("packing", key), f"has no meaning for "
                                  f"{p.shape} grains in 3D", getattr(p, key))
        if self.cohesion is not None:
            if self.cohesion.n_pts != N_PTS_3D:
                raise _refuse(name, ("cohesion", "n_pts"), f"a 3D pair has {N_PTS_3D} "
                              "cohesion points (docs/model.md section 11.1)",
                              self.cohesion.n_pts)
            if self.cohesion.section not in ("diameter", "voronoi", "radius"):
                raise _refuse(name, ("cohesion", "section"), "3D sections: diameter, "
                              "voronoi or radius", self.cohesion.section)
        return self

    @model_validator(mode="after")
    def _section_of_the_shape(self):
        if self.cohesion is None or self.packing is None:
            return self  # (a given sample is checked against its own: cdem.runs)
        voronoi = self.packing.shape == "voronoi"
        if self.cohesion.section == "edge" and not voronoi:
            raise _refuse("ExperimentSpec", ("cohesion", "section"), "edge is the shared "
                          "edge of a voronoi rock's cells: needs packing.shape voronoi", "edge")
        if self.cohesion.section == "voronoi" and voronoi:
            raise _refuse("ExperimentSpec", ("cohesion", "section"), "voronoi is the Voronoi "
                          "edge of a deposited sample's centres; a voronoi rock's cells "
                          "share theirs: edge", "voronoi")
        return self


# --- reference ------------------------------------------------------------------------------


def _constraint_text(field) -> str:
    """The allowed values of a field: its literal choices, its bounds, null (or what
    its ``json_schema_extra["allowed"]`` says, for a field a validator checks)."""
    import typing

    if isinstance(field.json_schema_extra, dict) and "allowed" in field.json_schema_extra:
        return str(field.json_schema_extra["allowed"])

    parts = []
    args = typing.get_args(field.annotation)
    literal = [a for a in (args or (field.annotation,)) if typing.get_origin(a) is Literal]
    if typing.get_origin(field.annotation) is Literal:
        literal = [field.annotation]
    for lit in literal:
        parts.append(" / ".join(str(v) for v in typing.get_args(lit)))
    for m in field.metadata:
        for name, sign in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            if getattr(m, name, None) is not None:
                parts.append(f"{sign} {getattr(m, name)}")
    if type(None) in args:
        parts.append("or null")
    return ", ".join(parts)


def reference_markdown() -> str:
    """docs/config.md: every section and key of a config, its default, allowed values
    and meaning (``scripts/config_reference.py`` writes it)."""
    lines = ["# Config keys", "",
             "Every key of an experiment spec (the YAML given to `cdem pack`, `cdem compress`",
             "and, as `base`, to `cdem sweep`), by section. Written by",
             "`python scripts/config_reference.py` from `cdem/spec.py`; a test keeps it",
             "current. Units (README, *Units*): lengths in d, times in t0, stresses in E_mu;",
             "`[-]` dimensionless. A key left out takes its default; unknown keys and values",
             "outside the allowed ones are refused with one line naming them.", ""]
    sections = []
    top = []
    for name, field in ExperimentSpec.model_fields.items():
        model = next((a for a in (field.annotation, *getattr(field.annotation, "__args__", ()))
                      if isinstance(a, type) and issubclass(a, BaseModel)), None)
        if model is None:
            top.append((name, field))
        else:
            sections.append((name, model, field))

    def table(fields):
        out = ["| key | default | allowed | meaning |", "| --- | --- | --- | --- |"]
        for key, f in fields:
            default = ("required" if f.is_required()
                       else f.get_default(call_default_factory=True))
            default = "null" if default is None else str(default).lower() if isinstance(
                default, bool) else default
            text = (f.description or "").replace("|", "/")
            out.append(f"| `{key}` | `{default}` | {_constraint_text(f)} | {text} |")
        return out

    lines += ["## Top level", ""] + table(top) + [""]
    for name, model, field in sections:
        optional = type(None) in getattr(field.annotation, "__args__", ())
        doc = " ".join((model.__doc__ or "").split("\n\n")[0].split())
        lines += [f"## `{name}`", "", doc + (" The section may be left out." if optional
                                              else ""), ""]
        lines += table(model.model_fields.items()) + [""]
    lines += ["## `units`", "",
              " ".join((UnitsSpec.__doc__ or "").split()) + " The section may be left out "
              "(the file is then in model units); it is converted at load and is not part "
              "of the resolved spec or its hash. The 2D sample reads as a slab one d thick "
              "in plane stress (cdem/units.py).", ""]
    lines += table(UnitsSpec.model_fields.items()) + [""]
    return "\n".join(lines)


# --- YAML -----------------------------------------------------------------------------------


# Limits of what a spec's YAML may hold: its size, and the nodes it composes to (an
# alias counts as the nodes it stands for, so a 468-byte alias bomb is refused at once).
MAX_YAML_BYTES = 1_000_000
MAX_YAML_NODES = 100_000


class _SpecLoader(yaml.SafeLoader):
    """Safe loader that refuses duplicate keys, reads ``1e-3`` as a float (YAML 1.2),
    and refuses documents of more than :data:`MAX_YAML_NODES` nodes, aliases
    expanded."""

    def __init__(self, stream):
        super().__init__(stream)
        self._sizes: dict[int, int] = {}
        self._nodes = 0

    def compose_node(self, parent, index):
        node = super().compose_node(parent, index)
        size = self._sizes.get(id(node))
        if size is None:  # a new node: itself and what it holds (aliases at their size)
            size = 1
            if isinstance(node, yaml.SequenceNode):
                size += sum(self._sizes.get(id(n), 1) for n in node.value)
            elif isinstance(node, yaml.MappingNode):
                size += sum(self._sizes.get(id(k), 1) + self._sizes.get(id(v), 1)
                            for k, v in node.value)
            self._sizes[id(node)] = size
        else:  # an alias of a node already composed
            self._nodes += size
        self._nodes += 1
        if self._nodes > MAX_YAML_NODES or size > MAX_YAML_NODES:
            raise yaml.YAMLError(f"more than {MAX_YAML_NODES} values once aliases are "
                                 "expanded")
        return node

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, Hashable):
                continue  # the base constructor reports unhashable keys
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_FLOAT_EXPONENT = re.compile(r"[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_SpecLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_EXPONENT, list("-+0123456789"))


def _yaml_problem(error: yaml.YAMLError) -> str:
    """One-line description of a YAML error."""
    if isinstance(error, yaml.MarkedYAMLError) and error.problem:
        where = ""
        if error.problem_mark is not None:
            where = f" (line {error.problem_mark.line + 1}, column {error.problem_mark.column + 1})"
        return f"{error.problem}{where}"
    return " ".join(str(error).split())


def _parse_yaml(text: str) -> Any:
    if len(text) > MAX_YAML_BYTES:
        raise yaml.YAMLError(f"larger than {MAX_YAML_BYTES // 1000} kB")
    return yaml.load(text, Loader=_SpecLoader)  # noqa: S506 - _SpecLoader is a SafeLoader


def show_value(value: Any, limit: int = 60) -> str:
    """A value as the user wrote it in YAML, shortened; the work is bounded by ``limit``
    whatever the value (a list of ten million items, or a YAML alias bomb, is not
    written out whole to be cut)."""
    parts: list[str] = []
    budget = [limit + 1]

    def put(text: str) -> bool:
        parts.append(text[: budget[0]])
        budget[0] -= len(text)
        return budget[0] > 0

    def walk(v: Any) -> bool:
        if v is None:
            return put("null")
        if isinstance(v, bool):
            return put("true" if v else "false")
        if isinstance(v, Mapping):
            if not put("{"):
                return False
            for n, (k, item) in enumerate(v.items()):
                if (n and not put(", ")) or not walk(k) or not put(": ") or not walk(item):
                    return False
            return put("}")
        if isinstance(v, (list, tuple)):
            if not put("["):
                return False
            for n, item in enumerate(v):
                if (n and not put(", ")) or not walk(item):
                    return False
            return put("]")
        if isinstance(v, str):
            return put(repr(v[: budget[0] + 2]) if len(v) > budget[0] else repr(v))
        return put(repr(v)[: budget[0] + 1])

    walk(value)
    text = "".join(parts)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _bound(value: Any) -> str:
    # 0 not 0.0: pydantic reports float bounds for float fields.
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


_MESSAGES = {
    "extra_forbidden": "unknown key",
    "missing": "required key missing",
    "int_type": "must be an integer",
    "int_parsing": "must be an integer",
    "int_from_float": "must be an integer",
    "float_type": "must be a number",
    "float_parsing": "must be a number",
    "finite_number": "must be a finite number",
    "bool_type": "must be true or false",
    "bool_parsing": "must be true or false",
    "string_type": "must be a string",
    "dict_type": "must be a mapping",
    "model_type": "must be a mapping",
    "model_attributes_type": "must be a mapping",
    "list_type": "must be a list",
}

_BOUNDS = {
    "greater_than": ("gt", ">"),
    "greater_than_equal": ("ge", ">="),
    "less_than": ("lt", "<"),
    "less_than_equal": ("le", "<="),
}


def error_line(error: Mapping[str, Any]) -> str:
    """``path.to.key: message (got value)`` for one pydantic error."""
    # pydantic appends "[key]" to the loc of a dict key error; keep the key path only.
    loc = [str(part) for part in error["loc"] if part != "[key]"]
    where = ".".join(loc) or "spec"
    kind = error["type"]
    if kind in _BOUNDS:
        name, symbol = _BOUNDS[kind]
        message = f"must be {symbol} {_bound(error['ctx'][name])}"
    elif kind in _MESSAGES:
        message = _MESSAGES[kind]
    elif kind == "literal_error":
        expected = error["ctx"]["expected"]
        choices = (re.findall(r"'([^']*)'", expected)
                   or re.findall(r"[^\s,]+", expected.replace(" or ", ", ")))
        message = f"must be one of {', '.join(choices)}"
    elif kind == "value_error":
        message = str(error["ctx"]["error"]) if "ctx" in error else error["msg"]
    else:
        message = error["msg"][:1].lower() + error["msg"][1:]
    if kind == "missing":
        return f"{where}: {message}"
    return f"{where}: {message} (got {show_value(error['input'])})"


# --- loading --------------------------------------------------------------------------------


def apply_override(spec: dict[str, Any], override: str) -> str | None:
    """Apply ``a.b.c=value`` to the nested mapping ``spec`` in place; the problem, if any."""
    key, sep, text = override.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not sep or not key or any(not part for part in parts):
        return f"--set {key or override}: expected key=value (got {override!r})"
    try:
        value = _parse_yaml(text)
    except yaml.YAMLError:
        value = text  # a plain string such as "a: b" is what the user meant
    node = spec
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        elif not isinstance(child, dict):
            prefix = ".".join(parts[: depth + 1])
            return f"--set {key}: {prefix} is not a mapping (got {show_value(child)})"
        node = child
    node[parts[-1]] = value
    return None


def _as_mapping(raw: Any, source: str) -> dict[str, Any]:
    if raw is None:  # an empty file: all defaults
        return {}
    if not isinstance(raw, Mapping):
        raise SpecError([f"{source}: top level must be a mapping (got {show_value(raw)})"])
    return dict(raw)


def read_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """The top-level mapping of a YAML file (empty file: ``{}``), not validated.

    Raises
    ------
    SpecError : the file is missing or unreadable, not YAML, or not a mapping.
    """
    source = str(path)
    try:
        if Path(path).is_file() and Path(path).stat().st_size > MAX_YAML_BYTES:
            raise SpecError([f"{source}: not valid YAML: larger than "
                             f"{MAX_YAML_BYTES // 1000} kB"])
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError([f"{source}: file not found"]) from None
    except IsADirectoryError:
        raise SpecError([f"{source}: is a directory, not a file"]) from None
    except UnicodeDecodeError:
        raise SpecError([f"{source}: not valid YAML: not UTF-8 text"]) from None
    except OSError as error:
        raise SpecError([f"{source}: cannot read ({error.strerror})"]) from None
    try:
        raw = _parse_yaml(text)
    except yaml.YAMLError as error:
        raise SpecError([f"{source}: not valid YAML: {_yaml_problem(error)}"]) from None
    return _as_mapping(raw, source)


def load_spec(
    path: str | Path | None = None,
    overrides: Iterable[str] = (),
    data: Mapping[str, Any] | None = None,
) -> ExperimentSpec:
    """Read, override and validate an experiment spec.

    Parameters
    ----------
    path : YAML file to read; mutually exclusive with ``data``. With neither,
        start from the defaults.
    overrides : dotted ``key=value`` strings (``"solver.dt=0.05"``); the value is
        parsed as YAML, missing intermediate mappings are created.
    data : an already-parsed spec mapping (not modified).

    Raises
    ------
    SpecError : every problem found, one line each.
    """
    if path is not None and data is not None:
        raise TypeError("load_spec takes a path or data, not both")
    if path is not None:
        raw = read_yaml_mapping(path)
    else:
        raw = _as_mapping(copy.deepcopy(data) if data is not None else {}, "spec")

    if isinstance(overrides, str):  # one override, not an iterable of characters
        overrides = [overrides]
    problems = [p for p in (apply_override(raw, o) for o in overrides) if p is not None]
    units, unit_problems = _units_section(raw)
    problems += unit_problems
    try:
        spec = ExperimentSpec.model_validate(raw)
    except ValidationError as error:
        problems.extend(error_line(e) for e in error.errors())
    if problems:
        raise SpecError(problems)
    spec._units = units
    return spec


def _units_section(raw: dict[str, Any]) -> tuple[Units | None, list[str]]:
    """Remove the ``units`` section from ``raw`` and convert the config to model units
    (:func:`cdem.units.to_model_units`); the units and the problems found."""
    if "units" not in raw:
        return None, []
    section = raw.pop("units")
    try:
        model = UnitsSpec.model_validate({} if section is None else section)
    except ValidationError as error:
        return None, [error_line({**e, "loc": ("units", *e["loc"])}) for e in error.errors()]
    return to_model_units(raw, model)


# The packing's step when neither packing.dt nor a number for solver.dt is given.
AUTO_PACKING_DT = 0.1


def packing_dt(spec: ExperimentSpec) -> float:
    """The packing's time step [t0]: ``packing.dt``, or ``solver.dt`` when not given
    (:data:`AUTO_PACKING_DT` when that is ``auto``: the step is chosen for the bonded
    sample, after the packing)."""
    if spec.packing is not None and spec.packing.dt is not None:
        return spec.packing.dt
    return AUTO_PACKING_DT if spec.solver.dt == "auto" else spec.solver.dt


def scene_options(spec: ExperimentSpec, stage: str = "experiment") -> dict:
    """The keyword arguments of :class:`cdem.Scene` for a spec, the one mapping from
    the YAML to the engine.

    ``stage="experiment"``: the ``solver`` and ``cohesion`` sections as written.
    ``stage="packing"``: the packing's own step (:func:`packing_dt`) and contact solve
    (``packing.tol``, ``packing.max_iter``), and the overlap recovery on at up to
    ``PACKING_RECOVERY_OVER_WALL_SPEED`` times the wall speed (the packing is geometry:
    no force law is affected), and the experiment's displacement form: no bond exists
    while packing, so it changes no number, but the packing then steps with the compiled
    loop the compression uses (one compilation for both, not two); the alert distance
    and skin are the caller's."""
    s = spec.solver
    c = spec.cohesion
    common = {"theta": s.theta, "recovery_rate": s.recovery_rate, "seed": s.seed,
              "bond_displacement": c.displacement if c else "objective"}
    if stage == "packing":
        p = spec.packing
        return {**common, "dt": packing_dt(spec), "tol": p.tol, "max_iter": p.max_iter,
                "recovery_speed": max(s.recovery_speed,
                                      PACKING_RECOVERY_OVER_WALL_SPEED * p.wall_speed)}
    if stage != "experiment":
        raise ValueError(f"stage: must be experiment or packing (got {stage!r})")
    return {**common, "dt": s.dt, "tol": s.tol, "max_iter": s.max_iter,
            "alert_distance": s.alert_distance, "recovery_speed": s.recovery_speed,
            "steps_per_chunk": s.steps_per_chunk, "watch_distance": s.watch_distance,
            "relaxation": s.relaxation,
            "bond_damping": c.damping_treatment if c else "auto"}


# Overlap recovery while packing: overlaps are pushed out at up to this multiple of the
# wall speed (scene_options).
PACKING_RECOVERY_OVER_WALL_SPEED = 4.0


# Solver keys the packing reads (its tolerance and iterations are packing.tol, max_iter).
PACKING_SOLVER_KEYS = ("dt", "theta", "alert_distance", "recovery_speed", "recovery_rate",
                       "seed")
# Cohesion keys that change the network itself (the rest are constants of the bonds).
NETWORK_KEYS = ("z", "section", "n_pts", "max_bond_length_factor", "sliver_rule")


def packing_key(spec: ExperimentSpec) -> dict:
    """Everything a packed sample depends on: two specs with equal keys share a sample.

    The ``packing`` section, the seed, the solver settings the packing uses, and the
    cohesion keys that shape the network (not the bond constants, which
    ``cdem compress`` rebuilds from its own spec).
    """
    d = _dump_for_ids(spec)
    cohesion = d.get("cohesion")
    solver = {k: d["solver"][k] for k in PACKING_SOLVER_KEYS}
    packing = d.get("packing")
    if packing is not None:  # the step the packing runs with, wherever it is given
        packing = dict(packing)
        packing.pop("dt", None)
        solver["dt"] = packing_dt(spec)
    # The deposit's friction is packing.deposit_mu_pp/pw: contact is the experiment's own.
    network = None if cohesion is None else {k: cohesion.get(k) for k in NETWORK_KEYS}
    if network is not None and network["section"] == "diameter":
        # The same Delaunay network as radius (only voronoi drops pairs, those with an
        # empty dual edge); the key keeps radius's name, so samples packed before the
        # diameter rule existed are shared.
        network["section"] = "radius"
    if packing is not None and packing["shape"] == "voronoi":
        # A voronoi rock is built without dynamics (no solver setting changes it), and
        # its network is its cells' adjacency whatever the section rule (the sample
        # stores the shared edges for edge): one sample serves every rule.
        solver = None
        if network is not None:
            network["section"] = "tessellation"
            network.pop("sliver_rule", None)
            network.pop("max_bond_length_factor", None)
    return {"packing": packing, "seed": d["seed"], "solver": solver, "network": network}


def _dump_for_ids(spec: ExperimentSpec) -> dict:
    """The spec as JSON data for its ids (:func:`config_hash`, :func:`packing_key`):
    the packing keys of :data:`NEW_PACKING_KEYS` are left out at their default (None),
    and ``compression.ramp_time`` at 0, so every spec written before they existed keeps
    its ids."""
    d = spec.model_dump(mode="json")
    if d.get("dimension") == 2:
        d.pop("dimension")   # added with 3D: a 2D spec keeps its ids
    packing = d.get("packing")
    if packing is not None:
        for key in NEW_PACKING_KEYS:
            if packing.get(key) is None:
                packing.pop(key, None)
    compression = d.get("compression")
    if compression is not None and compression.get("ramp_time") == 0.0:
        compression.pop("ramp_time")   # added later: a spec without a ramp keeps its ids
    return d


def resolved_yaml(spec: ExperimentSpec) -> str:
    """The fully resolved spec (defaults filled in) as YAML, in field order."""
    return yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False)


def config_hash(spec: ExperimentSpec) -> str:
    """First 16 hex digits of the sha256 of the resolved spec's canonical JSON.

    An unset ``solver.error_budget`` hashes as its value :data:`DEFAULT_ERROR_BUDGET`, as
    every spec did before the budget became optional, and the packing keys of
    :data:`NEW_PACKING_KEYS` at their default are left out: run ids stay those of
    earlier sweeps, which ``--resume`` and ``cdem sweep --reuse`` then still find.
    """
    d = _dump_for_ids(spec)
    if d["solver"].get("error_budget") is None:
        d["solver"]["error_budget"] = DEFAULT_ERROR_BUDGET
    canonical = json.dumps(d, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()[:16]
