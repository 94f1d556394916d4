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


def _curve(n_rows, lateral, noise=0.0):
    """A linear rise to the peak at strain 1e-3 over ``n_rows`` rows, then a drop."""
    rng = np.random.default_rng(1)
    eps = np.linspace(0.0, 2e-3, 2 * n_rows + 1)
    sig = np.where(eps <= 1e-3, 4.0 * eps, 4e-3 - 3.0 * (eps - 1e-3))
    sig = sig + noise * rng.standard_normal(len(eps)) * (eps <= 1e-3) * (eps > 0)
    sig[n_rows] = 4e-3  # the peak stays where it is
    return pd.DataFrame({"step": np.arange(len(eps)), "strain": eps, "stress_top": sig,
                         "lateral_strain": lateral(eps)})


def test_fit_flags_name_missing_and_doubtful_values_only():
    from cdem.runs import summary_line

    sound = macroscopic(_curve(100, lambda e: 0.2 * e))
    assert sound["fit_flags"] == {}
    few = macroscopic(_curve(12, lambda e: 0.2 * e))  # 5 rows between 10 and 50 %
    assert few["fit_rows"] == 5
    assert few["fit_flags"] == {"E_M": "fitted on 5 rows (fewer than 10)",
                                "nu_M": "fitted on 5 rows (fewer than 10)"}
    noisy = macroscopic(_curve(100, lambda e: 0.2 * e + 1e-4 * np.sin(e * 4e4)))
    assert set(noisy["fit_flags"]) == {"nu_M"}
    assert noisy["fit_flags"]["nu_M"].startswith("R^2 ") and noisy["nu_M_r2"] < 0.9
    no_band = macroscopic(_curve(100, lambda e: np.full_like(e, np.nan)))
    assert set(no_band["fit_flags"]) == {"nu_M"} and "central band" in no_band["fit_flags"][
        "nu_M"]
    tiny = macroscopic(_curve(4, lambda e: 0.2 * e))  # 2 rows: no fit
    assert tiny["fit_flags"]["E_M"] == "2 rows in the fit range (3 needed)"
    base = {"steps": 10, "stop_reason": "eps_max", "peak_stress": 4e-3, "peak_strain": 1e-3,
            "wall_time_s": 1.0}
    line = summary_line("out", {**base, **sound})
    assert "[" not in line and "nan" not in line
    line = summary_line("out", {**base, **few})
    assert line.count("[fitted on 5 rows (fewer than 10)]") == 2
    line = summary_line("out", {**base, **tiny})
    assert "E_M nan [2 rows in the fit range (3 needed)]" in line


def test_fracture_measures_of_known_patterns():
    from cdem.analysis.behaviour import diagonal_concentration, localisation

    box = (0.0, 0.0, 10.0, 12.0)
    rng = np.random.default_rng(3)
    uniform = rng.uniform((0, 0), (10, 12), size=(20000, 2))
    # evenly spread: the share on the diagonals is the share of the area (1), and the
    # densest 10 % of the cells hold a little over 10 % (Poisson noise)
    assert diagonal_concentration(uniform, box) == pytest.approx(1.0, abs=0.03)
    assert 0.1 <= localisation(uniform, box) < 0.12
    # on the two diagonals: 1 / (share of the area within 0.1 W of them, 0.45)
    t = rng.uniform(0, 1, size=(2000, 1))
    x = np.vstack((np.column_stack((10 * t, 12 * t)), np.column_stack((10 * t, 12 - 12 * t))))
    assert diagonal_concentration(x, box) == pytest.approx(1 / 0.45, rel=0.03)
    # one horizontal crack at mid-height: localised, not diagonal
    crack = np.column_stack((rng.uniform(0, 10, 2000), np.full(2000, 6.1)))
    assert localisation(crack, box) == pytest.approx(1.0)
    assert diagonal_concentration(crack, box) < 1.0


def test_crack_axis_of_known_patterns():
    from cdem.analysis.behaviour import crack_axis

    rng = np.random.default_rng(5)
    # a straight crack 30 degrees above the x axis, 0.1 wide: its angle to the sampling
    # noise of 2000 points (the axis' standard error ~0.04 deg, far below 0.5 deg)
    t = rng.uniform(-5, 5, 2000)
    off = rng.normal(0, 0.1, 2000)
    a = np.radians(30.0)
    xy = np.column_stack((t * np.cos(a) - off * np.sin(a), t * np.sin(a) + off * np.cos(a)))
    angle, elongation = crack_axis(xy + (3.0, 4.0))
    assert angle == pytest.approx(30.0, abs=0.5)
    # variance along / across: (10^2 / 12) / 0.1^2 = 833; the ratio's sampling error is
    # about 4 % at 2000 points (10 % is 2.6 of it; the seed is fixed)
    assert elongation == pytest.approx(833.0, rel=0.1)
    # mirrored (-30 degrees) is the same inclination to the loading axis
    assert crack_axis(xy * (1.0, -1.0))[0] == pytest.approx(angle)
    # x and y swapped: 60 degrees
    assert crack_axis(xy[:, ::-1])[0] == pytest.approx(60.0, abs=0.5)
    # a round cloud: no direction (the ratio's sampling error at 20 000 points is ~1.4 %,
    # 0.05 is over 3.5 of it)
    assert crack_axis(rng.normal(0, 1, (20000, 2)))[1] == pytest.approx(1.0, abs=0.05)
    # no axis: too few, coincident or non-finite points
    assert np.isnan(crack_axis(np.zeros((2, 2)))[0])
    assert all(np.isnan(crack_axis(np.ones((5, 2)))))
    bad = xy.copy()
    bad[0, 0] = np.nan
    assert all(np.isnan(crack_axis(bad)))


