"""Yaw backlash on the carousel (carousel.py leg_slack_deg, estimate_backlash, yaw_offset_cross): the count
is exact turning positively (the mark is approached positively), a counter-clockwise leg's table stands
the backlash ahead of its count; measured from the z gyro and removed, the ideal profile's bias is gone."""

import numpy as np
import pytest

from companion.northfinding.carousel import _chunk, fit_chunks, chunk_observations, leg_start_count_deg, white_variances, yaw_offset_cross
from companion.northfinding.circular import wrap_180
from companion.northfinding.dwell_stats import summarise_dwells
from companion.northfinding.methods import estimate_heading
from companion.procedure.carousel import CAROUSEL_GEAR_RATIO, carousel_schedule
from sim.monte_carlo import simulate_dwells
from sim.scenario import SimScenario

STEP_DEG = 360.0 / (2048 * CAROUSEL_GEAR_RATIO / 64.0)


def _ideal_run(backlash_steps: float, rpm: float = 10.0):
    sc = SimScenario(latitude_deg=35.0, true_heading_deg=101.25, profile="ideal", seed=1, yaw_backlash_steps=backlash_steps)
    run = simulate_dwells(sc, 6, carousel_schedule(rate_rpm=rpm))
    return run, summarise_dwells(run.dwells, run.accel_model)


@pytest.mark.parametrize("rpm", [8.0, 14.0])
def test_ideal_profile_with_3_steps_of_backlash_has_no_heading_bias(rpm):
    run, stats = _ideal_run(3.0, rpm)
    r = estimate_heading("kalman", stats, 35.0, run.accel_model, sensors={"gyro_g_sensitivity_dps_per_g": 0.0})
    assert abs(wrap_180(r.heading_deg - run.truth_deg)) < 0.01
    note = next(n for n in r.notes if "backlash" in n)
    measured = float(note.split("measured ")[1].split(" deg")[0])
    assert measured == pytest.approx(3 * STEP_DEG, abs=0.01)
    # Without the offset the same legs give half the backlash as a bias (what the estimator did before).
    obs = [o for d in stats for o in chunk_observations(d.carousel, 35.0)]
    plain = fit_chunks(obs, 0.0, white_variances(obs))
    assert wrap_180(plain.heading_deg - run.truth_deg) == pytest.approx(1.5 * STEP_DEG, abs=0.03)


def test_without_backlash_the_measured_backlash_is_zero_and_the_slack_is_the_rotors_lag():
    run, stats = _ideal_run(0.0)
    slacks = [d.carousel.slack_deg for d in stats]
    assert np.allclose(slacks, slacks[0], atol=1e-3)
    assert 0.0 < slacks[0] < STEP_DEG  # the rotor's ramp within a step, the same each way
    r = estimate_heading("kalman", stats, 35.0, run.accel_model, sensors={"gyro_g_sensitivity_dps_per_g": 0.0})
    assert abs(wrap_180(r.heading_deg - run.truth_deg)) < 1e-3


def test_the_start_count_of_a_leg_follows_from_its_track():
    # 3.4 steps a sample: step k at k T, samples at j dt: the first sample holds floor(3.4) + 1 = 4 steps.
    j = np.arange(1, 200)
    issued = np.floor(j * 3.4 - 1e-12) + 1
    track = 100 * STEP_DEG + STEP_DEG * issued
    assert leg_start_count_deg(track) == pytest.approx(100 * STEP_DEG, abs=1e-6)
    assert leg_start_count_deg(-track) == pytest.approx(-100 * STEP_DEG, abs=1e-6)
    assert leg_start_count_deg(np.linspace(0.0, 360.0, 200)) is None  # not a count of steps


def test_a_yaw_offset_on_a_chunks_cross_products_equals_summarising_the_offset_yaw():
    rng = np.random.default_rng(4)
    n = 400
    t = np.linspace(0.0, 6.0, n)
    yaw = np.linspace(0.0, 360.0, n)
    roll, pitch, temp = rng.normal(0, 0.03, n), rng.normal(0, 0.03, n), rng.normal(0, 1, n)
    gx, gy = rng.normal(0, 1, n), rng.normal(0, 1, n)
    a = _chunk(t, yaw, roll, pitch, temp, gx, gy, t[0], t[-1], yaw[0], yaw[-1], 0.9)
    b = _chunk(t, yaw + 0.7, roll, pitch, temp, gx, gy, t[0], t[-1], yaw[0], yaw[-1], 0.9)
    assert np.allclose(yaw_offset_cross(a.cross, 0.7), b.cross, atol=1e-8 * np.abs(b.cross).max())
