"""Register-level emulations of the rig's devices, serving the simulator's physics, so the real drivers
(companion/hardware) run in CI: an smbus2-like MPU-9250, an spidev/smbus2-like ADXL355 and a gpiod-like
line request that turns coil patterns into steps of a simulated motor.

Each device keeps its register file (writes are stored, reads served from it; reset codes restore the
power-on values) and fills its data registers from `PhysicsSource` at the virtual clock's time of
the read. Fault injection: `fail_next` (that many OSErrors, then normal), `fail_always`, `stuck` (the
data registers freeze), and the identity registers can be overwritten.
"""

import errno

import numpy as np

from companion.hardware import adxl355 as adx
from companion.hardware import mpu9250 as mpu
from companion.hardware.gpio_stepper import SEQUENCES
from companion.domain.units import STANDARD_GRAVITY_MPS2
from sim.recent import append_recent
from sim.world import SimWorld


class PhysicsSource:
    """The world's S-frame readings at the clock's current time, computed once per time and shared by
    both devices (they are sampled together)."""

    def __init__(self, world: SimWorld, sample_period_s: float):
        self.world = world
        self.sample_period_s = float(sample_period_s)
        self._t: float | None = None
        self._reading = None
        self._yaw_deg: float | None = None
        self.motion: tuple[float, float] | None = None
        """The turning stage's (angle at the interval's middle (deg), mean rate (deg/s)) that the last reading
        used, None for a still one: the further chips of an emulated array see the same motion."""

    def now(self):
        """While the yaw stage turns (the emulated GPIO lines step it between samples, hardware/sampler.py
        acquire_turning) the reading is the turning stage's: the table's mean rate since the previous
        reading (the output shaft's angle change over the time between, what a chip averaging since its
        last read sees) and the angle at the interval's middle (sim/turning_stage.py sampled_motion's
        convention). A stage that did not move since, or a reading long after the previous one (a dwell's
        first after a move and its settle: the motion is over), gives the still reading."""
        t = self.world.clock.monotonic_s()
        if t != self._t:
            yaw = self.world.true_yaw_deg()
            since = None if self._t is None else t - self._t
            if since is not None and 0.0 < since <= 1.5 * self.sample_period_s and yaw != self._yaw_deg:
                rate = (yaw - self._yaw_deg) / (t - self._t)
                self.motion = (0.5 * (yaw + self._yaw_deg), rate)
                block = self.world.readings(np.array([t]), self.sample_period_s, yaw_deg=np.array([self.motion[0]]),
                                            table_rate_dps=np.array([rate]))
            else:
                self.motion = None
                block = self.world.readings(np.array([t]), self.sample_period_s)
            self._reading = (block.gyro_dps[0], block.accel_mps2[0], float(block.temp_c[0]))
            self._t, self._yaw_deg = t, yaw
        return self._reading


class _FaultyDevice:
    def __init__(self):
        self.fail_next = 0
        self.fail_always = False
        self.stuck = False
        self.transfers = 0

    def _maybe_fail(self) -> None:
        self.transfers += 1
        if self.fail_always or self.fail_next > 0:
            self.fail_next = max(self.fail_next - 1, 0)
            raise OSError(errno.EREMOTEIO, "Remote I/O error")


class SmbusRegisters(_FaultyDevice):
    """The smbus2 calls of a device at `i2c_address` whose register file is behind _read(reg, n) and
    _write(reg, value): an address that is not the device's gets no ACK."""

    i2c_address: int

    def _read(self, reg: int, n: int) -> list[int]:
        raise NotImplementedError

    def _write(self, reg: int, value: int) -> None:
        raise NotImplementedError

    def _check_address(self, address: int) -> None:
        if address != self.i2c_address:
            raise OSError(errno.EREMOTEIO, f"no ACK from 0x{address:02X}")

    def read_byte_data(self, address: int, reg: int) -> int:
        self._check_address(address)
        self._maybe_fail()
        return self._read(reg, 1)[0]

    def read_i2c_block_data(self, address: int, reg: int, length: int) -> list[int]:
        self._check_address(address)
        self._maybe_fail()
        return self._read(reg, length)

    def write_byte_data(self, address: int, reg: int, value: int) -> None:
        self._check_address(address)
        self._maybe_fail()
        self._write(reg, value)


