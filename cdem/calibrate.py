"""``cdem calibrate``: the micro parameters whose compression gives a rock's macro values.

A calibration searches the free keys (default ``cohesion.E``, ``cohesion.sigma_r``,
``cohesion.nu``) for the point whose compression, averaged over ``replicates``
packings (seeds ``seed, seed + 1, ...``, as ``cdem sweep``), meets every target
(``E_M``, ``nu_M``, ``peak_stress`` or any other numeric ``summary.json`` metric)
within its tolerance. The search (docs/calibration.md, *Design*):

1. **Coordinates.** Each free key is searched in a coordinate in which the model is
   close to linear: ``log`` for stresses and other positive keys, ``log(1 + nu)`` for
   the Poisson ratio (the shear stiffness is ``E / (2 (1 + nu))``), the key itself for
   bounded keys (``R_over_r``, friction). Targets are residuals in units of their
   tolerance: ``log(m / t) / log(1 + tol)``, or ``(m - t) / tol`` for ``nu_M``.
2. **Quasi-static loading, exact scaling.** A point's loading follows its material:
   relative to the config, ``solver.dt ~ E^-1/2``, ``compression.velocity ~ sigma_r /
   E^1/2`` and ``eps_max ~ sigma_r / E`` (in model units), so every run takes the
   config's steps and elastic-wave transits to its peak (the strength study's
   protocol, ``configs/paper/strength-qs.yml``). Scaling ``E`` and the
   strengths together is then a change of the stress unit: stress metrics scale with
   it exactly and the rest do not move (measured to 1e-6, docs/calibration.md). When
   every stress key of the model is free, that direction of the Jacobian is known
   exactly and never estimated.
3. **Prior and probes.** ``E_M`` follows ``E`` and the peak follows ``sigma_r``
   (slope 1 in logs): the prior Jacobian. The first round runs the start point and one
   probe per other free key (its column measured by a finite difference).
4. **Steps.** Each later round runs one point: a bounded, trust-limited Gauss-Newton
   step (:func:`scipy.optimize.lsq_linear`) from the best point so far, on a Jacobian
   fitted by weighted least squares to every point run, pulled towards the prior
   where the points do not determine it (a small local linear surrogate). The first
   step applies the measured ``E_M / E`` and ``peak / sigma_r`` exactly.
5. **Reach.** A target the step cannot improve is refused once the runs show it: when
   the best point sits on a bound of a key that would help it (``out of reach``), or
   when no free key moves it (``does not respond``, with its measured sensitivity);
   the message gives the range the runs reached. The budget (``max_runs``
   compressions) ends it otherwise.

Runs go through :mod:`cdem.sweep`'s machinery (one sample per packing, Dask, runs named
by their spec's hash under ``OUT/runs/``). The search is a function of the finished
runs' ``summary.json`` alone: a killed calibration, started again with ``--resume``,
replays it over the runs on disk, runs what is missing, and writes the same
``calibration.csv`` as one never killed.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import io
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdem.errors import SpecError
from cdem.spec import (
    ExperimentSpec,
    apply_override,
    config_hash,
    load_spec,
    packing_dt,
    read_yaml_mapping,
    show_value,
)
from cdem.units import STRESS_KEYS, parse_stress

__all__ = ["DEFAULT_FREE", "Outcome", "Plan", "calibrate", "make_plan", "propose"]

# -- what can be targeted and freed --------------------------------------------------------

DEFAULT_FREE = ("cohesion.E", "cohesion.sigma_r", "cohesion.nu")
DEFAULT_TOL = 0.02
DEFAULT_REPLICATES = 3
# The budget when --max-runs is not given: this many points' replicates.
DEFAULT_POINTS = 10
# Metrics in stress units (E_mu, or the file's unit): they scale with the stress unit.
STRESS_METRICS = ("E_M", "E_M_intercept", "peak_stress")
# Metrics met within an absolute tolerance (a ratio near zero), default value.
ABSOLUTE_TOLERANCE = {"nu_M": 0.01}
# Positive metrics searched in log (the rest linearly).
LOG_METRICS = ("E_M", "peak_stress", "peak_strain", "phi", "phi_grain", "phi_disc", "z",
               "z_bulk")
# summary.json numbers a calibration may target.
TARGET_METRICS = ("E_M", "nu_M", "peak_stress", "peak_strain", "E_M_intercept", "E_M_r2",
                  "nu_M_r2", "final_broken_fraction", "final_broken_tension",
                  "final_broken_shear", "final_n_broken", "final_broken_pairs", "n_debris",
                  "max_stress_mismatch_pre_peak", "max_stress_mismatch_mean_pre_peak",
                  "phi", "phi_grain", "phi_disc", "z", "z_bulk", "n_pairs", "n_interactions")
# summary.json numbers that are the run's bookkeeping, not the material's response.
BOOKKEEPING = ("peak_step", "fit_rows", "n_particles", "dt", "tol", "steps", "wall_time_s",
               "cpu_time_s", "run_wall_time_s", "steps_per_second", "seed")

# Search coordinate and default range of the keys whose physics is known; others take
# their field's bounds (cohesion.nu: lt 0.5, so its top is 0.49).
KNOWN_KEYS = {
    "cohesion.nu": ("log1p", -0.9, 0.49),
    "cohesion.R_over_r": ("linear", 0.0, 2.0),
    "cohesion.z": ("linear", 3.0, 6.0),
    "cohesion.damping_ratio": ("linear", 0.0, 2.0),
    "contact.mu_pp": ("linear", 0.0, 1.0),
    "contact.mu_pw": ("linear", 0.0, 1.0),
    "packing.phi": ("linear", 0.55, 0.86),
}
# Free keys whose Jacobian column the physics gives (E_M ~ E, peak ~ sigma_r): no probe.
PRIOR_KEYS = ("cohesion.E", "cohesion.sigma_r")
# Per coordinate kind: the largest step of one round, and the probe's finite difference
# (``linear``: fractions of the key's range).
TRUST = {"log": math.log(3.0), "log1p": 0.5, "linear": 0.5}
PROBE = {"log": math.log(1.25), "log1p": 0.1, "linear": 0.1}
# Weight of the prior Jacobian against the runs (per trust step squared), the step's
# pull towards the best point (minimum norm when keys outnumber targets).
PRIOR_WEIGHT = 1e-6
STEP_DAMPING = 1e-4
# Reach: a target is stuck when the step improves it by less than this (in tolerances);
# a key moves a metric when a trust step of it changes it by a tolerance or more.
STUCK = 0.5
RESPONDS = 1.0
# Consecutive failed points before the calibration gives up. Each point run since the
# best one (failed or not better) halves the trust step.
MAX_FAILURES = 3
# The step must be predicted to lower the worst unmet target by this much (tolerances).
MIN_GAIN = 0.1
# Significant digits of the parameters of a new point (and of its loading keys).
DIGITS = 6

CSV = "calibration.csv"
STATE = "calibration.json"
CALIBRATED = "calibrated.yaml"
REPORT = "report.md"
FIGURE = "calibration.png"


# -- the plan ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Target:
    """One target: ``metric`` at ``value`` (the config's units), within ``tol`` (relative,
    or absolute when ``absolute``)."""

    metric: str
    value: float
    tol: float
    absolute: bool

    @property
    def stress(self) -> bool:
        return self.metric in STRESS_METRICS

    @property
    def log(self) -> bool:
        return self.metric in LOG_METRICS and not self.absolute

    def met(self, mean: float) -> bool:
        bound = self.tol if self.absolute else self.tol * abs(self.value)
        return math.isfinite(mean) and abs(mean - self.value) <= bound

    def residual(self, mean: float) -> float:
        """``mean``'s distance to the value, in tolerances (signed)."""
        if self.absolute:
            return (mean - self.value) / self.tol
        if self.log:
            return math.log(mean / self.value) / math.log1p(self.tol)
        return (mean - self.value) / (abs(self.value) * self.tol)

    def error_text(self, mean: float) -> str:
        if not math.isfinite(mean):
            return "n/a"
        if self.absolute:
            return f"{mean - self.value:+.3g}"
        return f"{100 * (mean / self.value - 1):+.2f} %"

    def tol_text(self) -> str:
        return f"{self.tol:g}" if self.absolute else f"{100 * self.tol:g} %"


