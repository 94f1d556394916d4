"""The ``units`` section (cdem/units.py): a config in physical units loads as the same
spec, and hash, as the config in model units (E_mu = the file's cohesion.E)."""

from __future__ import annotations

import math

import pytest

from cdem.spec import SpecError, config_hash, load_spec
from cdem.units import parse_stress

PHYSICAL = {"name": "rock", "units": {"stress": "MPa", "grain_size_mm": 1.0,
                                      "density_kg_m3": 2650},
            "cohesion": {"E": 60000.0, "sigma_r": 300.0, "sigma_r_t": 120.0, "nu": 0.25}}
MODEL = {"name": "rock", "cohesion": {"E": 1.0, "sigma_r": 0.005, "sigma_r_t": 0.002,
                                      "nu": 0.25}}


def test_a_physical_config_is_the_model_config_in_the_pastes_units():
    spec = load_spec(data=PHYSICAL)
    twin = load_spec(data=MODEL)
    assert spec.cohesion.E == 1.0
    assert spec.cohesion.sigma_r == pytest.approx(0.005, rel=1e-15)
    assert spec.cohesion.sigma_r_t == pytest.approx(0.002, rel=1e-15)
    assert config_hash(spec) == config_hash(twin)
    assert spec.units.E_mu == 60000.0 and spec.units.E_mu_pa == 6e10
    assert twin.units is None
    assert spec.model_copy(update={"seed": 2}).units == spec.units  # sweeps' replicates
    # t0 = d sqrt(rho A / E_mu) for a slab one d thick (A the mean grain area in d^2)
    assert spec.units.t0_s(0.85) == pytest.approx(1e-3 * math.sqrt(2650 * 0.85 / 6e10))


@pytest.mark.parametrize("units, line", [
    ({"stress": "psi"}, "units.stress: must be one of Pa, kPa, MPa, GPa (got 'psi')"),
    ({"stress": "MPa", "grain_size_mm": -1}, "units.grain_size_mm: must be > 0 (got -1)"),
    ({"stress": "MPa", "colour": 1}, "units.colour: unknown key (got 1)"),
    ({}, "units.stress: required key missing"),
    (3, "units: must be a mapping (got 3)"),
])
def test_a_bad_units_section_is_one_line(units, line):
    with pytest.raises(SpecError) as err:
        load_spec(data={**PHYSICAL, "units": units})
    assert err.value.lines == [line]


def test_units_need_the_pastes_modulus():
    with pytest.raises(SpecError) as err:
        load_spec(data={"units": {"stress": "GPa"}, "cohesion": {"sigma_r": 0.1}})
    assert err.value.lines == ["units: the stress unit is the paste's modulus cohesion.E, "
                               "which the config must give in GPa (got none)"]


def test_a_bad_modulus_is_named_as_written():
    with pytest.raises(SpecError) as err:
        load_spec(data={**PHYSICAL, "cohesion": {"E": -5.0}})
    assert err.value.lines == ["cohesion.E: must be > 0 (got -5.0)"]


@pytest.mark.parametrize("text, unit, value, problem", [
    ("69GPa", "MPa", 69000.0, None), ("200 MPa", "MPa", 200.0, None), ("1.5e3", None, 1500.0,
                                                                       None),
    ("69GPa", None, None, "needs a units section"), ("3 psi", "MPa", None, "unknown unit"),
    ("abc", "MPa", None, "expected a number"),
])
def test_stress_values_with_units(text, unit, value, problem):
    got, why = parse_stress(text, unit)
    if problem is None:
        assert why is None and got == pytest.approx(value)
    else:
        assert problem in why
