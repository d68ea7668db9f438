"""Our estimator ('kalman') on simulated recordings with known truth."""

import numpy as np
import pytest

from companion.storage.calibration_file import load_accel_calibration
from companion.domain.exceptions import MethodInputError
from companion.northfinding.circular import wrap_180
from companion.domain.dwell import dwell_of
from companion.northfinding.kalman_method import estimate_kalman
from companion.northfinding.methods import estimate_heading
from companion.procedure.schedule import Schedule, paper_schedule
from companion.northfinding.dwell_stats import summarise_dwells
from sim.monte_carlo import simulate_dwells
from sim.scenario import SimScenario
from sim.vehicle_motion import VehicleMotionSpec

LAT = 35.26
TACTICAL_G = 1e-3


def _run(profile, laps, heading=101.25, seed=3, schedule=None, **kw):
    sc = SimScenario(latitude_deg=LAT, true_heading_deg=heading, profile=profile, seed=seed, sample_rate_hz=50.0, **kw)
    dwells, truth = simulate_dwells(sc, laps, schedule or paper_schedule(10.0))[:2]
    return dwells, truth


def _with_noise(dwells, seed=0, sd=1e-4):
    """The ideal profile has no noise to measure; add a little white noise so the filter has a scale."""
    rng = np.random.default_rng(seed)
    return [dwell_of(d.lap, d.position, d.yaw_deg, d.t_s, d.gyro_dps + rng.normal(0, sd, d.gyro_dps.shape), d.accel_mps2, d.temp_c) for d in dwells]


@pytest.mark.parametrize("heading", [0.5, 101.25, 230.0, 359.5])
def test_near_noise_free_data_gives_the_truth_including_tilt(heading):
    dwells, truth = _run("ideal", 1, heading=heading, base_tilt_deg=(2.0, -1.5), sensor_mount_tilt_deg=(0.3, -0.2))
    r = estimate_kalman(summarise_dwells(_with_noise(dwells), load_accel_calibration()), LAT, load_accel_calibration(), 0.0)
    assert abs(wrap_180(r.heading_deg - truth)) < 0.2
    assert r.sigma_deg < 0.2 and r.method == "kalman"


def test_any_schedule_is_accepted():
    sched = Schedule((0.0, 180.0, 90.0, 270.0, 45.0, 225.0, 135.0, 315.0), 10.0, "pairs")
    dwells, truth = _run("ideal", 1, heading=40.0, schedule=sched)
    r = estimate_kalman(summarise_dwells(_with_noise(dwells), load_accel_calibration()), LAT, load_accel_calibration(), 0.0)
    assert abs(wrap_180(r.heading_deg - truth)) < 0.2


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_noisy_estimate_lies_within_its_own_sigma(seed):
    dwells, truth = _run("tactical-mems", 3, seed=seed)
    r = estimate_kalman(summarise_dwells(dwells, load_accel_calibration()), LAT, load_accel_calibration(), TACTICAL_G)
    assert 0.1 < r.sigma_deg < 10.0
    assert abs(wrap_180(r.heading_deg - truth)) < 4.0 * r.sigma_deg
    assert len(r.heading_after_lap_deg) == 3 and r.sigma_after_lap_deg[-1] < r.sigma_after_lap_deg[0]


def test_a_disturbed_dwell_is_left_out_and_reported():
    dwells, truth = _run("tactical-mems", 2, vehicle=VehicleMotionSpec(scripted_impulses_s=(300.0,), impulse_amplitude_deg=2.0))
    r = estimate_kalman(summarise_dwells(dwells, load_accel_calibration()), LAT, load_accel_calibration(), TACTICAL_G)
    missing = r.positions_missing
    assert missing and all("disturbed" in p.missing_reason for p in missing)
    assert abs(wrap_180(r.heading_deg - truth)) < 4.0 * r.sigma_deg


def test_outlier_position_has_bounded_influence():
    """A dwell offset by six times the Earth-rate signal moves the heading by less than 2 sigma (Huber)."""
    dwells, truth = _run("tactical-mems", 2, seed=4)
    clean = estimate_kalman(summarise_dwells(dwells, load_accel_calibration()), LAT, load_accel_calibration(), TACTICAL_G)
    d = dwells[5]
    bad = dwell_of(d.lap, d.position, d.yaw_deg, d.t_s, d.gyro_dps + [0.02, 0.0, 0.0], d.accel_mps2, d.temp_c)
    hit = estimate_kalman(summarise_dwells(dwells[:5] + [bad] + dwells[6:], load_accel_calibration()), LAT, load_accel_calibration(), TACTICAL_G)
    assert abs(wrap_180(hit.heading_deg - clean.heading_deg)) < 2.0 * clean.sigma_deg


def test_too_few_headings_is_refused():
    dwells, _ = _run("ideal", 1, schedule=Schedule((0.0, 180.0), 5.0, "two"))
    with pytest.raises(MethodInputError, match="3 or more distinct headings"):
        estimate_kalman(summarise_dwells(_with_noise(dwells), load_accel_calibration()), LAT, load_accel_calibration(), 0.0)


def test_missing_g_sensitivity_figure_comes_from_the_recorded_gyro_parts_data_sheet_and_says_so():
    dwells, truth = _run("tactical-mems", 1)
    r = estimate_heading("kalman", summarise_dwells(dwells, load_accel_calibration()), LAT, load_accel_calibration(), sensors={"gyro": "MPU-9250"})
    assert any("MPU-9250 data sheet 0.1 deg/s/g" in n for n in r.notes)
    assert r.sigma_deg > estimate_kalman(summarise_dwells(dwells, load_accel_calibration()), LAT, load_accel_calibration(), TACTICAL_G).sigma_deg
    adis = estimate_heading("kalman", summarise_dwells(dwells, load_accel_calibration()), LAT, load_accel_calibration(), sensors={"gyro": "ADIS16470"})
    assert any("ADIS16470 data sheet 0.009 deg/s/g" in n for n in adis.notes)


@pytest.mark.parametrize("sensors, match", [({}, r"neither sensors\.gyro_g_sensitivity_dps_per_g nor sensors\.gyro \(the part\)"),
                                            ({"gyro": "L3GD20"}, "unknown gyro part 'L3GD20'")])
def test_a_recording_that_names_no_known_gyro_and_no_figure_is_refused(sensors, match):
    dwells, _ = _run("tactical-mems", 1)
    with pytest.raises(MethodInputError, match=match):
        estimate_heading("kalman", summarise_dwells(dwells, load_accel_calibration()), LAT, load_accel_calibration(), sensors=sensors)


def test_a_non_finite_g_sensitivity_is_refused():
    dwells, _ = _run("tactical-mems", 1)
    with pytest.raises(MethodInputError, match="g_sensitivity_dps_per_g must be a finite number"):
        estimate_kalman(summarise_dwells(dwells, load_accel_calibration()), LAT, load_accel_calibration(), float("nan"))
