"""Physical units of a config: the optional ``units`` section, converted once at load.

cdem computes in model units (docs/model.md section 1): lengths in the mean grain
diameter ``d``, stresses in the paste's Young's modulus ``E_mu``, times in
``t0 = sqrt(m / (E_mu d))``. A config may instead state a rock's values in physical
units::

    units:
      stress: MPa            # cohesion.E, sigma_r, sigma_r_t of this file are in MPa
      grain_size_mm: 1.0     # d [mm] (optional: physical lengths and times in reports)
      density_kg_m3: 2650    # the grains' density [kg/m^3] (optional: the time unit t0)
    cohesion: {E: 60000, sigma_r: 300, nu: 0.25}

:func:`to_model_units` (called by :func:`cdem.spec.load_spec`) takes the file's
``cohesion.E`` as the stress unit ``E_mu``, the model's own definition: the model then
runs at ``E = 1`` with ``sigma_r / E``, and every time key of the file (``solver.dt``,
``compression.velocity``, ...) is read in the ``t0`` of that paste. Lengths stay in
``d``. The section is removed before validation, so the spec and its hash are those of
the same config written in model units; :class:`Units` rides along on the spec
(``spec.units``) for the commands that report physical values.

The 2D model is a slab one grain diameter thick in plane stress: a 2D stress (a force
per unit length of boundary, in ``E_mu``) is the slab's stress, so ``E_M`` and
``peak_stress`` times ``E_mu`` are the rock's Young's modulus and uniaxial strength in
the file's unit, and ``nu_M`` its Poisson ratio, with nothing else converted (a
plane-strain reading would compare ``E_M`` with ``E / (1 - nu^2)`` and ``nu_M`` with
``nu / (1 - nu)`` instead).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["STRESS_KEYS", "STRESS_UNITS", "Units", "UnitsSpec", "parse_stress",
           "to_model_units"]

# Pascals per unit.
STRESS_UNITS = {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9}
# The config keys holding stresses (converted by a units section), section -> keys.
STRESS_KEYS = ("cohesion.E", "cohesion.sigma_r", "cohesion.sigma_r_t")


class UnitsSpec(BaseModel):
    """Physical units of the file's values (cdem/units.py): the stress keys cohesion.E,
    sigma_r and sigma_r_t are in the unit `stress`; cohesion.E becomes the stress unit
    E_mu, the time keys are in the t0 of that paste, lengths stay in d."""

    model_config = ConfigDict(extra="forbid", strict=True)

    stress: Literal["Pa", "kPa", "MPa", "GPa"] = Field(
        description="unit of the file's stress values (cohesion.E, sigma_r, sigma_r_t) and "
        "of cdem calibrate's stress targets")
    grain_size_mm: float | None = Field(
        None, gt=0, allow_inf_nan=False,
        description="the mean equivalent grain diameter d [mm]: sample sizes and, with "
        "density_kg_m3, the time unit in reports")
    density_kg_m3: float | None = Field(
        None, gt=0, allow_inf_nan=False,
        description="the grains' density [kg/m^3]: with grain_size_mm, the time unit t0")


@dataclass(frozen=True)
class Units:
    """The physical units a spec was written in: its stress unit, ``E_mu`` (the file's
    ``cohesion.E``, in that unit), and the optional grain size and density."""

    stress: str
    E_mu: float
    grain_size_mm: float | None = None
    density_kg_m3: float | None = None

    @property
    def E_mu_pa(self) -> float:
        return self.E_mu * STRESS_UNITS[self.stress]

    def t0_s(self, mean_grain_area: float) -> float | None:
        """The time unit [s]: the mean mass of a slab one ``d`` thick, ``rho A d``, over
        ``E_mu d`` (``mean_grain_area`` in ``d^2``); None without size and density."""
        if self.grain_size_mm is None or self.density_kg_m3 is None:
            return None
        d = self.grain_size_mm * 1e-3
        return d * math.sqrt(self.density_kg_m3 * mean_grain_area / self.E_mu_pa)

    def as_dict(self) -> dict:
        return {"stress": self.stress, "E_mu": self.E_mu, "grain_size_mm": self.grain_size_mm,
                "density_kg_m3": self.density_kg_m3}


_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z]*)\s*$")


def parse_stress(text: str, unit: str | None) -> tuple[float, str | None]:
    """``"69 GPa"`` -> ``(69e3, None)`` in ``unit`` (``"MPa"``); a bare number is in
    ``unit`` already. Returns ``(value, problem)``: the problem when the text is not a
    number, names an unknown unit, or has a unit but there is no ``unit`` to convert to."""
    match = _QUANTITY.match(str(text))
    if not match:
        return math.nan, "expected a number, optionally with a stress unit such as 69GPa"
    value, suffix = float(match.group(1)), match.group(2)
    if not suffix:
        return value, None
    if suffix not in STRESS_UNITS:
        return math.nan, f"unknown unit {suffix!r}; one of {', '.join(STRESS_UNITS)}"
    if unit is None:
        return math.nan, ("a value with a unit needs a units section in the config "
                          "(units: {stress: MPa}); without one, give the number in E_mu")
    return value * STRESS_UNITS[suffix] / STRESS_UNITS[unit], None


def _positive_number(value) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and value > 0)


def to_model_units(raw: dict, section) -> tuple[Units | None, list[str]]:
    """Convert the mapping ``raw`` (a whole config, modified in place) from the units of
    its validated ``units`` section (:class:`UnitsSpec`, removed by the caller) to
    model units: ``E_mu`` is ``cohesion.E``, which becomes 1, and ``sigma_r``,
    ``sigma_r_t`` are divided by it. Values that are not positive numbers are left for
    the spec's own checks. Returns the :class:`Units` and the problems found."""
    cohesion = raw.get("cohesion")
    e_value = cohesion.get("E") if isinstance(cohesion, dict) else None
    if e_value is None:
        return None, [f"units: the stress unit is the paste's modulus cohesion.E, which the "
                      f"config must give in {section.stress} (got none)"]
    if not _positive_number(e_value):
        return None, []  # cohesion.E's own check names it
    for key in ("sigma_r", "sigma_r_t"):
        if _positive_number(cohesion.get(key)):
            cohesion[key] = cohesion[key] / e_value
    cohesion["E"] = 1.0
    return Units(section.stress, float(e_value), section.grain_size_mm,
                 section.density_kg_m3), []