@dataclass(frozen=True)
class FreeKey:
    """A free key, searched in coordinate ``kind`` (``log``, ``log1p``, ``linear``)
    within ``[lo, hi]`` (config units; ``None``: unbounded) from ``start``."""

    key: str
    kind: str
    lo: float | None
    hi: float | None
    start: float

    def coord(self, value: float) -> float:
        if self.kind == "log":
            return math.log(value)
        if self.kind == "log1p":
            return math.log1p(value)
        return value

    def value(self, coord: float) -> float:
        if self.kind == "log":
            v = math.exp(coord)
        elif self.kind == "log1p":
            v = math.expm1(coord)
        else:
            v = coord
        v = float(f"{v:.{DIGITS}g}")
        if self.lo is not None:
            v = max(v, self.lo)
        if self.hi is not None:
            v = min(v, self.hi)
        return v

    def bounds(self) -> tuple[float, float]:
        """The range in coordinates (``-inf``/``inf`` where unbounded)."""
        lo = -math.inf if self.lo is None or (self.kind == "log" and self.lo <= 0) \
            else self.coord(self.lo)
        hi = math.inf if self.hi is None else self.coord(self.hi)
        return lo, hi

    def _span(self) -> float:
        return (self.hi - self.lo) if self.kind == "linear" else 1.0

    @property
    def trust(self) -> float:
        return TRUST[self.kind] * self._span()

    @property
    def probe(self) -> float:
        return PROBE[self.kind] * self._span()

    @property
    def symbol(self) -> str:
        """The coordinate, for sensitivities: ``ln cohesion.E``, ``ln(1+cohesion.nu)``."""
        return {"log": f"ln {self.key}", "log1p": f"ln(1+{self.key})"}.get(self.kind,
                                                                            self.key)

    def range_text(self) -> str:
        lo = "0" if self.lo is None and self.kind == "log" else (
            "-inf" if self.lo is None else f"{self.lo:g}")
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{'(' if self.lo is None else '['}{lo}, {hi}{')' if self.hi is None else ']'}"


# Loading keys scaled with the material, and the power of (E ratio, strength ratio).
LOADING = {"solver.dt": (-0.5, 0.0), "compression.velocity": (-0.5, 1.0),
           "compression.eps_max": (-1.0, 1.0), "solver.recovery_speed": (0.5, 0.0),
           "compression.ramp_time": (-0.5, 0.0)}
# eps_max is a strain below 1 (CompressionSpec): a scaled one is capped here.
MAX_EPS = 0.5


@dataclass
class Plan:
    """A calibration: the config (``raw``, in its own units, ``--set`` applied), the
    targets, the free keys, replicates and the budget."""

    name: str
    config: str
    raw: dict
    targets: list[Target]
    free: list[FreeKey]
    replicates: int
    max_runs: int
    seed: int
    base_E: float             # the config's E and sigma_r in model units
    base_sigma: float
    base_sigma_t: float | None
    loading: dict[str, float]  # the config's loading keys that follow the material
    packing_dt: float | None = None  # the packing's step, pinned: solver.dt moves
    units: dict | None = None  # cdem.units.Units.as_dict() of a file in physical units

    # -- derived -------------------------------------------------------------------------

    @property
    def keys(self) -> list[str]:
        return [f.key for f in self.free]

    @property
    def exact_scale(self) -> bool:
        """Every stress key of the model is free: scaling them together is exact."""
        keys = set(self.keys)
        return ("cohesion.E" in keys and "cohesion.sigma_r" in keys
                and (self.base_sigma_t is None or "cohesion.sigma_r_t" in keys))

    def scale_vector(self) -> np.ndarray:
        return np.array([1.0 if f.key in STRESS_KEYS else 0.0 for f in self.free])

    def identity(self) -> dict:
        """What a resumed calibration must share with the one it continues."""
        return {"config": self.raw, "targets": [t.__dict__ for t in self.targets],
                "free": [f.__dict__ for f in self.free], "replicates": self.replicates,
                "seed": self.seed}

    def as_dict(self) -> dict:
        return {"name": self.name, "config_file": self.config, **self.identity(),
                "max_runs": self.max_runs, "units": self.units,
                "exact_scale": self.exact_scale}

    # -- a point's config and runs -------------------------------------------------------

    def _strength_key(self, values: dict[str, float]) -> str:
        """The strength the loading follows: sigma_r, or sigma_r_t when only it is free."""
        if "cohesion.sigma_r" not in values and "cohesion.sigma_r_t" in values:
            return "cohesion.sigma_r_t"
        return "cohesion.sigma_r"

    def _model(self, values: dict[str, float], key: str) -> tuple[float, float]:
        """A point's E and strength ``key`` in model units."""
        base = self.base_sigma if key == "cohesion.sigma_r" else self.base_sigma_t
        if self.units is None:
            return values.get("cohesion.E", self.base_E), values.get(key, base)
        # E is the stress unit: the model runs at E = 1 with the strengths over E (a
        # strength the file does not give keeps its default, in model units)
        coh = self.raw.get("cohesion") or {}
        e = values.get("cohesion.E", coh.get("E"))
        given = values.get(key, coh.get(key.split(".")[1]))
        return 1.0, (base if given is None else given / e)

    def point_config(self, values: dict[str, float]) -> dict:
        """The config of a point (the config's units): the free keys set, the loading
        keys scaled with the material (module docstring, 2)."""
        data = copy.deepcopy(self.raw)
        for key, value in values.items():
            _put(data, key, value)
        if self.packing_dt is not None:  # every point packs the same samples
            _put(data, "packing.dt", self.packing_dt)
        strength_key = self._strength_key(values)
        e, strength = self._model(values, strength_key)
        base_e, base_strength = self._model({}, strength_key)
        r_e, r_s = e / base_e, strength / base_strength
        for key, base in self.loading.items():
            if key in values:
                continue
            pe, ps = LOADING[key]
            scaled = float(f"{base * r_e ** pe * r_s ** ps:.{DIGITS}g}")
            if scaled != base:
                if key == "compression.eps_max":
                    scaled = min(scaled, MAX_EPS)
                _put(data, key, scaled)
        return data

    def point_runs(self, values: dict[str, float]) -> list:
        """The runs of a point (:class:`cdem.sweep.Run`), one per replicate."""
        from cdem.sweep import Run, packing_id

        spec = load_spec(data=self.point_config(values))
        runs = []
        for k in range(self.replicates):
            s = spec.model_copy(update={"seed": spec.seed + k})
            runs.append(Run(config_hash(s), dict(values), s.seed, s.model_dump(mode="json"),
                            packing_id(s)))
        return runs

    def stress_factor(self, values: dict[str, float]) -> float:
        """The point's stress unit in the config's units: its E for a file in physical
        units (the model ran at E = 1), else 1."""
        if self.units is None:
            return 1.0
        return values.get("cohesion.E", (self.raw.get("cohesion") or {}).get("E"))


def _put(data: dict, key: str, value: Any) -> None:
    *parents, last = key.split(".")
    for part in parents:
        if not isinstance(data.get(part), dict):
            data[part] = {}
        data = data[part]
    data[last] = value