def test_secondary_amplitude_of_a_curve_with_a_second_peak():
    from cdem.analysis.behaviour import secondary_amplitude

    s = np.repeat([0, 1, 2, 3, 4, 1, 2, 3, 1], 10).astype(float)  # rows of 10 each
    peak = int(np.argmax(s))
    assert secondary_amplitude(s, peak, 4.0) == pytest.approx(0.5)  # 1 -> 3 of a peak of 4
    assert secondary_amplitude(np.array([0, 4, 3, 2, 1, 0], float), 1, 4.0) == 0.0


def _lattice(nx=30, ny=20):
    """A triangular lattice of unit spacing (rows sqrt(3)/2 apart) and its nearest pairs."""
    import numpy as np

    h = np.sqrt(3.0) / 2.0
    pts = np.array([(i + 0.5 * (j % 2), j * h) for j in range(ny) for i in range(nx)], float)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    i, j = np.nonzero(np.triu(np.abs(d - 1.0) < 1e-9, 1))
    return pts, np.column_stack((i, j)), h


def test_band_strain_reads_a_compacting_and_a_shearing_band():
    from cdem.analysis.behaviour import band_strain

    pts, pairs, h = _lattice()
    y = pts[:, 1]
    # a band between rows 8 and 11 (three rows of triangles); its pairs, but for those
    # along its two edges (whose outer triangles would border them), are the "broken"
    # ones. Inside it the lattice is strained by c; outside it moves rigidly. Every
    # triangle with a broken edge lies in the band, so the expected values are exact
    # (to rounding: 1e-12).
    lo, hi = 8 * h, 11 * h
    ya, yb = y[pairs[:, 0]], y[pairs[:, 1]]
    within = (np.minimum(ya, yb) >= lo - 1e-9) & (np.maximum(ya, yb) <= hi + 1e-9)
    on_edge = (np.abs(ya - yb) < 1e-9) & ((np.abs(ya - lo) < 1e-9) | (np.abs(ya - hi) < 1e-9))
    # away from the lattice's ragged left and right ends, where Delaunay joins rows two
    # apart
    xa, xb = pts[pairs[:, 0], 0], pts[pairs[:, 1], 0]
    away = (np.minimum(xa, xb) >= 2.0) & (np.maximum(xa, xb) <= 27.0)
    broken = pairs[within & ~on_edge & away]
    rel = np.clip(y - lo, 0.0, hi - lo)
    c = 0.03
    compact = pts.copy()
    compact[:, 1] -= c * rel  # uniaxial compaction of the band: area strain -c, shear c
    out = band_strain(pts, compact, broken)
    assert out["band_area_strain"] == pytest.approx(-c, abs=1e-12)
    assert out["band_shear"] == pytest.approx(c, abs=1e-12)
    s = 0.05
    sheared = pts.copy()
    sheared[:, 0] += s * rel  # simple shear of the band: no area change, shear s
    out = band_strain(pts, sheared, broken)
    assert out["band_area_strain"] == pytest.approx(0.0, abs=1e-12)
    assert out["band_shear"] == pytest.approx(s, abs=1e-12)
    # a rigid rotation of 1e-3 rad strains nothing: the symmetric part of R - I is
    # (cos a - 1) I, isotropic, so no shear, and det R = 1 (rounding only)
    a = 1e-3
    rot = pts @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    out = band_strain(pts, rot, broken)
    assert abs(out["band_area_strain"]) < 1e-12 and out["band_shear"] < 1e-12
    # the broken pairs' order within a pair does not matter
    again = band_strain(pts, compact, broken[:, ::-1])
    assert again == band_strain(pts, compact, broken)
    # no broken pair: the band is undefined, the sample's strain is still read
    out = band_strain(pts, compact, np.zeros((0, 2), int))
    assert np.isnan(out["band_area_strain"]) and out["band_triangles"] == 0
    assert out["sample_area_strain"] < 0


def test_local_axes_see_each_crack_direction():
    """Two straight cracks of known directions, placed off the box's diagonals: the local
    axes give each one's angle (reference: the construction), and the inclined share
    counts the 55-degree crack and not the 10-degree one."""
    from cdem.analysis.behaviour import inclined_share, local_axes

    t = np.linspace(0.0, 20.0, 200)
    steep = np.column_stack((5.0 + t * np.cos(np.radians(55.0)), t * np.sin(np.radians(55.0))))
    flat = np.column_stack((40.0 + t * np.cos(np.radians(10.0)),
                            60.0 + t * np.sin(np.radians(10.0))))
    a = local_axes(steep)
    assert len(a) == len(steep) and np.allclose(a, 55.0, atol=1e-6)
    b = local_axes(flat)
    assert np.allclose(b, 10.0, atol=1e-6)
    both = local_axes(np.vstack((steep, flat)))
    assert inclined_share(both) == 0.5  # the two cracks, 200 points each
    # a diffuse cloud has few line-like neighbourhoods (40 uniform points rarely reach an
    # elongation of 3)
    rng = np.random.default_rng(0)
    assert len(local_axes(rng.uniform(0, 50, (300, 2)))) < 0.2 * 300
    assert np.isnan(inclined_share(np.empty(0)))
