"""Truth and physics of the simulator."""

from dataclasses import replace

import numpy as np
import pytest

from companion.storage.calibration_file import load_accel_calibration
from companion.domain.units import STANDARD_GRAVITY_MPS2
from companion.northfinding.earth_rate import (
    horizontal_earth_rate_dps,
    vertical_earth_rate_dps,
)
from companion.procedure.leveling import level_turntable, tilt_deg
from companion.procedure.schedule import paper_schedule
from companion.storage.recording import read_recording
from sim.noise_profile import load_noise_profile
from sim.rig import build_sim_rig, simulate_recording
from sim.rotations import tilt_of_z_deg
from sim.scenario import SimScenario
from sim.temperature import TemperatureProfile
from sim.vehicle_motion import VehicleMotionSpec

LAT = 35.26


def scenario(**kw):
    base = dict(latitude_deg=LAT, true_heading_deg=101.25, profile="ideal", seed=1, sample_rate_hz=20.0)
    base.update(kw)
    return SimScenario(**base)


@pytest.mark.parametrize("heading", [0.0, 101.25, 200.0, 359.5])
def test_ideal_profile_gives_the_exact_earth_rate_cosine_at_every_position(tmp_path, heading):
    run = simulate_recording(scenario(true_heading_deg=heading), 1, tmp_path / "r", paper_schedule(2.0))
    a, v = horizontal_earth_rate_dps(LAT), vertical_earth_rate_dps(LAT)
    for d in read_recording(run.directory).dwells():
        psi = np.radians(heading + d.yaw_deg)
        np.testing.assert_allclose(d.gyro_dps[:, 0], a * np.cos(psi), atol=1e-9)
        np.testing.assert_allclose(d.gyro_dps[:, 1], -a * np.sin(psi), atol=1e-9)
        np.testing.assert_allclose(d.gyro_dps[:, 2], v, atol=1e-9)
    assert run.leveling.roll_steps == 0 and run.leveling.pitch_steps == 0
    assert read_recording(run.directory).meta.truth_heading_deg == pytest.approx(heading % 360.0, abs=1e-9)


def test_yaw_moves_land_where_commanded():
    rig = build_sim_rig(scenario(), settle_s=0.0)
    for yaw in (22.5, 180.0, 90.0, 360.0, 0.0, 337.5):
        rig.turntable.move_yaw_to(yaw)
        assert rig.world.yaw.output_deg == pytest.approx(yaw, abs=1e-12)
    assert rig.clock.monotonic_s() > 0


def test_moves_take_simulated_time_at_one_step_per_10_ms():
    rig = build_sim_rig(scenario(), settle_s=0.0)
    rig.turntable.move_yaw_to(22.5)
    assert rig.clock.monotonic_s() == pytest.approx(128 * 0.01)


def test_backlash_is_held_on_one_side_by_the_positive_approach():
    rig = build_sim_rig(scenario(yaw_backlash_steps=5.0), settle_s=0.0)
    offsets = []
    for yaw in (22.5, 45.0, 22.5, 0.0, 337.5, 90.0):
        rig.turntable.move_yaw_to(yaw)
        offsets.append(rig.world.yaw.output_deg - yaw)
    assert np.allclose(offsets, offsets[0]) and offsets[0] == pytest.approx(-5 * 360 / 2048)


def test_missed_steps_show_up_as_a_closure_error_at_position_16():
    rig = build_sim_rig(scenario(missed_step_probability=0.01, seed=4), settle_s=0.0)
    rig.turntable.move_yaw_to(0.0)
    for i in range(17):
        rig.turntable.move_yaw_to(22.5 * i)
    closure_deg = rig.world.yaw.output_deg - 360.0
    assert rig.world.yaw.missed_steps > 0
    assert closure_deg == pytest.approx(-rig.world.yaw.missed_steps * 360 / 2048)


def test_base_tilt_is_seen_by_the_accelerometer_and_removed_by_leveling():
    rig = build_sim_rig(scenario(base_tilt_deg=(3.0, -2.0)), settle_s=0.0)
    block = rig.imu.acquire(20)
    roll, pitch, g = tilt_deg(block.accel_mps2, block.temp_c, load_accel_calibration())
    assert roll == pytest.approx(3.0, abs=0.01) and pytest.approx(-2.0, abs=0.01) == pitch and g == pytest.approx(1.0, abs=1e-6)
    result = level_turntable(rig.turntable, rig.imu, load_accel_calibration())
    step = 360 / 512
    assert abs(result.roll_deg) < step and abs(result.pitch_deg) < step
    assert tilt_of_z_deg(rig.world.sensor_to_ned()) < step * np.sqrt(2)


def test_accelerometer_follows_table1_with_temperature():
    model = load_accel_calibration()
    rig = build_sim_rig(scenario(temperature=TemperatureProfile(ambient_c=10.0, steps=((100.0, 20.0),))), settle_s=0.0)
    cold = rig.imu.acquire(20)
    rig.clock.sleep_s(200.0)
    warm = rig.imu.acquire(20)
    for block, temp in ((cold, 10.0), (warm, 30.0)):
        raw_g = block.accel_mps2.mean(axis=0) / STANDARD_GRAVITY_MPS2
        np.testing.assert_allclose(raw_g, model.offset_g(temp) + model.scale(temp) * [0, 0, 1], atol=1e-12)
        assert block.temp_c.mean() == pytest.approx(temp)