def _get(data: dict, key: str) -> Any:
    for part in key.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


# -- checking the command line ----------------------------------------------------------

def _field(key: str):
    """The pydantic field of a dotted key, or a problem text."""
    import typing

    from pydantic import BaseModel

    from cdem.sweep import key_problem, section_model

    problem = key_problem(key)
    if problem:
        return None, problem
    model: type[BaseModel] = ExperimentSpec
    *parents, last = key.split(".")
    for part in parents:
        model = section_model(model.model_fields[part].annotation)
    f = model.model_fields[last]
    args = [a for a in (typing.get_args(f.annotation) or (f.annotation,)) if a is not type(None)]
    if float not in args:
        kind = "an integer" if int in args else "not a numeric"
        return None, (f"{kind} key; the search moves keys continuously, free a float key "
                      "such as cohesion.E")
    return f, None


def _field_bounds(f) -> tuple[float | None, float | None]:
    lo = hi = None
    for m in f.metadata:
        for name in ("gt", "ge"):
            if getattr(m, name, None) is not None:
                lo = float(getattr(m, name))
        for name in ("lt", "le"):
            if getattr(m, name, None) is not None:
                hi = float(getattr(m, name))
                if name == "lt":
                    hi -= 0.01 * max(abs(hi), 1.0)
    return lo, hi


def _free_key(text: str, spec: ExperimentSpec) -> tuple[FreeKey | None, str | None]:
    key, _, rng = text.partition("=")
    key = key.strip()
    f, problem = _field(key)
    if problem:
        return None, f"--free {key}: {problem} (got {text!r})"
    start = _get(spec.model_dump(mode="json"), key)
    if not isinstance(start, (int, float)) or isinstance(start, bool):
        return None, (f"--free {key}: no start value, the config gives {show_value(start)}; set "
                      f"one with --set {key}=VALUE (got {text!r})")
    if key in STRESS_KEYS and spec.units is not None:
        start = _get(_raw_values(spec), key)
    f_lo, f_hi = _field_bounds(f)
    if key in KNOWN_KEYS:
        kind, lo, hi = KNOWN_KEYS[key]
    elif key in STRESS_KEYS:
        kind, lo, hi = "log", None, None
    elif f_lo is not None and f_lo >= 0 and f_hi is None:
        kind, lo, hi = ("log", start / 10, start * 10) if start > 0 else ("linear", 0.0, 1.0)
    elif f_lo is not None and f_hi is not None:
        kind, lo, hi = "linear", f_lo, f_hi
    else:
        kind, lo, hi = "linear", None, None
    if rng:
        parts = rng.split(":")
        try:
            lo, hi = (float(p) for p in parts)
        except ValueError:
            return None, (f"--free {key}: a range is LO:HI, two numbers (got {text!r})")
        if not lo < hi:
            return None, f"--free {key}: a range LO:HI needs LO < HI (got {text!r})"
        if (f_lo is not None and lo < f_lo) or (f_hi is not None and hi > f_hi):
            return None, (f"--free {key}: the range leaves the key's allowed values "
                          f"{f_lo if f_lo is not None else '-inf'} to "
                          f"{f_hi if f_hi is not None else 'inf'} (got {text!r})")
        if kind == "log" and lo <= 0:
            kind = "linear"
    if kind == "linear" and (lo is None or hi is None):
        return None, (f"--free {key}: no default range for this key; give one as "
                      f"{key}=LO:HI (got {text!r})")
    if (lo is not None and start < lo) or (hi is not None and start > hi):
        return None, (f"--free {key}: the config's value {start:g} is outside the range "
                      f"{lo:g}:{hi:g}; give a start inside it with --set (got {text!r})")
    return FreeKey(key, kind, lo, hi, float(start)), None


def _raw_values(spec: ExperimentSpec) -> dict:
    """The spec's stress keys in the file's units (a units section divided them by E)."""
    d = spec.model_dump(mode="json")
    coh = d.get("cohesion") or {}
    e = spec.units.E_mu
    return {"cohesion": {k: (None if coh.get(k) is None else coh[k] * e)
                         for k in ("E", "sigma_r", "sigma_r_t")}}


def _target(text: str, spec: ExperimentSpec, tols: dict[str, float], default_tol: float
            ) -> tuple[Target | None, str | None]:
    metric, sep, value_text = text.partition("=")
    metric = metric.strip()
    if not sep:
        return None, f"--target {metric}: expected METRIC=VALUE (got {text!r})"
    if metric not in TARGET_METRICS:
        why = ("a bookkeeping field of the run, not a response of the material"
               if metric in BOOKKEEPING else "not a numeric summary.json metric")
        return None, (f"--target {metric}: {why}; one of {', '.join(TARGET_METRICS)} "
                      f"(got {text!r})")
    unit = spec.units.stress if spec.units is not None else None
    if metric in STRESS_METRICS:
        value, problem = parse_stress(value_text, unit)
    else:
        value, problem = parse_stress(value_text, None)
        if problem and "needs a units section" in problem:
            problem = "a dimensionless metric takes a plain number"
    if problem:
        return None, f"--target {metric}: {problem} (got {value_text.strip()!r})"
    if not (math.isfinite(value) and value > 0):
        return None, f"--target {metric}: must be > 0 (got {value_text.strip()})"
    absolute = metric in ABSOLUTE_TOLERANCE
    tol = tols.get(metric, ABSOLUTE_TOLERANCE[metric] if absolute else default_tol)
    return Target(metric, value, tol, absolute), None


def _tolerances(texts: Iterable[str]) -> tuple[float, dict[str, float], list[str]]:
    default, per, problems = DEFAULT_TOL, {}, []
    for text in texts:
        key, sep, value = text.rpartition("=") if "=" in text else ("", "", text)
        try:
            tol = float(value)
        except ValueError:
            problems.append(f"--tol {key or text}: must be a number (got {text!r})")
            continue
        if not (math.isfinite(tol) and tol > 0):
            problems.append(f"--tol {key or ''}".rstrip() + f": must be > 0 (got {value})")
            continue
        if sep:
            per[key.strip()] = tol
        else:
            default = tol
    return default, per, problems


