"""Assemble the rig from its settings and bus objects: drivers opened, the Imu and Turntable ports.

`open_rig` takes the bus objects, so the same assembly serves the Pi (`open_pi_buses`: smbus2, spidev,
gpiod) and the register-level emulations (sim/emulated_rig.py).
"""

from dataclasses import dataclass, field

from companion.hardware.adxl355 import Adxl355, I2cTransport, SpiTransport
from companion.hardware.axes import mounting_matrix
from companion.hardware.gpio_stepper import GpioStepper, request_stepper_lines
from companion.hardware.mpu9250 import Mpu9250
from companion.hardware.sampler import SampledImu
from companion.hardware.settings import RigSettings
from companion.procedure.ports import Clock
from companion.procedure.turntable import Turntable


@dataclass
class RigBuses:
    """The opened bus objects: i2c (smbus2.SMBus-like) for the gyro, accel (spidev- or smbus2-like) and one
    gpiod line request per motor."""

    i2c: object
    accel: object
    roll: object
    pitch: object
    yaw: object
    closers: list = field(default_factory=list)


@dataclass
class HardwareRig:
    gyro: Mpu9250
    accel: Adxl355
    imu: SampledImu
    steppers: tuple[GpioStepper, GpioStepper, GpioStepper]
    buses: RigBuses

    def turntable(self, clock: Clock, release_coils_when_dwelling: bool, settle_s: float) -> Turntable:
        roll, pitch, yaw = self.steppers
        return Turntable(roll, pitch, yaw, clock, release_coils_when_dwelling, settle_s=settle_s)

    def close(self) -> None:
        for s in self.steppers:
            s.close()
        for c in self.buses.closers:
            c()


def open_rig(settings: RigSettings, buses: RigBuses, clock: Clock, open_devices: bool = True) -> HardwareRig:
    gyro = Mpu9250(buses.i2c, settings.gyro, clock)
    a = settings.accel
    transport = SpiTransport(buses.accel) if a.transport == "spi" else I2cTransport(buses.accel, a.i2c_address)
    accel = Adxl355(transport, a, clock)
    if open_devices:
        gyro.open()
        accel.open()
    imu = SampledImu(gyro, accel, clock, settings.sample_rate_hz, mounting_matrix(settings.gyro.axes), mounting_matrix(a.axes))
    steppers = tuple(GpioStepper(req, w, clock) for req, w in ((buses.roll, settings.roll), (buses.pitch, settings.pitch), (buses.yaw, settings.yaw)))
    return HardwareRig(gyro, accel, imu, steppers, buses)


def open_pi_buses(settings: RigSettings) -> RigBuses:
    """Open /dev/i2c-N, /dev/spidevB.D (mode 0) and the GPIO lines. Only on the Pi."""
    import smbus2

    i2c = smbus2.SMBus(settings.gyro.i2c_bus)
    closers = [i2c.close]
    a = settings.accel
    if a.transport == "spi":
        import spidev

        spi = spidev.SpiDev()
        spi.open(a.spi_bus, a.spi_device)
        spi.mode = 0
        spi.max_speed_hz = a.spi_speed_hz
        accel_bus = spi
        closers.append(spi.close)
    else:
        accel_bus = i2c if a.i2c_bus == settings.gyro.i2c_bus else smbus2.SMBus(a.i2c_bus)
        if accel_bus is not i2c:
            closers.append(accel_bus.close)
    lines = [request_stepper_lines(w) for w in (settings.roll, settings.pitch, settings.yaw)]
    return RigBuses(i2c, accel_bus, *lines, closers=closers)
