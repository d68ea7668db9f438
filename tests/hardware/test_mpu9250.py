import logging

import numpy as np
import pytest
from hw_support import FixedSource

from companion.domain.exceptions import SensorIdentityError, SensorIOError, SensorReadingError
from companion.hardware import mpu9250 as mpu
from companion.hardware.mpu9250 import Mpu9250, Mpu9250Settings, _int16, temp_raw_to_c
from sim.clock import VirtualClock
from sim.emulated_devices import EmulatedMpu9250

IDENTITY = np.eye(3)


def device(source=None, settings=Mpu9250Settings(), **kw):
    bus = EmulatedMpu9250(source or FixedSource(), IDENTITY, settings.address, **kw)
    return bus, Mpu9250(bus, settings, VirtualClock())


def test_init_sequence_resets_selects_pll_and_configures_range_filter_and_rate():
    bus, dev = device(settings=Mpu9250Settings(dlpf_cfg=4, sample_rate_divider=4))
    assert dev.open() == 0x71
    assert bus.writes == [(mpu.PWR_MGMT_1, 0x80), (mpu.PWR_MGMT_1, 0x01), (mpu.PWR_MGMT_2, 0x00), (mpu.CONFIG, 4), (mpu.SMPLRT_DIV, 4), (mpu.GYRO_CONFIG, 0x00)]
    assert dev.settings.output_rate_hz == 200.0
    assert dev.clock.monotonic_s() >= mpu.RESET_WAIT_S


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("rate", [1.0, -2.5, 100.0])
def test_scaling_and_sign_of_every_axis(axis, rate):
    g = np.zeros(3)
    g[axis] = rate
    _, dev = device(FixedSource(gyro_dps=g))
    dev.open()
    s = dev.read()
    assert s.raw[axis] == round(rate * 131.0)
    np.testing.assert_allclose(s.rate_dps, np.round(g * 131.0) / 131.0)


def test_big_endian_twos_complement():
    assert _int16(0x7F, 0xFF) == 32767
    assert _int16(0x80, 0x00) == -32768
    assert _int16(0xFF, 0xFF) == -1
    assert _int16(0x00, 0x83) == 131


def test_temperature_conversion_of_the_register_map():
    assert temp_raw_to_c(0) == 21.0
    assert temp_raw_to_c(round(333.87 * 4)) == pytest.approx(25.0, abs=0.5 / 333.87)
    _, dev = device(FixedSource(temp_c=30.0))
    dev.open()
    assert dev.read().temp_c == pytest.approx(30.0, abs=0.005)


def test_mpu9255_is_accepted_with_a_warning(caplog):
    _, dev = device(who_am_i=0x73)
    with caplog.at_level(logging.WARNING):
        assert dev.open() == 0x73
    assert "MPU-9255" in caplog.text


def test_wrong_id_names_bus_address_and_value():
    _, dev = device(who_am_i=0x68)
    with pytest.raises(SensorIdentityError, match=r"/dev/i2c-1 address 0x68.*reads 0x68, expected 0x71"):
        dev.open()


def test_a_burst_of_io_errors_is_retried_and_a_permanent_one_reported():
    bus, dev = device()
    dev.open()
    bus.fail_next = 3
    assert dev.read().raw == (0, 0, 0)
    bus.fail_always = True
    with pytest.raises(SensorIOError, match=r"0x68: burst read 0x41.*after 4 attempts"):
        dev.read()


def test_wrong_address_fails_as_io_error_naming_it():
    bus = EmulatedMpu9250(FixedSource(), IDENTITY, 0x69)
    dev = Mpu9250(bus, Mpu9250Settings(address=0x68), VirtualClock())
    with pytest.raises(SensorIOError, match="address 0x68"):
        dev.open()


def test_saturated_reading_is_reported():
    _, dev = device(FixedSource(gyro_dps=(300.0, 0.0, 0.0)))
    dev.open()
    with pytest.raises(SensorReadingError, match="full scale"):
        dev.read()


@pytest.mark.parametrize("bad", [dict(address=0x70), dict(dlpf_cfg=0), dict(dlpf_cfg=7), dict(sample_rate_divider=256)])
def test_settings_are_checked(bad):
    with pytest.raises(ValueError):
        Mpu9250Settings(**bad)