def make_plan(config: str | Path, targets: list[str], free: list[str] | None = None,
              tol: list[str] | None = None, replicates: int = DEFAULT_REPLICATES,
              max_runs: int | None = None, overrides: list[str] | None = None) -> Plan:
    """Check a calibration's inputs and plan it; :class:`SpecError` lists every problem
    (``--key: message (got value)``), before anything is written.

    ``targets``: ``METRIC=VALUE`` (``E_M=69GPa`` with a units section); ``free``: keys,
    comma-separated or repeated, each optionally ``KEY=LO:HI``; ``tol``: a relative
    tolerance for all targets, or ``METRIC=TOL`` for one (absolute for ``nu_M``)."""
    overrides = list(overrides or [])
    spec = load_spec(config, overrides)
    raw = read_yaml_mapping(config)
    for o in overrides:
        apply_override(raw, o)
    problems = []
    for section in ("packing", "cohesion", "compression"):
        if getattr(spec, section) is None:
            problems.append(f"{section}: the section is required to calibrate (got none)")
    if replicates < 1:
        problems.append(f"--replicates: must be >= 1 (got {replicates})")
    default_tol, tols, tol_problems = _tolerances(tol or [])
    problems += tol_problems
    if not targets:
        problems.append("--target: give at least one target METRIC=VALUE (got none)")
    parsed_targets, seen = [], set()
    for text in targets:
        t, problem = _target(text, spec, tols, default_tol)
        if problem:
            problems.append(problem)
        elif t.metric in seen:
            problems.append(f"--target {t.metric}: given twice (got {text!r})")
        else:
            seen.add(t.metric)
            parsed_targets.append(t)
    for key in tols:
        if key not in seen and key in TARGET_METRICS:
            problems.append(f"--tol {key}: not one of the targets (got {key}={tols[key]:g})")
        elif key not in TARGET_METRICS:
            problems.append(f"--tol {key}: not a summary.json metric (got {key!r})")
    texts = [k.strip() for item in (free or [",".join(DEFAULT_FREE)]) for k in item.split(",")
             if k.strip()]
    parsed_free, keys = [], set()
    if spec.cohesion is not None:
        for text in texts:
            f, problem = _free_key(text, spec)
            if problem:
                problems.append(problem)
            elif f.key in keys:
                problems.append(f"--free {f.key}: given twice (got {text!r})")
            else:
                keys.add(f.key)
                parsed_free.append(f)
    if problems:
        raise SpecError(problems)
    n_probes = sum(f.key not in PRIOR_KEYS for f in parsed_free)
    first = (1 + n_probes) * replicates
    max_runs = DEFAULT_POINTS * replicates if max_runs is None else max_runs
    if max_runs < first:
        raise SpecError([f"--max-runs: {max_runs} runs cannot hold the first round ({first}: "
                         f"the start point and {n_probes} probe{'s' * (n_probes != 1)}, "
                         f"{replicates} replicate{'s' * (replicates != 1)} each) "
                         f"(got {max_runs})"])
    return Plan(name=spec.name, config=str(config), raw=raw, targets=parsed_targets,
                free=parsed_free, replicates=replicates, max_runs=max_runs, seed=spec.seed,
                base_E=spec.cohesion.E, base_sigma=spec.cohesion.sigma_r,
                base_sigma_t=spec.cohesion.sigma_r_t, loading=_loading(spec),
                packing_dt=packing_dt(spec) if spec.solver.dt != "auto" else None,
                units=None if spec.units is None else spec.units.as_dict())


def _loading(spec: ExperimentSpec) -> dict[str, float]:
    """The config's loading keys that follow the material (:data:`LOADING`); ``dt:
    auto`` follows it by itself (its step is the bonded sample's)."""
    out = {}
    if spec.solver.dt != "auto":
        out["solver.dt"] = spec.solver.dt
    out["compression.velocity"] = spec.compression.velocity
    out["compression.eps_max"] = spec.compression.eps_max
    if spec.solver.recovery_speed > 0:
        out["solver.recovery_speed"] = spec.solver.recovery_speed
    if spec.compression.ramp_time > 0:   # a time: as many wave transits at every point
        out["compression.ramp_time"] = spec.compression.ramp_time
    return out


# -- the search --------------------------------------------------------------------------

@dataclass
class Point:
    """A point of the search: ``values`` of the free keys (config units), its runs'
    metrics (config units; None for a failed run) and errors."""

    index: int
    round: int
    kind: str                       # start, probe, step
    values: dict[str, float]
    metrics: list[dict | None] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    def means(self, targets: list[Target]) -> dict[str, float]:
        out = {}
        for t in targets:
            vals = [m.get(t.metric) for m in self.metrics if m is not None]
            ok = [float(v) for v in vals if isinstance(v, (int, float))
                  and not isinstance(v, bool) and math.isfinite(v)]
            out[t.metric] = (sum(ok) / len(ok)) if ok and len(ok) == len(self.metrics) \
                else math.nan
        return out

    def spread(self, metric: str) -> tuple[float, float, float]:
        """sd, min, max over the replicates (sd nan for one)."""
        vals = [float(m[metric]) for m in self.metrics if m is not None
                and isinstance(m.get(metric), (int, float)) and m.get(metric) is not None]
        if not vals:
            return math.nan, math.nan, math.nan
        sd = float(np.std(vals, ddof=1)) if len(vals) > 1 else math.nan
        return sd, min(vals), max(vals)

    def problem(self, targets: list[Target]) -> str | None:
        """Why the point cannot be used, or None."""
        if self.errors:
            return self.errors[0]
        means = self.means(targets)
        for t in targets:
            m = means[t.metric]
            if not math.isfinite(m):
                return f"{t.metric}: no value in every replicate (a fit that failed)"
            if t.log and m <= 0:
                return f"{t.metric}: {m:.4g}, not positive"
        return None


@dataclass
class Outcome:
    """How a calibration ended: ``status`` (converged, budget, out_of_reach,
    unresponsive, failed), the best point, one line saying it."""

    status: str
    best: int | None
    message: str

    @property
    def exit_code(self) -> int:
        return 0 if self.status == "converged" else 1


@dataclass
class Model:
    """The local linear model at the best point: residuals ``r`` (tolerances) and the
    Jacobian ``J`` (tolerances per coordinate), which columns were measured."""

    best: Point
    x: np.ndarray
    r: np.ndarray
    J: np.ndarray
    measured: np.ndarray


def coords(plan: Plan, values: dict[str, float]) -> np.ndarray:
    return np.array([f.coord(values[f.key]) for f in plan.free])


def residuals(plan: Plan, point: Point) -> np.ndarray:
    means = point.means(plan.targets)
    return np.array([t.residual(means[t.metric]) for t in plan.targets])


def max_error(plan: Plan, point: Point) -> float:
    return float(np.max(np.abs(residuals(plan, point))))


def converged(plan: Plan, point: Point) -> bool:
    means = point.means(plan.targets)
    return all(t.met(means[t.metric]) for t in plan.targets)


def _dlog_to_residual(t: Target, mean: float) -> float:
    """A metric's residual change per unit change of its log, at ``mean``."""
    if t.log:
        return 1.0 / math.log1p(t.tol)
    if t.absolute:
        return mean / t.tol
    return mean / (abs(t.value) * t.tol)


def prior_jacobian(plan: Plan, means: dict[str, float]) -> np.ndarray:
    """E_M and its intercept follow E, the peak follows the strength, the peak strain
    follows strength / E (each slope 1 in logs); nothing else is known beforehand."""
    col = {f.key: j for j, f in enumerate(plan.free)}
    strengths = [k for k in ("cohesion.sigma_r", "cohesion.sigma_r_t") if k in col]
    J0 = np.zeros((len(plan.targets), len(plan.free)))
    for i, t in enumerate(plan.targets):
        slopes = {}
        if t.metric in ("E_M", "E_M_intercept"):
            slopes["cohesion.E"] = 1.0
        elif t.metric in ("peak_stress", "peak_strain"):
            slopes.update({k: 1.0 / len(strengths) for k in strengths})
            if t.metric == "peak_strain":
                slopes["cohesion.E"] = -1.0
        for key, slope in slopes.items():
            if key in col:
                J0[i, col[key]] = slope * _dlog_to_residual(t, means[t.metric])
    return J0