class EmulatedMpu9250(_FaultyDevice):
    """An smbus2.SMBus-like bus with one MPU-9250 at `address`; chip axes = mounting^T S-frame."""

    def __init__(self, source: PhysicsSource, mounting: np.ndarray, address: int = 0x68, who_am_i: int = mpu.MPU9250_WHO_AM_I):
        super().__init__()
        self.source = source
        self.mounting = np.asarray(mounting, dtype=float)
        self.address = address
        self.regs = bytearray(128)
        self.regs[mpu.WHO_AM_I] = who_am_i
        self.regs[mpu.PWR_MGMT_1] = 0x01
        self.writes: list[tuple[int, int]] = []
        self._frozen: list[int] | None = None

    def _check_address(self, address: int) -> None:
        if address != self.address:
            raise OSError(errno.EREMOTEIO, f"no ACK from 0x{address:02X}")

    def write_byte_data(self, address: int, reg: int, value: int) -> None:
        self._check_address(address)
        self._maybe_fail()
        append_recent(self.writes, (reg, value))
        if reg == mpu.PWR_MGMT_1 and value & mpu.H_RESET:
            who = self.regs[mpu.WHO_AM_I]
            self.regs[:] = bytes(128)
            self.regs[mpu.WHO_AM_I] = who
            self.regs[mpu.PWR_MGMT_1] = 0x01
            return
        self.regs[reg] = value & 0xFF

    def read_byte_data(self, address: int, reg: int) -> int:
        self._check_address(address)
        self._maybe_fail()
        return self.regs[reg]

    def _data_bytes(self) -> list[int]:
        gyro_s, _, temp_c = self.source.now()
        chip = self.mounting.T @ gyro_s
        lsb_per_dps = mpu.GYRO_LSB_PER_DPS / (1 << ((self.regs[mpu.GYRO_CONFIG] >> 3) & 0x03))
        raw = np.clip(np.round(chip * lsb_per_dps), -32768, 32767).astype(int)
        t_raw = int(np.clip(round((temp_c - mpu.TEMP_REFERENCE_C) * mpu.TEMP_LSB_PER_C), -32768, 32767))
        out = []
        for v in (t_raw, *raw):
            v &= 0xFFFF
            out += [v >> 8, v & 0xFF]
        return out

    def read_i2c_block_data(self, address: int, reg: int, length: int) -> list[int]:
        self._check_address(address)
        self._maybe_fail()
        if reg == mpu.TEMP_OUT_H:
            if self._frozen is None or not self.stuck:
                self._frozen = self._data_bytes()
            data = list(self._frozen[:length])
            return data + [0] * (length - len(data))
        return [self.regs[(reg + i) & 0x7F] for i in range(length)]


