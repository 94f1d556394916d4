"""The first 3D sample and compression (cdem.prep.packing3d, cdem.experiments.uniaxial3d;
docs/model.md section 11.2), on small samples: what a run must hold whatever its size."""

from __future__ import annotations

import numpy as np
import pytest

from cdem.engine.laws.cohesion import CohesionParams
from cdem.errors import PackingError
from cdem.experiments.uniaxial3d import compress3d
from cdem.prep.packing3d import SPHERE_JAMMING, pack_spheres


@pytest.fixture(scope="module")
def packed():
    return pack_spheres(120, 0.52, aspect_ratio=1.5, seed=3)


def test_the_sample_has_its_phi_and_stays_in_its_box(packed):
    s = packed.stats
    assert packed.phi == pytest.approx(0.52, rel=1e-12)        # of the box W x W x H
    assert s["deposit_phi"] < 0.52 and s["final_overlap"] < 0.02
    w, h = packed.box[3], packed.box[5]
    assert h / w == pytest.approx(1.5, rel=1e-12)
    lo = packed.positions - packed.radii[:, None]
    hi = packed.positions + packed.radii[:, None]
    tol = 0.02   # the overlap allowed with walls and platen
    assert (lo > -tol).all() and (hi[:, :2] < w + tol).all() and (hi[:, 2] < h + tol).all()
    assert abs(packed.radii.mean() * 2.0 - 1.0) < 1e-12         # mean diameter 1


def test_bad_3d_packing_input_is_refused():
    with pytest.raises(ValueError, match="beyond the 3D jamming fraction of spheres"):
        pack_spheres(100, SPHERE_JAMMING + 0.01)
    with pytest.raises(ValueError, match="packing.n_particles"):
        pack_spheres(3, 0.5)
    with pytest.raises(PackingError, match="below the deposit's"):
        pack_spheres(100, 0.2)


def test_a_compression_loads_both_platens_alike_and_peaks(packed):
    """Both platens carry the same stress from 30 % of the peak while the loading is
    quasi-static, i.e. up to the first failure (the stress 10 % below its maximum so far,
    past 30 % of the peak; a 120-sphere sample can fail, collapse dynamically and reach a
    higher peak later): over those rows the sums agree to 1 % (force balance of a
    quasi-static sample), each row to 20 % (breakage events load one platen before the
    other: at most 12 % on four packings before the first failure); the stress peaks and
    falls (by a fifth at least: the seated 120-sphere sample softens slowly), bonds break,
    and the summary holds E_M and both lateral Poisson ratios."""
    rows, s = compress3d(packed, CohesionParams(E=1.0, nu=0.25, sigma_r=5e-3), velocity=2e-4,
                         record_every=50, eps_max=0.02)
    loaded = rows.stress_top.cummax() > 0.3 * s["peak_stress"]   # past the start-up
    failed = loaded & (rows.stress_top < 0.9 * rows.stress_top.cummax())
    first_failure = rows.step[failed].min() if failed.any() else rows.step.max()
    pre = rows[(rows.stress_top > 0.3 * s["peak_stress"])
               & (rows.step <= s["peak_step"]) & (rows.step < first_failure)]
    assert len(pre) >= 10
    assert abs(pre.stress_bottom.sum() / pre.stress_top.sum() - 1.0) < 0.01
    np.testing.assert_allclose(pre.stress_bottom, pre.stress_top, rtol=0.2)
    last = rows.iloc[-1]
    assert s["peak_step"] < last.step                                   # a peak, then
    assert last.stress_top < 0.8 * s["peak_stress"]                      # a fall, and the
    assert last.stress_top < 0.3 * s["peak_stress"] or last.strain >= 0.02   # stop's reason
    assert s["E_M"] > 0 and np.isfinite(s["nu_M_x"]) and np.isfinite(s["nu_M_y"])
    assert s["nu_M"] == pytest.approx(0.5 * (s["nu_M_x"] + s["nu_M_y"]))
    assert rows.broken_fraction.iloc[-1] > 0.0
    assert s["damping"] == "implicit"     # dt 0.1 is beyond the explicit limit
