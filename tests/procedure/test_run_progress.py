"""Progress of a run: the fraction of the stop rule's expected time, monotone."""

import math

from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.procedure.stop_rule import PRIOR_TIME_FACTOR, RunProgress

A = horizontal_earth_rate_dps(35.26)


def progress(**kw):
    return RunProgress(kw.get("target", 1.0), kw.get("limit", 14400.0), 2.5e-3, A, 480)


def test_before_the_first_lap_the_bound_sets_the_expected_time():
    p = progress()
    bound_s = (2.5e-3 / (A * math.radians(1.0))) ** 2
    assert p.update(600.0, 600.0, 6) == int(100 * 600.0 / (PRIOR_TIME_FACTOR * bound_s))
    p = progress()
    assert p.update(600.0, 300.0, 3) == int(100 * 600.0 / (PRIOR_TIME_FACTOR * bound_s / 0.5))


def test_with_a_sigma_the_expected_time_scales_as_sigma_squared_and_progress_never_goes_back():
    p = progress()
    assert p.update(1800.0, 1500.0, 16, sigma_deg=2.0) == 25
    assert p.update(2400.0, 2000.0, 24, sigma_deg=3.0) == 25
    assert p.update(3600.0, 3000.0, 40, sigma_deg=1.01) == 98
    assert p.update(3700.0, 3100.0, 41, sigma_deg=0.9) == 99


def test_the_time_limit_caps_the_expected_time_and_without_a_target_it_is_the_measure():
    p = progress(limit=1000.0)
    assert p.update(500.0, 400.0, 4, sigma_deg=10.0) == 50
    p = RunProgress(None, None, 2.5e-3, A, 40)
    assert p.update(100.0, 80.0, 10) == 25