class EmulatedAdxl355(SmbusRegisters):
    """The ADXL355's register file behind both transports: xfer2() (spidev) and the smbus2 calls."""

    def __init__(self, source: PhysicsSource, mounting: np.ndarray, i2c_address: int = 0x1D):
        super().__init__()
        self.source = source
        self.mounting = np.asarray(mounting, dtype=float)
        self.i2c_address = i2c_address
        self.regs = bytearray(0x30)
        self._power_on()
        self.writes: list[tuple[int, int]] = []
        self.data_ready_misses = 0
        self._frozen: list[int] | None = None

    def _power_on(self) -> None:
        self.regs[:] = bytes(0x30)
        self.regs[adx.DEVID_AD], self.regs[adx.DEVID_MST], self.regs[adx.PARTID] = 0xAD, 0x1D, 0xED
        self.regs[0x03] = 0x01
        self.regs[adx.RANGE] = 0x81
        self.regs[adx.POWER_CTL] = adx.STANDBY

    def set_ids(self, devid_ad: int, devid_mst: int, partid: int) -> None:
        self.regs[adx.DEVID_AD], self.regs[adx.DEVID_MST], self.regs[adx.PARTID] = devid_ad, devid_mst, partid

    def _write(self, reg: int, value: int) -> None:
        append_recent(self.writes, (reg, value))
        if reg == adx.RESET and value == adx.RESET_CODE:
            ids = bytes(self.regs[0:3])
            self._power_on()
            self.regs[0:3] = ids
            return
        if reg in (adx.FILTER, adx.RANGE, adx.POWER_CTL, 0x1E, 0x1F, 0x20, 0x21, 0x22, 0x23, 0x29, 0x2A, 0x2B, 0x2E):
            self.regs[reg] = value & 0xFF

    def _data_bytes(self) -> list[int]:
        _, accel_s_mps2, temp_c = self.source.now()
        specific_force_chip_g = -(self.mounting.T @ accel_s_mps2) / STANDARD_GRAVITY_MPS2
        lsb = adx.LSB_PER_G / (1 << ((self.regs[adx.RANGE] & 0x03) - 1))
        raw = np.clip(np.round(specific_force_chip_g * lsb), -0x80000, 0x7FFFF).astype(int)
        t_raw = int(round(adx.TEMP_INTERCEPT_LSB + adx.TEMP_SLOPE_LSB_PER_C * (temp_c - adx.TEMP_INTERCEPT_C))) & 0x0FFF
        out = [t_raw >> 8, t_raw & 0xFF]
        for v in raw:
            v &= 0xFFFFF
            out += [(v >> 12) & 0xFF, (v >> 4) & 0xFF, (v & 0x0F) << 4]
        return out

    def _read(self, reg: int, n: int) -> list[int]:
        if self.regs[adx.POWER_CTL] & adx.STANDBY and reg in range(adx.TEMP2, 0x11):
            return [0] * n
        if reg == adx.STATUS and n == 1:
            return [adx.DATA_RDY]
        if reg == adx.TEMP2:
            if self._frozen is None or not self.stuck:
                self._frozen = self._data_bytes()
            data = list(self._frozen[:n])
            return data + [0] * (n - len(data))
        return [self.regs[(reg + i) % 0x30] for i in range(n)]

    def xfer2(self, data: list[int]) -> list[int]:
        self._maybe_fail()
        cmd = data[0]
        reg = cmd >> 1
        if cmd & 1:
            return [0] + self._read(reg, len(data) - 1)
        for i, value in enumerate(data[1:]):
            self._write(reg + i, value)
        return [0] * len(data)



class EmulatedLineRequest:
    """A gpiod v2 LineRequest-like object for one motor's four lines. It records every pattern set and
    turns each step along the coil sequence into a step of `motor` (a SimStepper whose own step time is
    zero: the driver's clock sleeps take the time)."""

    def __init__(self, lines, mode: str, motor=None, states_per_step: int = 1):
        self.lines = tuple(lines)
        self.sequence = SEQUENCES[mode]
        self.motor = motor
        self.states_per_step = states_per_step
        self.history: list[tuple[int, int, int, int]] = []
        self.released = False
        self._last_state: int | None = None
        self._partial = 0

    def set_values(self, values: dict) -> None:
        if self.released:
            raise OSError(errno.EBADF, "line request already released")
        if set(values) != set(self.lines):
            raise ValueError(f"set_values for lines {sorted(values)}, request holds {sorted(self.lines)}")
        pattern = tuple(int(bool(getattr(values[line], "value", values[line]))) for line in self.lines)
        append_recent(self.history, pattern)
        if pattern == (0, 0, 0, 0):
            if self.motor is not None:
                self.motor.release()
            return
        state = self.sequence.index(pattern)
        if self._last_state is not None:
            d = (state - self._last_state) % len(self.sequence)
            if d == 1:
                self._partial += 1
            elif d == len(self.sequence) - 1:
                self._partial -= 1
            elif d != 0:
                raise AssertionError(f"pattern {pattern} skips the sequence: a real motor would stall")
            if self.motor is not None and abs(self._partial) >= self.states_per_step:
                self.motor.move(int(np.sign(self._partial)))
                self._partial = 0
        self._last_state = state

    def release(self) -> None:
        self.released = True


class EmulatedInputLineRequest:
    """A gpiod v2 LineRequest-like object for one input line (a home switch): get_value(line) reads the
    simulated switch, active_low applied as the kernel would (the physical level of an open-drain switch
    with a pull-up is low while active)."""

    def __init__(self, line: int, switch, active_low: bool):
        self.line = int(line)
        self.switch = switch
        self.active_low = bool(active_low)
        self.released = False
        self.reads = 0

    def physical_level(self) -> int:
        return int(self.switch.active() != self.active_low)

    def get_value(self, line: int) -> int:
        if self.released:
            raise OSError(errno.EBADF, "line request already released")
        if line != self.line:
            raise ValueError(f"get_value for line {line}, request holds {self.line}")
        self.reads += 1
        return int(self.physical_level() != self.active_low)

    def release(self) -> None:
        self.released = True
