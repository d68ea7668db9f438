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


def _still_accel(seed=1):
    return np.random.default_rng(seed).normal([0.1, -0.2, 9.8], 0.01, (200, 3))


def test_a_still_accelerometer_and_a_room_temperature_have_no_problem():
    h = gyro_health(T, _noisy(), _still_accel(), np.full(200, 25.0))
    assert h.problems() == () and h.accel_mean_g == pytest.approx(1.0, abs=0.01)


def test_impossible_accelerometer_and_temperature_cells_are_named_by_column():
    a = _still_accel()
    a[3, 0], a[5, 2], a[7, 1] = 1e308, np.nan, -200.0
    temp = np.full(200, 25.0)
    temp[9] = 1e308
    assert gyro_health(T, _noisy(), a, temp).problems() == (
        "accelerometer ax_mps2: 1 sample(s) beyond +-157 m/s^2 (+-16 g)",
        "accelerometer ay_mps2: 1 sample(s) beyond +-157 m/s^2 (+-16 g)",
        "accelerometer az_mps2: 1 non-finite sample(s)",
        "temperature temp_c: 1 sample(s) not finite or beyond +-200 degC",
    )


@pytest.mark.parametrize("scale, mean_g", [(0.0, "0"), (0.5, "0.5"), (1.5, "1.5")])
def test_a_still_dwell_whose_mean_specific_force_is_not_about_one_g_is_a_fault(scale, mean_g):
    (problem,) = gyro_health(T, _noisy(), scale * _still_accel()).problems()
    assert problem.startswith(f"accelerometer: the still dwell's mean specific force is {mean_g}")


def test_without_accelerometer_and_temperature_only_the_gyro_is_judged():
    h = gyro_health(T, _noisy())
    assert (h.accel_nonfinite, h.accel_out_of_range, h.accel_mean_g, h.temp_bad) == ((0, 0, 0), (0, 0, 0), 1.0, 0)
