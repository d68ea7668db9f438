"""Fixed-rate sampling of the gyro and the accelerometer together: the Imu port on real drivers.

Each tick reads the MPU-9250 burst, then the ADXL355 (after its DATA_RDY), and stamps the sample with
the Clock's monotonic time at the read (never wall time: the Pi's clock jumps when NTP or a GPS
sets it). A sample stamped more than half a period after its tick counts as late; a tick that could
not be started before the next one was due (or was due before the previous sample's stamp) is
counted as missed and skipped (no catch-up burst: the timestamps stay honest
and the dwell pipeline uses them). Each block is checked for readings no working sensor gives: a gyro
or accelerometer axis whose raw count does not change over a whole block of at least
STUCK_MIN_SAMPLES (the white noise alone is several LSB per sample on both parts), and a mean
acceleration far from 1 g while the rig is still.

Frames: chip readings are mapped into the S-frame (x forward, y right, z down) by each sensor's
mounting matrix; the accelerometer is reported as the gravity direction (minus the specific force),
so a level still sensor reads about +9.81 m/s^2 on S-frame z, as the Imu port states.
"""

from dataclasses import dataclass

import numpy as np

from companion.exceptions import SensorReadingError
from companion.hardware.adxl355 import Adxl355
from companion.hardware.mpu9250 import Mpu9250
from companion.northfinding.accel_correction import STANDARD_GRAVITY_MPS2
from companion.procedure.ports import Clock, ImuBlock

STUCK_MIN_SAMPLES = 50
GRAVITY_SANITY_G = (0.7, 1.3)
LATE_FRACTION = 0.5


@dataclass(frozen=True)
class SamplingStats:
    """Timing of one acquired block: samples, ticks served late, ticks missed, worst lag (s), and the
    accelerometer's data-ready misses."""

    samples: int
    late: int
    missed: int
    max_lag_s: float
    data_not_ready: int


class SampledImu:
    """Imu port: n samples at sample_rate_hz from an Mpu9250 and an Adxl355 (already open)."""

    def __init__(self, gyro: Mpu9250, accel: Adxl355, clock: Clock, sample_rate_hz: float, gyro_axes: np.ndarray, accel_axes: np.ndarray):
        if not sample_rate_hz > 0:
            raise ValueError(f"sample_rate_hz must be positive, got {sample_rate_hz!r}")
        for name, rate in (("gyro", gyro.settings.output_rate_hz), ("accelerometer", accel.settings.output_rate_hz)):
            if rate < sample_rate_hz:
                raise ValueError(f"sample_rate_hz {sample_rate_hz} exceeds the {name}'s output rate {rate} Hz: samples would repeat")
        self.gyro, self.accel, self.clock = gyro, accel, clock
        self.sample_rate_hz = float(sample_rate_hz)
        self._gyro_axes = np.asarray(gyro_axes, dtype=float)
        self._accel_axes = np.asarray(accel_axes, dtype=float)
        self.last_stats: SamplingStats | None = None

    def acquire(self, n_samples: int) -> ImuBlock:
        n = int(n_samples)
        if n < 1:
            raise ValueError(f"acquire needs at least one sample, got {n_samples!r}")
        dt = 1.0 / self.sample_rate_hz
        t = np.empty(n)
        gyro = np.empty((n, 3))
        accel = np.empty((n, 3))
        temp = np.empty(n)
        graw = np.empty((n, 3), dtype=np.int64)
        araw = np.empty((n, 3), dtype=np.int64)
        late = missed = not_ready = 0
        max_lag = 0.0
        due = self.clock.monotonic_s() + dt
        for i in range(n):
            now = self.clock.monotonic_s()
            while due + dt <= now or (i > 0 and due <= t[i - 1]):
                due += dt
                missed += 1
            if now < due:
                self.clock.sleep_s(due - now)
            g = self.gyro.read()
            if not self.accel.wait_data_ready():
                not_ready += 1
            a = self.accel.read()
            t[i] = self.clock.monotonic_s()
            lag = t[i] - due
            max_lag = max(max_lag, lag)
            if lag > LATE_FRACTION * dt:
                late += 1
            gyro[i] = self._gyro_axes @ g.rate_dps
            accel[i] = -(self._accel_axes @ a.accel_g) * STANDARD_GRAVITY_MPS2
            temp[i] = g.temp_c
            graw[i], araw[i] = g.raw, a.raw
            due += dt
        self.last_stats = SamplingStats(n, late, missed, max_lag, not_ready)
        self._check(graw, araw, accel)
        return ImuBlock(t_s=t, gyro_dps=gyro, accel_mps2=accel, temp_c=temp)

    def _check(self, graw: np.ndarray, araw: np.ndarray, accel_mps2: np.ndarray) -> None:
        n = graw.shape[0]
        if n >= STUCK_MIN_SAMPLES:
            for where, raw in ((self.gyro.where, graw), (self.accel.where, araw)):
                stuck = [axis for axis in range(3) if np.all(raw[:, axis] == raw[0, axis])]
                if stuck:
                    names = ", ".join("xyz"[a] for a in stuck)
                    raise SensorReadingError(f"{where}: chip axis {names} stuck at raw {int(raw[0, stuck[0]])} for {n} samples")
        g_norm = float(np.linalg.norm(accel_mps2.mean(axis=0))) / STANDARD_GRAVITY_MPS2
        if not GRAVITY_SANITY_G[0] <= g_norm <= GRAVITY_SANITY_G[1]:
            raise SensorReadingError(f"{self.accel.where}: mean acceleration {g_norm:.3f} g over {n} samples: not a still sensor on Earth")