def fit_model(plan: Plan, points: list[Point]) -> Model:
    """The Jacobian at the best point: least squares on every usable point (weighted by
    closeness, in trust steps), pulled towards :func:`prior_jacobian`; with every stress
    key free, its scale direction is the exact one (stress metrics move with it, the
    rest do not)."""
    usable = [p for p in points if p.problem(plan.targets) is None]
    best = min(usable, key=lambda p: (max_error(plan, p), p.index))
    xb, rb = coords(plan, best.values), residuals(plan, best)
    means = best.means(plan.targets)
    n = len(plan.free)
    tau = np.array([f.trust for f in plan.free])
    M, P = np.zeros((len(plan.targets), n)), np.eye(n)
    if plan.exact_scale:
        w = plan.scale_vector()
        m = np.array([_dlog_to_residual(t, means[t.metric]) if t.stress else 0.0
                      for t in plan.targets])
        M = np.outer(m, w) / (w @ w)
        P = np.eye(n) - np.outer(w, w) / (w @ w)
    J0 = prior_jacobian(plan, means)
    others = [p for p in usable if p is not best]
    dx = np.array([coords(plan, p.values) - xb for p in others]).reshape(-1, n)
    dr = np.array([residuals(plan, p) - rb for p in others]).reshape(-1, len(plan.targets))
    A = dx @ P.T
    Y = dr - dx @ M.T
    omega = 1.0 / (1.0 + np.sum((dx / tau) ** 2, axis=1))
    reg = PRIOR_WEIGHT * np.diag(tau ** 2)
    lhs = A.T @ (omega[:, None] * A) + reg
    rhs = A.T @ (omega[:, None] * Y) + reg @ J0.T
    K = np.linalg.solve(lhs, rhs).T
    J = M + K @ P
    probe = np.array([f.probe for f in plan.free])
    if len(others):
        measured = np.max(np.abs(A), axis=0) >= 0.25 * probe
    else:
        measured = np.zeros(n, bool)
    return Model(best, xb, rb, J, measured)


def _step(plan: Plan, model: Model, shrink: float) -> np.ndarray:
    """The bounded Gauss-Newton step from the best point (coordinates)."""
    from scipy.optimize import lsq_linear

    tau = np.array([f.trust for f in plan.free])
    lo, hi = np.array([f.bounds() for f in plan.free]).T
    lb = np.maximum(lo - model.x, -shrink * tau)
    ub = np.minimum(hi - model.x, shrink * tau)
    movable = ub - lb > 1e-12
    step = np.zeros(len(plan.free))
    if movable.any():
        A = np.vstack([model.J[:, movable],
                       math.sqrt(STEP_DAMPING) * np.diag(1.0 / tau[movable])])
        b = np.concatenate([-model.r, np.zeros(int(movable.sum()))])
        step[movable] = lsq_linear(A, b, bounds=(lb[movable], ub[movable]),
                                   method="bvls").x
    return step


def _shrink(plan: Plan, points: list[Point], best: Point) -> float:
    """The trust step's scale: halved for each point run since the best one, and at
    most half the way (in trust steps) to any point that failed."""
    shrink = 0.5 ** sum(p.index > best.index for p in points)
    tau = np.array([f.trust for f in plan.free])
    xb = coords(plan, best.values)
    for p in points:
        if p.problem(plan.targets) is not None and p.errors:
            distance = float(np.max(np.abs(coords(plan, p.values) - xb) / tau))
            shrink = min(shrink, 0.5 * distance)
    return shrink


def _at_bound(plan: Plan, model: Model, j: int, direction: float) -> bool:
    lo, hi = plan.free[j].bounds()
    x = model.x[j]
    return (direction > 0 and x >= hi - 1e-12) or (direction < 0 and x <= lo + 1e-12)


def _range(points: list[Point], plan: Plan, metric: str) -> str:
    vals = [p.means(plan.targets)[metric] for p in points if p.problem(plan.targets) is None]
    lo, hi = min(vals), max(vals)
    return f"{lo:.3g}-{hi:.3g}" if lo >= 0 else f"{lo:.3g} to {hi:.3g}"


def _sensitivity(plan: Plan, model: Model, i: int) -> str:
    """The measured d metric / d coordinate of target ``i``, per free key."""
    t = plan.targets[i]
    mean = model.best.means(plan.targets)[t.metric]
    per = _dlog_to_residual(t, mean) / mean if mean else math.nan  # residual per unit metric
    parts = [f"d {t.metric}/d {f.symbol} {model.J[i, j] / per:.2g}"
             for j, f in enumerate(plan.free)]
    return ", ".join(parts)


def _label(plan: Plan, t: Target) -> str:
    unit = f" {plan.units['stress']}" if plan.units is not None and t.stress else ""
    return f"{t.metric} {t.value:g}{unit}"


def _stuck_message(plan: Plan, points: list[Point], model: Model, i: int, kind: str,
                   keys: list[int]) -> str:
    t = plan.targets[i]
    reached = f"{t.metric} reached {_range(points, plan, t.metric)}"
    if kind == "unresponsive":
        return (f"{_label(plan, t)}: does not respond to {', '.join(plan.keys)} (measured "
                f"{_sensitivity(plan, model, i)}): {reached}")
    with_keys = ", ".join(f"{plan.free[j].key} in {plan.free[j].range_text()}" for j in keys)
    return f"{_label(plan, t)}: out of reach with {with_keys}: {reached}"


def _probes(plan: Plan, origin: dict[str, float], keys: list[int]) -> list[dict[str, float]]:
    """One point per key of ``keys``, moved from ``origin`` by the key's probe step
    towards the side with more room."""
    out = []
    for j in keys:
        f = plan.free[j]
        x = f.coord(origin[f.key])
        lo, hi = f.bounds()
        up = (hi - x) >= (x - lo)
        values = dict(origin)
        values[f.key] = f.value(x + (f.probe if up else -f.probe))
        out.append(values)
    return out


def propose(plan: Plan, points: list[Point]) -> tuple[list[tuple[str, dict]], Outcome | None]:
    """The next round's points (``(kind, values)``), or how the calibration ends: a
    function of the points run so far alone (their values and metrics), so that a
    resumed calibration replays the same search."""
    if not points:
        start = {f.key: f.start for f in plan.free}
        probe_keys = [j for j, f in enumerate(plan.free) if f.key not in PRIOR_KEYS]
        return ([("start", start)] + [("probe", v) for v in _probes(plan, start, probe_keys)],
                None)
    usable = [p for p in points if p.problem(plan.targets) is None]
    if not usable:
        return [], Outcome("failed", None, f"the start point failed: "
                                           f"{points[0].problem(plan.targets)}")
    failures = 0
    for p in reversed(points):
        if p.problem(plan.targets) is None:
            break
        failures += 1
    model = fit_model(plan, points)
    best = model.best
    if converged(plan, best):
        return [], Outcome("converged", best.index, f"converged: point {best.index} meets "
                           f"every target ({_errors(plan, best)})")
    if failures >= MAX_FAILURES:
        return [], Outcome("failed", best.index,
                           f"{failures} points in a row failed, the last: "
                           f"{points[-1].problem(plan.targets)}; best point {best.index} "
                           f"({_errors(plan, best)})")
    step = _step(plan, model, _shrink(plan, points, best))
    predicted = model.r + model.J @ step
    means = best.means(plan.targets)
    unmet = [i for i, t in enumerate(plan.targets) if not t.met(means[t.metric])]
    tau = np.array([f.trust for f in plan.free])
    reach = np.abs(model.J) * tau  # a trust step's change, in tolerances
    progress = {i: abs(model.r[i]) - abs(predicted[i]) for i in unmet}
    for i in unmet:
        if progress[i] >= STUCK:
            continue
        responds = reach[i] >= RESPONDS
        if not responds.any() and model.measured.all():
            return [], Outcome("unresponsive", best.index,
                               _stuck_message(plan, points, model, i, "unresponsive", []))
        helps = -np.sign(model.r[i] * model.J[i])
        blocked = [j for j in range(len(plan.free))
                   if responds[j] and _at_bound(plan, model, j, helps[j])]
        free_help = [j for j in range(len(plan.free))
                     if responds[j] and j not in blocked]
        if blocked and not free_help:
            return [], Outcome("out_of_reach", best.index,
                               _stuck_message(plan, points, model, i, "out_of_reach",
                                              blocked))
    values = {f.key: f.value(model.x[j] + step[j]) for j, f in enumerate(plan.free)}
    seen = any(p.values == values for p in points)
    gain = max(abs(model.r[i]) for i in unmet) - max(abs(predicted[i]) for i in unmet)
    if seen or gain < MIN_GAIN:
        unmeasured = [j for j in range(len(plan.free)) if not model.measured[j]]
        probes = [v for v in _probes(plan, best.values, unmeasured)
                  if not any(p.values == v for p in points)]
        if probes:
            return [("probe", v) for v in probes], None
        stuck = [i for i in unmet if progress[i] < STUCK] or unmet
        lines, together, status = [], [], "unresponsive"
        for i in stuck:
            responds = [j for j in range(len(plan.free)) if reach[i, j] >= RESPONDS]
            helps = -np.sign(model.r[i] * model.J[i])
            blocked = [j for j in responds if _at_bound(plan, model, j, helps[j])]
            if not responds:
                lines.append(_stuck_message(plan, points, model, i, "unresponsive", []))
            elif blocked:  # pinned at a bound, the other keys cannot make up for it
                status = "out_of_reach"
                lines.append(_stuck_message(plan, points, model, i, "out_of_reach",
                                            blocked))
            else:
                together.append(i)
        if together:  # each reachable alone, not all at once
            status = "out_of_reach"
            labels = ", ".join(_label(plan, plan.targets[i]) for i in together)
            reached = ", ".join(f"{plan.targets[i].metric} reached "
                                f"{_range(points, plan, plan.targets[i].metric)}"
                                for i in together)
            lines.append(f"{labels}: out of reach together: {', '.join(plan.keys)} in their "
                         f"ranges do not give them at once (best point {best.index}: "
                         f"{_errors(plan, best)}): {reached}")
        return [], Outcome(status, best.index, "; ".join(lines))
    return [("step", values)], None