def test_gyro_temperature_coefficient_has_the_configured_size():
    ideal = load_noise_profile("ideal")
    coeff = (0.01, -0.02, 0.005)
    profile = replace(ideal, gyro=replace(ideal.gyro, temp_coefficient_dps_per_c=coeff))
    sc = scenario(temperature=TemperatureProfile(ambient_c=25.0, steps=((1000.0, 10.0),)))
    rig = build_sim_rig(sc, settle_s=0.0, profile=profile)
    before = rig.imu.acquire(100).gyro_dps.mean(axis=0)
    rig.clock.sleep_s(1000.0)
    after = rig.imu.acquire(100).gyro_dps.mean(axis=0)
    np.testing.assert_allclose(after - before, 10.0 * np.array(coeff), atol=1e-12)


def test_same_seed_same_recording_different_seed_independent(tmp_path):
    runs = {}
    for name, seed in (("a", 7), ("b", 7), ("c", 8)):
        runs[name] = simulate_recording(scenario(profile="datasheet-mpu9250", seed=seed), 1, tmp_path / name, paper_schedule(3.0))
    a, b, c = ((tmp_path / n / "samples.csv").read_bytes() for n in "abc")
    assert a == b and a != c
    ga = read_recording(tmp_path / "a").gyro_dps[:, 0]
    gc = read_recording(tmp_path / "c").gyro_dps[:, 0]
    ra, rc = ga - np.convolve(ga, np.ones(9) / 9, "same"), gc - np.convolve(gc, np.ones(9) / 9, "same")
    assert abs(np.corrcoef(ra[10:-10], rc[10:-10])[0, 1]) < 0.1


def test_energised_coils_add_vibration_noise():
    sc = scenario(profile="tactical-mems")
    quiet = build_sim_rig(sc, release_coils_when_dwelling=True, settle_s=0.0)
    noisy = build_sim_rig(sc, release_coils_when_dwelling=False, settle_s=0.0)
    for rig in (quiet, noisy):
        rig.turntable.move_yaw_to(22.5)
    sd_quiet = quiet.imu.acquire(2000).gyro_dps[:, 0].std()
    sd_noisy = noisy.imu.acquire(2000).gyro_dps[:, 0].std()
    vib = quiet.world.profile.gyro.vibration_noise_dps
    assert sd_noisy == pytest.approx(np.hypot(sd_quiet, vib), rel=0.1)


def test_coil_heating_warms_the_sensor_while_energised():
    rig = build_sim_rig(scenario(temperature=TemperatureProfile(ambient_c=20.0, coil_heating_c=3.0, coil_heating_tau_s=100.0)),
                        release_coils_when_dwelling=False, settle_s=0.0)
    rig.turntable.move_yaw_to(22.5)
    rig.clock.sleep_s(1000.0)
    assert rig.imu.acquire(10).temp_c.mean() == pytest.approx(23.0, abs=0.01)
    rig.turntable.release_all()
    rig.clock.sleep_s(1000.0)
    assert rig.imu.acquire(10).temp_c.mean() == pytest.approx(20.0, abs=0.01)


def test_vehicle_impulse_shows_in_gyro_and_accel():
    rig = build_sim_rig(scenario(vehicle=VehicleMotionSpec(scripted_impulses_s=(5.0,), impulse_amplitude_deg=1.0)), settle_s=0.0)
    block = rig.imu.acquire(400)
    before = block.t_s < 5.0
    assert np.abs(block.gyro_dps[before] - block.gyro_dps[0]).max() < 1e-9
    assert np.abs(block.gyro_dps[~before]).max() > 1.0
    assert rig.world.vehicle.is_disturbed(6.0) and not rig.world.vehicle.is_disturbed(4.0)


def test_bobbing_moves_the_gravity_vector():
    rig = build_sim_rig(scenario(vehicle=VehicleMotionSpec(bobbing_amplitude_deg=(0.5, 0.3, 0.0), bobbing_period_s=5.0)), settle_s=0.0)
    block = rig.imu.acquire(400)
    assert block.accel_mps2[:, 1].std() > 0.02
    assert block.gyro_dps[:, 0].std() > 0.2


def test_outlier_spikes_have_the_configured_rate_and_size():
    ds = load_noise_profile("datasheet-mpu9250")
    profile = replace(ds, gyro=replace(ds.gyro, outlier_probability=0.01))
    rig = build_sim_rig(scenario(), settle_s=0.0, profile=profile)
    g = rig.imu.acquire(100000).gyro_dps
    spikes = np.abs(g - np.median(g, axis=0)) > 0.8
    assert spikes.sum() == pytest.approx(100000 * 0.01, rel=0.15)
    assert np.abs(g - np.median(g, axis=0)).max() <= 1.5 * ds.gyro.outlier_magnitude_dps + 0.6
