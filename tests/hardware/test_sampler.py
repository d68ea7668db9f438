import numpy as np
import pytest
from hw_support import FixedSource, rig_settings

from companion.domain.exceptions import SensorReadingError
from companion.hardware.rig import RigBuses, open_rig
from sim.clock import VirtualClock
from sim.emulated_devices import EmulatedAdxl355, EmulatedLineRequest, EmulatedMpu9250

G = 9.80665


def rig(source, clock=None, **pi):
    settings = rig_settings(**pi)
    from companion.hardware.axes import mounting_matrix

    mpu = EmulatedMpu9250(source, mounting_matrix(settings.gyro.axes))
    adxl = EmulatedAdxl355(source, mounting_matrix(settings.accel.axes))
    lines = [EmulatedLineRequest(w.lines, w.mode) for w in (settings.roll, settings.pitch, settings.yaw)]
    return mpu, adxl, open_rig(settings, RigBuses(mpu, adxl, *lines), clock or VirtualClock())


def test_level_still_sensor_reads_plus_g_on_s_frame_z_and_the_rates_it_was_given():
    src = FixedSource(gyro_dps=(0.01, -0.02, 0.5), accel_mps2=(0.0, 0.0, G), temp_c=24.0)
    _, _, r = rig(src)
    block = r.imu.acquire(20)
    np.testing.assert_allclose(block.accel_mps2.mean(axis=0), [0, 0, G], atol=1e-4)
    np.testing.assert_allclose(block.gyro_dps.mean(axis=0), [0.01, -0.02, 0.5], atol=0.5 / 131)
    np.testing.assert_allclose(np.diff(block.t_s), 0.01, atol=1e-9)
    assert r.imu.last_stats.missed == 0 and r.imu.last_stats.late == 0


def test_late_and_missed_ticks_are_counted():
    clock = VirtualClock()
    src = FixedSource()
    mpu, _, r = rig(src, clock)
    original = mpu.read_i2c_block_data
    calls = {"n": 0}

    def slow(address, reg, length):
        calls["n"] += 1
        if calls["n"] == 5:
            clock.sleep_s(0.033)
        if calls["n"] == 10:
            clock.sleep_s(0.007)
        return original(address, reg, length)

    mpu.read_i2c_block_data = slow
    block = r.imu.acquire(20)
    st = r.imu.last_stats
    assert st.missed == 3 and st.late == 2
    assert block.n_samples == 20 and np.all(np.diff(block.t_s) > 0)


def test_stuck_gyro_axis_is_reported():
    mpu, _, r = rig(FixedSource())
    mpu.stuck = True
    with pytest.raises(SensorReadingError, match=r"MPU-9250 .* stuck"):
        r.imu.acquire(60)


def test_impossible_gravity_is_reported():
    src = FixedSource(accel_mps2=(0.0, 0.0, 0.3 * G))
    _, _, r = rig(src)
    with pytest.raises(SensorReadingError, match="not a still sensor"):
        r.imu.acquire(10)


def test_sample_rate_above_the_device_rate_is_refused():
    from companion.domain.exceptions import ConfigError

    with pytest.raises(ConfigError, match="sample_rate_hz"):
        rig_settings(sample_rate_hz=500.0)
