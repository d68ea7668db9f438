import numpy as np
import pytest
from hw_support import FixedSource

from companion.domain.exceptions import SensorIdentityError, SensorIOError, SensorReadingError
from companion.hardware import adxl355 as adx
from companion.hardware.adxl355 import (
    Adxl355,
    Adxl355Settings,
    I2cTransport,
    SpiTransport,
    accel_20bit,
)
from sim.clock import VirtualClock
from sim.emulated_devices import EmulatedAdxl355

G = 9.80665


def device(source=None, transport="spi", **settings):
    s = Adxl355Settings(transport=transport, **settings)
    emu = EmulatedAdxl355(source or FixedSource(), np.eye(3), s.i2c_address)
    t = SpiTransport(emu) if transport == "spi" else I2cTransport(emu, s.i2c_address)
    return emu, Adxl355(t, s, VirtualClock())


@pytest.mark.parametrize("b3,b2,b1,value", [
    (0x7F, 0xFF, 0xF0, 0x7FFFF), (0x80, 0x00, 0x00, -0x80000), (0xFF, 0xFF, 0xF0, -1), (0x00, 0x00, 0x10, 1),
    (0x3E, 0x80, 0x00, 256000), (0x00, 0x00, 0x0F, 0),
])
def test_20_bit_assembly_edge_cases(b3, b2, b1, value):
    assert accel_20bit(b3, b2, b1) == value


def test_spi_command_byte_is_register_shifted_with_read_bit():
    sent = []

    class Spy:
        def xfer2(self, data):
            sent.append(list(data))
            return [0] * len(data)

    t = SpiTransport(Spy())
    t.read(0x08, 9)
    t.write(0x2D, 0x00)
    assert sent == [[0x11] + [0] * 9, [0x5A, 0x00]]


@pytest.mark.parametrize("transport", ["spi", "i2c"])
def test_init_checks_ids_sets_2g_filter_and_measurement_mode(transport):
    emu, dev = device(transport=transport, odr_lpf=6, hpf_corner=1)
    assert dev.open() == (0xAD, 0x1D, 0xED)
    assert emu.writes[0] == (adx.RESET, 0x52)
    assert emu.regs[adx.RANGE] == 0x81
    assert emu.regs[adx.FILTER] == 0x16
    assert emu.regs[adx.POWER_CTL] & adx.STANDBY == 0
    assert dev.settings.output_rate_hz == 62.5


@pytest.mark.parametrize("which,reg", [(0, 0x00), (1, 0x01), (2, 0x02)])
def test_wrong_id_names_the_register_and_value(which, reg):
    emu, dev = device()
    ids = [0xAD, 0x1D, 0xED]
    ids[which] = 0x00
    emu.set_ids(*ids)
    with pytest.raises(SensorIdentityError, match=rf"/dev/spidev0.0: id register 0x{reg:02X} reads 0x00"):
        dev.open()


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("g_value", [1.0, -0.5, 0.25])
def test_scaling_and_sign_of_every_axis(axis, g_value):
    gravity_dir = np.zeros(3)
    gravity_dir[axis] = g_value * G
    _, dev = device(FixedSource(accel_mps2=gravity_dir))
    dev.open()
    s = dev.read()
    # the chip reads specific force: minus the gravity direction
    assert s.raw[axis] == round(-g_value * 256000)
    assert s.accel_g[axis] == pytest.approx(-g_value, abs=1 / 256000)


def test_temperature_conversion():
    _, dev = device(FixedSource(temp_c=35.0))
    dev.open()
    assert dev.read().temp_c == pytest.approx(35.0, abs=0.06)


def test_data_ready_is_polled():
    _, dev = device()
    dev.open()
    assert dev.wait_data_ready()


def test_full_scale_reading_is_reported():
    _, dev = device(FixedSource(accel_mps2=(0.0, 0.0, 2.5 * G)))
    dev.open()
    with pytest.raises(SensorReadingError, match="full scale"):
        dev.read()


def test_io_errors_retried_then_reported_with_the_bus():
    emu, dev = device()
    dev.open()
    emu.fail_next = 2
    dev.read()
    emu.fail_always = True
    with pytest.raises(SensorIOError, match="/dev/spidev0.0: read 0x06"):
        dev.read()


@pytest.mark.parametrize("bad", [dict(transport="usb"), dict(transport="i2c", i2c_address=0x1E), dict(odr_lpf=11), dict(hpf_corner=7),
                                 dict(spi_speed_hz=20_000_000)])
def test_settings_are_checked(bad):
    with pytest.raises(ValueError):
        Adxl355Settings(**bad)