def _errors(plan: Plan, point: Point) -> str:
    means = point.means(plan.targets)
    return ", ".join(f"{t.metric} {t.error_text(means[t.metric])}" for t in plan.targets)


# -- running it --------------------------------------------------------------------------

class DaskEvaluator:
    """Runs on a Dask cluster, as ``cdem sweep``: a LocalCluster of ``workers`` or the
    ``scheduler``; started at the first run that is not on disk already."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None, say=None):
        self.scheduler, self.workers, self.say = scheduler, workers, say or (lambda s: None)
        self._stack = None
        self.client = None

    def __enter__(self) -> DaskEvaluator:
        return self

    def __exit__(self, *exc) -> None:
        if self._stack is not None:
            self._stack.close()

    def run(self, runs: list, out: Path) -> Iterator[tuple[Any, dict]]:
        from contextlib import ExitStack

        from distributed import as_completed

        from cdem.sweep import dask_client, one_line_message, submit_runs

        if self.client is None:
            self._stack = ExitStack()
            self.client, where = self._stack.enter_context(
                dask_client(self.scheduler, self.workers))
            self.say(f"calibration: runs on {where}")
        futures = submit_runs(self.client, runs, out)
        for future in as_completed(futures):
            run = futures[future]
            try:
                result = future.result()
            except Exception as err:  # noqa: BLE001 - a worker died twice
                result = {"status": "failed", "error": one_line_message(err)}
            future.release()
            yield run, result


Evaluator = Callable[[list, Path], Iterator[tuple[Any, dict]]]


def _summary_metrics(plan: Plan, values: dict[str, float], summary: dict) -> dict:
    """A run's summary, flattened, its stress metrics in the config's units."""
    from cdem.sweep import flatten_summary

    flat = flatten_summary(summary)
    factor = plan.stress_factor(values)
    for key in STRESS_METRICS:
        if isinstance(flat.get(key), (int, float)):
            flat[key] = flat[key] * factor
    return flat


class _Table:
    """``OUT/calibration.csv``: one row per point and replicate, in the search's order,
    rewritten whole (atomically) as runs finish."""

    def __init__(self, plan: Plan, path: Path):
        self.plan, self.path = plan, path
        self.rows: dict[tuple[int, int], dict] = {}

    def put(self, point: Point, k: int, run, result: dict) -> None:
        row = {"run_id": run.run_id, "status": result["status"], "round": point.round,
               "point": point.index, "kind": point.kind}
        row.update(point.values)
        row["seed"] = run.seed
        metrics = (_summary_metrics(self.plan, point.values, result["summary"])
                   if result["status"] == "ok" else {})
        for t in self.plan.targets:
            row[t.metric] = metrics.get(t.metric)
        for key in ("E_M", "nu_M", "peak_stress", "peak_strain"):
            row.setdefault(key, metrics.get(key))
        for key, value in metrics.items():
            row.setdefault(key, value)
        row["error"] = result.get("error", "")
        self.rows[(point.index, k)] = row

    def write(self) -> None:
        from cdem.sweep import csv_cell

        rows = [self.rows[k] for k in sorted(self.rows)]
        columns: list[str] = []
        for r in rows:
            columns += [c for c in r if c not in columns and c != "error"]
        columns.append("error")
        buf = io.StringIO(newline="")
        writer = csv.DictWriter(buf, columns, restval="")
        writer.writeheader()
        writer.writerows({k: csv_cell(v) for k, v in r.items()} for r in rows)
        _write_atomic(self.path, buf.getvalue())


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def check_out(plan: Plan, out: Path, resume: bool) -> None:
    """Refusals before anything is written: a calibration already in ``out`` without
    ``--resume``, none with it, or a resumed one of another plan."""
    state = out / STATE
    if not resume and (state.exists() or (out / CSV).exists()):
        raise SpecError([f"out: {str(out)!r} holds a calibration already; continue it with "
                         "--resume, or choose another -o"])
    if resume:
        if not state.is_file():
            raise SpecError([f"--resume: no calibration to resume in {str(out)!r} (no {STATE})"])
        try:
            theirs = json.loads(state.read_text(encoding="utf-8"))["plan"]
        except (OSError, ValueError, KeyError):
            raise SpecError([f"--resume: {str(out / STATE)!r} cannot be read"]) from None
        ours = json.loads(json.dumps(plan.identity()))
        differ = [k for k in ours if theirs.get(k) != ours[k]]
        if differ:
            raise SpecError([f"--resume: the calibration in {str(out)!r} was started with "
                             f"another {', '.join(differ)}; resume it with the same config, "
                             "--set, --target, --free, --tol and --replicates"])


def calibrate(plan: Plan, out: Path, evaluator: Evaluator | None = None,
              quiet: bool = False, resume: bool = False, scheduler: str | None = None,
              workers: int | None = None, figure: bool = True) -> Outcome:
    """Run the calibration ``plan`` into ``out`` (``calibration.csv``,
    ``calibrated.yaml``, ``report.md``, the figure, ``runs/``, ``samples/``); returns its
    :class:`Outcome`. ``evaluator(runs, out)`` runs compressions and yields ``(run,
    result)`` as they finish (default: :class:`DaskEvaluator` on ``scheduler`` or a
    local cluster of ``workers``); runs finished on disk are read back, not run again.
    ``figure=False`` leaves the figure out (``cdem plot OUT`` draws it).
    """
    from cdem.io.lock import DirectoryLock
    from cdem.progress import Progress

    out = Path(out).resolve()
    check_out(plan, out, resume)
    say = Progress(quiet).message
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise SpecError([f"out: directory cannot be written ({err.strerror}) "
                         f"(got {str(out)!r})"]) from None
    if created:  # the lock removes a directory it made, if the calibration wrote nothing
        out.rmdir()
    with DirectoryLock(out, "cdem calibrate"):
        check_out(plan, out, resume)  # again, now that the directory is ours
        for tmp in out.glob(".*.tmp"):  # of a write that was killed: ours now
            tmp.unlink(missing_ok=True)
        sessions = load_state(out).get("sessions", []) if resume else []
        state = {"plan": plan.identity(), "description": plan.as_dict(), "outcome": None,
                 "sessions": sessions}
        started = time.time()
        ran, started_runs = [0], [0]

        def record_session() -> None:
            """Each call's wall time, the compressions it started and those it finished
            (0 and 0: a resumed call that read every run back), rewritten after every
            round and at the end (a resumed calibration adds a session; one killed keeps
            its time to the kill)."""
            state["sessions"] = sessions + [{"started": time.strftime(
                "%Y-%m-%d %H:%M:%S", time.localtime(started)),
                "wall_time_s": time.time() - started, "compressions": ran[0],
                "compressions_started": started_runs[0]}]
            _write_atomic(out / STATE, json.dumps(state, indent=2, default=str) + "\n")

        record_session()
        with contextlib.ExitStack() as stack:
            if evaluator is None:
                evaluator = stack.enter_context(DaskEvaluator(scheduler, workers, say)).run
            run_all = evaluator

            def counted(pending, where):
                started_runs[0] += len(pending)
                for item in run_all(pending, where):
                    ran[0] += 1
                    yield item

            try:
                points, outcome = _search(plan, out, counted, say, record_session)
            finally:   # killed too: the session's time and compressions to the kill
                try:
                    record_session()
                except OSError:   # (a full disk): the error in flight is the one to show
                    pass
        state["outcome"] = {"status": outcome.status, "best": outcome.best,
                            "message": outcome.message, "runs": _count_runs(plan, points)}
        record_session()
        write_outputs(plan, out, points, outcome, figure)
    if outcome.exit_code == 0:  # the others' one line is the caller's (exit status 1)
        say(f"calibration {plan.name}: {outcome.message}; {out / CALIBRATED}, "
            f"{out / REPORT}")
    return outcome


def _count_runs(plan: Plan, points: list[Point]) -> int:
    return len({r.run_id for p in points for r in _runs_of(plan, p.values)})


def _runs_of(plan: Plan, values: dict[str, float]) -> list:
    try:
        return plan.point_runs(values)
    except SpecError:
        return []


def _search(plan: Plan, out: Path, run: Evaluator, say, after_round=lambda: None
            ) -> tuple[list[Point], Outcome]:
    from cdem.sweep import finished_summary

    table = _Table(plan, out / CSV)
    points: list[Point] = []
    ids: set[str] = set()
    rnd = 0
    while True:
        proposal, outcome = propose(plan, points)
        if outcome is not None:
            return points, outcome
        rnd += 1
        batch, new_ids = [], set()
        for kind, values in proposal:
            point = Point(len(points) + len(batch), rnd, kind, values)
            try:
                runs = plan.point_runs(values)
            except SpecError as err:
                point.errors.append("; ".join(err.lines))
                runs = []
            new_ids |= {r.run_id for r in runs} - ids
            batch.append((point, runs))
        if len(ids) + len(new_ids) > plan.max_runs:
            best = _best(plan, points)
            where = (f"the best point, {best.index}, misses {_misses(plan, best)}"
                     if best is not None else "no usable point")
            return points, Outcome("budget", None if best is None else best.index,
                                   f"budget spent: {len(ids)} runs (--max-runs "
                                   f"{plan.max_runs}; round {rnd} needs {len(new_ids)} more); "
                                   f"{where}")
        done = len(ids)
        ids |= new_ids
        _run_batch(plan, out, batch, run, table, finished_summary, say, done, points)
        for point, _ in batch:
            points.append(point)
        table.write()
        after_round()
        for point, _ in batch:
            say(_point_line(plan, point))


def _run_batch(plan, out, batch, run, table, finished_summary, say, done, before) -> None:
    """Every run of the round's points: read back from disk when finished, else run."""
    slots = {}
    for point, runs in batch:
        point.metrics = [None] * len(runs)
        for k, r in enumerate(runs):
            slots.setdefault(r.run_id, []).append((point, k, r))
    pending, seen = [], set()
    for run_id, where in slots.items():
        summary = finished_summary(out / "runs" / run_id)
        if summary is not None:
            _record(plan, where, {"status": "ok", "summary": summary}, table)
        elif run_id not in seen:
            seen.add(run_id)
            pending.append(where[0][2])
    table.write()
    if not pending:
        return
    done += len(slots) - len(pending)
    for r, result in run(pending, out):
        _record(plan, slots[r.run_id], result, table)
        table.write()
        done += 1
        complete = [p for p, _ in batch if all(m is not None for m in p.metrics) or p.errors]
        best = _best(plan, before + complete)
        point = slots[r.run_id][0][0]
        say(f"[{done}/{plan.max_runs} runs] round {point.round}, point {point.index} "
            f"({point.kind}), seed {r.seed}: {_outcome(plan, r, result)}"
            + (f" | best so far: point {best.index}, {max_error(plan, best):.2g} x tol"
               if best is not None else ""))


