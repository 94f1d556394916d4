"""Stress-strain analysis (cdem.analysis) against hand-made exact inputs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cdem.analysis.band import LateralBand
from cdem.analysis.stress_strain import macroscopic


def test_modulus_and_poisson_of_an_exact_linear_curve():
    # Linear up to the peak at strain 1e-3, then a drop; lateral strain 0.2 x axial.
    eps = np.linspace(0.0, 2e-3, 201)
    sig = np.where(eps <= 1e-3, 4.0 * eps, 4e-3 - 3.0 * (eps - 1e-3))
    table = pd.DataFrame({"step": np.arange(201) * 10, "strain": eps, "stress_top": sig,
                          "lateral_strain": 0.2 * eps})
    m = macroscopic(table)
    assert m["E_M"] == pytest.approx(4.0, rel=1e-12)
    assert m["E_M_r2"] == pytest.approx(1.0, abs=1e-12)
    assert m["nu_M"] == pytest.approx(0.2, rel=1e-12)
    assert m["peak_stress"] == pytest.approx(4e-3) and m["peak_strain"] == pytest.approx(1e-3)
    # Fit range: 10 % to 50 % of the peak stress, before the peak only.
    lo, hi = m["fit_strain_range"]
    assert lo == pytest.approx(1e-4) and hi == pytest.approx(5e-4)


def test_band_strain_of_an_affine_displacement_is_its_gradient():
    rng = np.random.default_rng(0)
    x0 = rng.uniform([0.0, 0.0], [20.0, 24.0], (2000, 2))
    band = LateralBand(x0, 0.0, 24.0)
    moved = x0.copy()
    moved[:, 0] += 3e-3 * (x0[:, 0] - 7.0)  # a uniform lateral stretch plus a shift
    moved[:, 1] *= 0.99                       # axial shortening does not enter
    assert band.strain(moved) == pytest.approx(3e-3, rel=1e-9)
    assert band.strain(x0) == 0.0
