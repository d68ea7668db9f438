"""Per-tick cost of the drivers' Python side (MPU-9250 burst + ADXL355 data-ready and burst), on stub buses
that answer instantly, and the bus time each transfer needs at the documented clock rates.

Run: python3 benchmarks/bench_drivers.py. The sustainable rate on a Pi Zero 2 W is estimated as
1 / (python_cost * pi_slowdown + bus_time + syscall overheads); the slowdown factor and per-ioctl cost
are stated assumptions (printed), not measurements on a Pi.
"""

import time

from companion.hardware.adxl355 import Adxl355, Adxl355Settings, SpiTransport
from companion.hardware.axes import mounting_matrix
from companion.hardware.mpu9250 import Mpu9250, Mpu9250Settings
from companion.hardware.sampler import SampledImu
from sim.clock import VirtualClock

PI_ZERO2_SLOWDOWN = 8.0        # CPython on a 1 GHz Cortex-A53 vs this machine's core (assumption)
IOCTL_S = 40e-6                # one i2c/spidev ioctl round trip on the Pi Zero 2 W (assumption)
I2C_HZ = (100_000, 400_000)    # Pi default / dtparam=i2c_arm_baudrate=400000
SPI_HZ = 5_000_000


class StubI2c:
    """Answers instantly; the low bytes count up so the stuck-value check sees a live sensor."""

    def __init__(self):
        self.k = 0

    def read_byte_data(self, a, r):
        return {0x75: 0x71, 0x1A: 3, 0x19: 9, 0x1B: 0}.get(r, 0)

    def write_byte_data(self, a, r, v):
        pass

    def read_i2c_block_data(self, a, r, n):
        self.k = (self.k + 1) & 0x0F
        return [0x01, 0x10, 0x00, 0x05 + self.k, 0xFF, 0xF0 - self.k, 0x00, 0x83 + self.k][:n]


class StubSpi:
    def __init__(self):
        self.k = 0

    def xfer2(self, data):
        reg = data[0] >> 1
        if reg in (0, 1, 2):
            return [0, (0xAD, 0x1D, 0xED)[reg]]
        if reg == 0x04:
            return [0, 1]
        if reg == 0x06:
            self.k = (self.k + 1) & 0x0F
            return [0, 0x07, 0x5D, 0x00, 0x10, self.k << 4, 0x00, 0x20, self.k << 4, 0x3E, 0x80, self.k << 4][: len(data)]
        if reg == 0x2C:
            return [0, 0x81]
        if reg == 0x28:
            return [0, 0x05]
        return [0] * len(data)


def main() -> None:
    clock = VirtualClock()
    gyro = Mpu9250(StubI2c(), Mpu9250Settings(), clock)
    gyro.open()
    accel = Adxl355(SpiTransport(StubSpi()), Adxl355Settings(), clock)
    accel.open()
    imu = SampledImu(gyro, accel, clock, 100.0, mounting_matrix(("x", "-y", "-z")), mounting_matrix(("x", "-y", "-z")))
    n = 20000
    imu.acquire(100)
    t0 = time.perf_counter()
    imu.acquire(n)
    py_s = (time.perf_counter() - t0) / n
    i2c_bits = (1 + 1 + 1 + 8) * 9 + 3
    spi_bits = (2 + 12) * 8
    print(f"Python per tick here (gyro burst + accel DATA_RDY + accel burst + frame mapping): {py_s * 1e6:.1f} us")
    for hz in I2C_HZ:
        bus = i2c_bits / hz + spi_bits / SPI_HZ
        pi = py_s * PI_ZERO2_SLOWDOWN + bus + 3 * IOCTL_S
        print(f"I2C {hz / 1000:.0f} kHz, SPI {SPI_HZ / 1e6:.0f} MHz: bus {bus * 1e6:.0f} us per tick; "
              f"Pi Zero 2 W estimate {pi * 1e6:.0f} us per tick -> at most {1 / pi:.0f} Hz (x{PI_ZERO2_SLOWDOWN:g} Python, {IOCTL_S * 1e6:.0f} us per ioctl)")


if __name__ == "__main__":
    main()
