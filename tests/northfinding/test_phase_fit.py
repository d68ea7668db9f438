import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.northfinding.circular import wrap_180
from companion.northfinding.phase_fit import fit_phase_deg, lap_initial_azimuth

A = 3.4e-3
IDX = np.arange(17)
YAW = IDX * 22.5


@pytest.mark.parametrize("heading", list(np.arange(0.0, 360.0, 11.25)) + [0.0, 359.999, 101.25])
def test_pure_cosine_recovers_phase_everywhere_including_wrap(heading):
    rate = A * np.cos(np.radians(YAW + heading))
    assert abs(wrap_180(fit_phase_deg(YAW, rate, A) - heading)) < 1e-6
    lap = lap_initial_azimuth(IDX, YAW, rate, A)
    for v in (lap.first_half_deg, lap.second_half_deg, lap.azimuth_deg):
        assert abs(wrap_180(v - heading)) < 1e-6
        assert 0.0 <= v < 360.0


@settings(max_examples=60)
@given(st.floats(0.0, 360.0, exclude_max=True))
def test_half_lap_fits_recover_any_heading(heading):
    rate = A * np.cos(np.radians(YAW + heading))
    assert abs(wrap_180(lap_initial_azimuth(IDX, YAW, rate, A).azimuth_deg - heading)) < 1e-6


def test_amplitude_mismatch_biases_the_9_point_half_only():
    """docs/method.md 'Caution (fit)': with the fused amplitude ~0.6 A the 8-point half stays unbiased."""
    worst = 0.0
    for heading in np.arange(0.0, 360.0, 5.0):
        rate = 0.6 * A * np.cos(np.radians(YAW + heading))
        lap = lap_initial_azimuth(IDX, YAW, rate, A)
        assert abs(wrap_180(lap.first_half_deg - heading)) < 0.2
        worst = max(worst, abs(wrap_180(lap.second_half_deg - heading)))
    assert 1.0 < worst < 6.0


def test_missing_positions_skipped_and_too_few_give_nan():
    rate = A * np.cos(np.radians(YAW + 30.0))
    rate[[1, 2, 9]] = np.nan
    assert abs(wrap_180(lap_initial_azimuth(IDX, YAW, rate, A).azimuth_deg - 30.0)) < 1e-6
    rate[:7] = np.nan
    lap = lap_initial_azimuth(IDX, YAW, rate, A)
    assert np.isnan(lap.first_half_deg) and abs(wrap_180(lap.azimuth_deg - 30.0)) < 1e-6
    rate[:] = np.nan
    assert np.isnan(lap_initial_azimuth(IDX, YAW, rate, A).azimuth_deg)


def test_fit_needs_two_points():
    with pytest.raises(ValueError):
        fit_phase_deg([0.0], [0.001], A)
