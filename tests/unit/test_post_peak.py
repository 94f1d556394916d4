"""The post-peak stop's rule (cdem.experiments.uniaxial.past_peak, quasi_static)."""

from cdem.experiments.uniaxial import past_peak, quasi_static


def _row(top, bottom, top_mean=None, bottom_mean=None):
    return {"stress_top": top, "stress_bottom": bottom,
            "stress_top_mean": top if top_mean is None else top_mean,
            "stress_bottom_mean": bottom if bottom_mean is None else bottom_mean}


def test_a_row_the_bottom_platen_does_not_carry_is_not_quasi_static():
    assert not quasi_static(_row(1.7e-4, 0.0))
    assert not quasi_static(_row(1.0e-4, 4.9e-5))
    assert quasi_static(_row(1.0e-4, 5.0e-5))
    assert not quasi_static(_row(0.0, 0.0))


def test_the_stop_follows_the_quasi_static_peak_only():
    # the start-up impact: no quasi-static peak yet, whatever the top's rows do
    assert not past_peak(_row(1e-5, 0.0), (-float("inf"), 0), 250, 0.6)
    # after a quasi-static peak of 4.6e-3 at step 1000
    assert not past_peak(_row(3.0e-3, 3.0e-3), (4.6e-3, 1000), 1200, 0.6)
    assert past_peak(_row(2.7e-3, 2.7e-3), (4.6e-3, 1000), 1200, 0.6)
    assert not past_peak(_row(2.7e-3, 2.7e-3), (4.6e-3, 1000), 1000, 0.6)  # at the peak
    assert not past_peak(_row(0.0, 0.0), (4.6e-3, 1000), 1200, 0.0)  # the stop off
