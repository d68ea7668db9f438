"""The gyro's cross-axis coupling on the carousel (issue 24's late-drift lead): the table rate's pulse train
through the z coupling is regressed out on the chip's own z gyro (carousel.py TABLE_RATE_REGRESSOR), and the
rotation of the gyro's x-y axes about z, which turning about z cannot see, is in the sigma
(methods.alignment_floor_sd_deg). Simulated rigs with known truth (sim/)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from companion.domain.exceptions import MethodInputError
from companion.northfinding.circular import wrap_180
from companion.northfinding.dwell_stats import summarise_dwells
from companion.northfinding.methods import alignment_floor_sd_deg, estimate_heading
from companion.procedure.carousel import carousel_schedule
from sim.monte_carlo import simulate_dwells
from sim.noise_profile import load_noise_profile
from sim.rig import build_sim_rig
from sim.scenario import SimScenario

CROSS_AXIS = 0.0125  # the ICM-42688-P's +-1.25 %


def _run(seed: int, white_dps_rthz: float, laps: int = 6):
    base = load_noise_profile("ideal")
    profile = replace(base, gyro=replace(base.gyro, misalignment_max_rad=CROSS_AXIS, white_noise_dps_rthz=(white_dps_rthz,) * 3))
    sc = SimScenario(latitude_deg=35.0, true_heading_deg=101.25, profile="ideal", seed=seed)
    matrix = build_sim_rig(sc, profile=profile).world.gyro_matrix
    run = simulate_dwells(sc, laps, carousel_schedule(rate_rpm=10.0), profile=profile)
    return run, summarise_dwells(run.dwells, run.accel_model), matrix


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_noise_free_the_error_is_the_axes_rotation_about_z_and_the_sigma_carries_it(seed):
    run, stats, m = _run(seed, 0.0)
    sensors = {"gyro_g_sensitivity_dps_per_g": 0.0, "gyro_cross_axis_max": CROSS_AXIS}
    r = estimate_heading("kalman", stats, 35.0, run.accel_model, sensors=sensors)
    rotation_deg = math.degrees(0.5 * (m[0, 1] - m[1, 0]))
    # Before the table-rate regressor the pulse train in x and y (3 or 4 steps a sample through the z
    # coupling) weighted the two axes unequally and the error was another mix of m_xy and m_yx (seed 1:
    # +0.49 deg against a rotation of +0.36).
    assert wrap_180(r.heading_deg - run.truth_deg) == pytest.approx(rotation_deg, abs=0.02)
    floor = math.degrees(CROSS_AXIS / math.sqrt(6.0))
    assert r.sigma_deg >= floor
    assert all(s >= floor for s in r.sigma_after_lap_deg)
    assert any("axis alignment" in n for n in r.notes)


def test_the_table_rates_pulse_train_is_not_counted_as_white_noise():
    white = 1.98e-3  # deg/sqrt(s): 0.0198 deg/s a sample at 100 Hz
    run, stats, _ = _run(1, white, laps=4)
    r = estimate_heading("kalman", stats, 35.0, run.accel_model, sensors={"gyro_g_sensitivity_dps_per_g": 0.0})
    note = next(n for n in r.notes if "white noise measured" in n)
    gx = float(note.split("gx ")[1].split(",")[0])
    gy = float(note.split("gy ")[1].split(" ")[0])
    # Without the regressor: the step train's 52.7 / 70.3 deg/s samples through 1.25 % coupling added
    # about 0.03 deg/s a sample to the white level.
    assert gx == pytest.approx(white / math.sqrt(0.01), rel=0.05)
    assert gy == pytest.approx(white / math.sqrt(0.01), rel=0.05)


def test_the_alignment_floor_from_the_sensors_block():
    assert alignment_floor_sd_deg(None) == (0.0, "")
    assert alignment_floor_sd_deg({})[0] == 0.0
    sd, note = alignment_floor_sd_deg({"gyro_cross_axis_max": 0.0125})
    assert sd == pytest.approx(math.degrees(0.0125) / math.sqrt(6.0))
    assert "1.25 %" in note
    with pytest.raises(MethodInputError, match="gyro_cross_axis_max"):
        alignment_floor_sd_deg({"gyro_cross_axis_max": -0.01})
    with pytest.raises(MethodInputError, match="gyro_cross_axis_max"):
        alignment_floor_sd_deg({"gyro_cross_axis_max": "x"})
    assert np.isfinite(sd)


def test_the_alignment_floor_falls_back_to_the_named_parts_data_sheet():
    """A rig's recording names its gyro part (hardware/settings.py sensors_metadata) but may not give the
    figure: the part's data-sheet cross-axis limit then sets the floor, and the note says so."""
    sd, note = alignment_floor_sd_deg({"gyro": "ICM-42688-P"})
    assert sd == pytest.approx(math.degrees(0.0125 / math.sqrt(6.0)))
    assert "ICM-42688-P data sheet" in note
    assert alignment_floor_sd_deg({"gyro": "MPU-9250"})[0] == pytest.approx(math.degrees(0.02 / math.sqrt(6.0)))
    assert alignment_floor_sd_deg({"gyro": "ADIS16470"})[0] == pytest.approx(math.degrees(8.7e-4 / math.sqrt(6.0)))
    assert alignment_floor_sd_deg({"gyro": "ICM-42688-P", "gyro_cross_axis_max": 0.0})[0] == 0.0  # a measured unit's figure wins
    assert alignment_floor_sd_deg({"gyro": "some-other-part"}) == (0.0, "")