def _record(plan, where, result, table) -> None:
    for point, k, r in where:
        table.put(point, k, r, result)
        if result["status"] == "ok":
            point.metrics[k] = _summary_metrics(plan, point.values, result["summary"])
        else:
            point.metrics[k] = None
            point.errors.append(f"seed {r.seed}: {result.get('error', 'failed')}")


def _outcome(plan: Plan, run, result: dict) -> str:
    if result["status"] != "ok":
        return f"failed: {result.get('error', '')}"
    m = _summary_metrics(plan, run.params, result["summary"])
    return ", ".join(f"{t.metric} {m.get(t.metric):.4g}"
                     if isinstance(m.get(t.metric), (int, float)) else f"{t.metric} n/a"
                     for t in plan.targets)


def _best(plan: Plan, points: list[Point]) -> Point | None:
    usable = [p for p in points if p.metrics and p.problem(plan.targets) is None]
    return min(usable, key=lambda p: (max_error(plan, p), p.index), default=None)


def _misses(plan: Plan, point: Point) -> str:
    means = point.means(plan.targets)
    bad = [f"{t.metric} by {t.error_text(means[t.metric])} (tol {t.tol_text()})"
           for t in plan.targets if not t.met(means[t.metric])]
    return ", ".join(bad) or "nothing"


def _point_line(plan: Plan, point: Point) -> str:
    values = ", ".join(f"{k}={v:.4g}" for k, v in point.values.items())
    problem = point.problem(plan.targets)
    if problem:
        return f"round {point.round}, point {point.index} ({point.kind}) {values}: {problem}"
    return (f"round {point.round}, point {point.index} ({point.kind}) {values}: "
            f"{_errors(plan, point)} ({max_error(plan, point):.2g} x tol)")


# -- outputs -----------------------------------------------------------------------------

def write_outputs(plan: Plan, out: Path, points: list[Point], outcome: Outcome,
                  figure: bool = True) -> None:
    """``calibrated.yaml`` (the best point), ``report.md`` and the figure."""
    import yaml

    best = next((p for p in points if p.index == outcome.best), None)
    if best is not None:
        data = plan.point_config(best.values)
        head = (f"# cdem calibrate: {outcome.message}\n"
                f"# from {plan.config} ({len(points)} points); see report.md. "
                f"Run it with: cdem compress {CALIBRATED}\n")
        _write_atomic(out / CALIBRATED, head + yaml.safe_dump(data, sort_keys=False))
    _write_atomic(out / REPORT, report(plan, out, points, outcome))
    if not figure:
        return
    try:
        from cdem.plot import make_figure

        make_figure(out, kind="calibration")
    except (ImportError, OSError, ValueError):
        pass  # the figure is an extra: the tables stand without it


