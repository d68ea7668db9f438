"""Gyro health counts of one dwell (sensor_health.py), each fault built by hand."""

import numpy as np
import pytest

from companion.northfinding.sensor_health import MAX_PLAUSIBLE_RATE_DPS, gyro_health

T = np.arange(200) * 0.01


def _noisy(seed=0):
    return np.random.default_rng(seed).normal([0.01, -0.02, 0.0], 0.05, (200, 3))


def test_a_live_noisy_gyro_has_no_problem():
    h = gyro_health(T, _noisy())
    assert h.problems() == () and h.constant == (False, False) and h.missing_fraction == 0.0


def test_non_finite_and_out_of_range_samples_are_counted():
    g = _noisy()
    g[3, 0], g[4, 0], g[5, 1] = np.nan, np.inf, 2 * MAX_PLAUSIBLE_RATE_DPS
    h = gyro_health(T, g)
    assert h.nonfinite == (2, 0) and h.out_of_range == (0, 1)
    assert h.problems() == ("gyro x: 2 non-finite sample(s)", "gyro y: 1 sample(s) beyond +-4000 deg/s")


def test_a_clipped_output_is_saturated_but_one_large_sample_is_not():
    g = _noisy()
    g[50:60, 0] = 250.0
    assert gyro_health(T, g).problems() == ("gyro x: saturated (5 % of samples at the extreme value)",)
    g = _noisy()
    g[50, 0] = 250.0
    assert gyro_health(T, g).problems() == ()


def test_two_values_are_quantised_one_value_is_constant_not_quantised():
    g = _noisy()
    g[:, 1] = np.where(np.arange(200) % 3 == 0, 0.0, 0.0076)
    assert gyro_health(T, g).problems() == ("gyro y: quantised to 2 distinct values (the noise no longer dithers the output)",)
    g[:, 1] = 0.5
    h = gyro_health(T, g)
    assert h.problems() == () and h.constant == (False, True)


def test_dropouts_are_measured_against_the_median_spacing():
    keep = np.ones(200, bool)
    keep[20:140] = False
    h = gyro_health(T[keep], _noisy()[keep])
    assert h.missing_fraction == pytest.approx(1 - 80 / 200)
    assert h.problems() == ("dropouts: 60 % of the samples missing",)