def report(plan: Plan, out: Path, points: list[Point], outcome: Outcome) -> str:
    """``report.md``: targets and what the best point achieves (mean and spread over the
    replicates), the parameters, the path of the search, the packing spread and the
    tolerance it allows, the loading and, for a file in physical units, the units."""
    from cdem import __version__

    unit = plan.units["stress"] if plan.units else "E_mu"
    best = next((p for p in points if p.index == outcome.best), None)
    lines = [f"# Calibration `{plan.name}`", "",
             f"`cdem calibrate {plan.config}` ({', '.join(_label(plan, t) for t in plan.targets)}"
             f"; free {', '.join(plan.keys)}; {plan.replicates} replicates, seeds "
             f"{plan.seed}-{plan.seed + plan.replicates - 1}), cdem {__version__}.", "",
             f"**{outcome.status}**: {outcome.message}", "",
             f"![calibration]({FIGURE})", ""]
    if best is not None:
        lines += ["## Targets and the calibrated point", "",
                  f"Point {best.index}, mean over its {plan.replicates} replicates "
                  "(sd and range over them):", "",
                  "| target | value | tolerance | achieved mean | sd | min-max | error | met |",
                  "|---|---|---|---|---|---|---|---|"]
        means = best.means(plan.targets)
        for t in plan.targets:
            sd, lo, hi = best.spread(t.metric)
            u = f" {unit}" if t.stress else ""
            lines.append(f"| {t.metric} | {t.value:.6g}{u} | {t.tol_text()} | "
                         f"{means[t.metric]:.5g} | {sd:.3g} | {lo:.5g}-{hi:.5g} | "
                         f"{t.error_text(means[t.metric])} | "
                         f"{'yes' if t.met(means[t.metric]) else 'no'} |")
        lines += ["", "| key | start | calibrated | range |", "|---|---|---|---|"]
        for f in plan.free:
            u = f" {unit}" if f.key in STRESS_KEYS else ""
            lines.append(f"| {f.key} | {f.start:.6g}{u} | {best.values[f.key]:.6g}{u} | "
                         f"{f.range_text()} |")
        lines += ["", f"`{CALIBRATED}` is the config with these values (and the loading "
                  f"below); `cdem compress {CALIBRATED}` runs the seed {plan.seed} "
                  "replicate again.", ""]
        lines += _spread_section(plan, best)
        lines += _loading_section(plan, best)
        lines += _units_section(plan, out, best)
    lines += ["## The search", "",
              "| round | point | kind | " + " | ".join(plan.keys) + " | "
              + " | ".join(t.metric for t in plan.targets) + " | worst error (tol) |",
              "|" + "---|" * (4 + len(plan.keys) + len(plan.targets))]
    for p in points:
        problem = p.problem(plan.targets)
        means = p.means(plan.targets)
        cells = [f"{p.values[k]:.5g}" for k in plan.keys]
        cells += [f"{means[t.metric]:.4g}" for t in plan.targets]
        worst = "failed: " + problem if problem else f"{max_error(plan, p):.2f}"
        lines.append(f"| {p.round} | {p.index} | {p.kind} | " + " | ".join(cells)
                     + f" | {worst} |")
    lines += ["", f"{_count_runs(plan, points)} compressions (`{CSV}`: one row per point and "
              "replicate; `runs/<run_id>/` each run).", ""]
    return "\n".join(lines)


def _spread_section(plan: Plan, best: Point) -> list[str]:
    lines = ["## Packing spread and the tolerance it allows", ""]
    if plan.replicates < 2:
        return lines + ["One replicate: no spread measured (give --replicates 3 or more).", ""]
    lines += ["Over the replicates of the calibrated point: the spread of one packing, and "
              "the standard error of a mean over n packings (sd / sqrt(n)). A calibration "
              "meets its targets on the mean over its own packings; on other packings the "
              "mean of n replicates scatters by about that standard error, so a tolerance "
              "below about twice it is met on these packings only.", "",
              "| metric | sd of one packing | n = 1 | n = 3 | n = 5 | n = 10 |",
              "|---|---|---|---|---|---|"]
    means = best.means(plan.targets)
    for t in plan.targets:
        sd, _, _ = best.spread(t.metric)
        rel = not t.absolute
        scale = abs(means[t.metric]) if rel else 1.0

        def fmt(v, rel=rel, scale=scale):
            return f"{100 * v / scale:.2f} %" if rel else f"{v:.3g}"

        lines.append(f"| {t.metric} | {fmt(sd)} | " + " | ".join(
            fmt(sd / math.sqrt(n)) for n in (1, 3, 5, 10)) + " |")
    return lines + [""]


def _loading_section(plan: Plan, best: Point) -> list[str]:
    data = plan.point_config(best.values)
    rows = [(k, v, v if _get(data, k) is None else _get(data, k))
            for k, v in plan.loading.items()]
    lines = ["## Loading", "",
             "Each point's loading follows its material so that every run is as "
             "quasi-static as the config's (the same steps and elastic-wave transits to the "
             "peak): relative to the config, dt ~ E^-1/2, V_c ~ sigma_r / E^1/2, eps_max ~ "
             "sigma_r / E in model units (docs/calibration.md, *Loading*).", "",
             "| key | config | calibrated point |", "|---|---|---|"]
    lines += [f"| {k} | {a:.6g} | {b:.6g} |" for k, a, b in rows]
    return lines + [""]


def _units_section(plan: Plan, out: Path, best: Point) -> list[str]:
    if plan.units is None:
        return []
    from cdem.units import Units

    u = Units(**plan.units)
    e_mu = plan.stress_factor(best.values)
    point = Units(u.stress, e_mu, u.grain_size_mm, u.density_kg_m3)
    lines = ["## Units", "",
             f"The config is in {u.stress} (`units`); the model runs in the paste's own "
             f"units, E_mu = cohesion.E = {e_mu:.6g} {u.stress} at the calibrated point; the "
             "2D sample is a slab one grain diameter thick in plane stress, so E_M and "
             "peak_stress are the rock's modulus and strength, nu_M its Poisson ratio.", ""]
    sample = _sample_of(out, plan, best)
    if sample is not None and u.grain_size_mm is not None:
        area, width, height = sample
        d = u.grain_size_mm
        lines.append(f"- sample: {width * d:.4g} mm wide, {height * d:.4g} mm high "
                     f"(d = {d:g} mm)")
        t0 = point.t0_s(area)
        if t0 is not None:
            v = _get(plan.point_config(best.values), "compression.velocity")
            lines.append(f"- time unit t0 = {t0:.3g} s; platen speed V_c = {v:.3g} d/t0 = "
                         f"{v * d * 1e-3 / t0:.3g} m/s, strain rate {v / height / t0:.3g} /s "
                         "(quasi-static in the model's sense: the steps and transits above, "
                         "not the laboratory's rate)")
    return lines + [""]


def _sample_of(out: Path, plan: Plan, best: Point):
    """Mean grain area [d^2], width and height [d] of the calibrated point's first
    sample, or None."""
    runs = _runs_of(plan, best.values)
    if not runs:
        return None
    path = out / "samples" / runs[0].packing_id / "sample.h5"
    try:
        import h5py

        with h5py.File(path, "r") as f:
            area = float(np.mean(f["grains/area"][()]))
            x0, y0, x1, y1 = (float(v) for v in f["box/faces"][()])
    except (OSError, KeyError, ValueError):
        return None
    return area, x1 - x0, y1 - y0


def load_state(out: Path) -> dict:
    """``OUT/calibration.json``: the plan (``plan``, checked by ``--resume``), its
    ``description``, the ``outcome`` and the ``sessions`` (each call's wall time)."""
    return json.loads((Path(out) / STATE).read_text(encoding="utf-8"))
