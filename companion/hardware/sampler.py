"""Fixed-rate sampling of the gyro and the accelerometer together: the Imu port on real drivers.

Each tick reads the gyro (its part's driver: one burst or FIFO drain; a gyro array's chips one after the
other, chip 0 first), then the ADXL355 (after its DATA_RDY), and stamps the sample with
the Clock's monotonic time at the read (never wall time: the Pi's clock jumps when NTP or a GPS
sets it). A sample stamped more than half a period after its tick counts as late; a tick that could
not be started before the next one was due (or was due before the previous sample's stamp) is
counted as missed and skipped (no catch-up burst: the timestamps stay honest
and the dwell pipeline uses them). Each block is checked for readings no working sensor gives: a gyro
or accelerometer axis whose raw count has not changed for STUCK_MIN_SAMPLES samples in a row, across
blocks (the white noise alone is several LSB per sample on both parts), and a mean
acceleration far from 1 g while the rig is still.

A gyro array: every chip is read in every tick, so chip k's sample i and chip 0's cover the same tick (a
FIFO read averages the packets since the chip's previous read, so the chips' averaging windows are the
same tick period, offset by the few hundred microseconds the reads of the chips before it take). The
block carries them all (ImuBlock.array_gyro_dps (n, G, 3), array_temp_c (n, G)) and chip 0 also in
gyro_dps / temp_c. A chip that fails is named by its index and place (the drivers' `where`, gyro_parts.label_chip).

While the yaw stage turns (`acquire_turning`, a carousel leg: procedure/carousel.py TurningImu) the
sampler is also the stepper's clock: step k of the leg is due at t0 + k * step_period_s (the simulator's
convention, sim/turning_stage.py TurningLeg), and while it waits for a sample's tick it issues every step
due by then (GpioStepper.step_now: the coil states without the driver's own sleep), sleeping to whichever
comes first, the next step or the tick; the steps still due after the last sample are issued on their
times before it returns. Each sample is tagged with the steps issued by its stamp, so the yaw track and
the samples share one time base, on the Pi as on the emulated rig. A step issued more than one step
period after its due time (a read took too long, the process was descheduled) is counted
(SamplingStats.late_steps, worst lateness late_step_max_s): the stage then turned slower than planned
for a moment, which the step tags still describe.

Frames: chip readings are mapped into the S-frame (x forward, y right, z down) by each sensor's
mounting matrix; the accelerometer is reported as the gravity direction (minus the specific force),
so a level still sensor reads about +9.81 m/s^2 on S-frame z, as the Imu port states.
"""

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from companion.domain.exceptions import SensorReadingError
from companion.hardware.adxl355 import Adxl355
from companion.hardware.gyro_parts import GyroDriver
from companion.domain.units import STANDARD_GRAVITY_MPS2
from companion.domain.ports import Clock, ImuBlock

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
    steps: int = 0
    """Yaw steps issued during the block (a turning acquisition), and of them those issued more than one
    step period late, with the worst lateness (s)."""
    late_steps: int = 0
    late_step_max_s: float = 0.0


def raw_run_lengths(raw: np.ndarray, last_raw: np.ndarray, last_run: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For raw counts (n, k) read after a block that ended at last_raw (k,) with runs of last_run (k,)
    equal values: (run (n, k), the run length of each sample's value so far, counted across blocks; the
    runs at the block's end; its last raw counts). Every run in the block is seen, not only one still
    going at its end (the stuck check reports any of STUCK_MIN_SAMPLES or more)."""
    n = raw.shape[0]
    changed = raw != np.vstack([last_raw[None, :], raw[:-1]])
    rows = np.arange(n)[:, None]
    start = np.maximum.accumulate(np.where(changed, rows, -1), axis=0)
    run = np.where(start >= 0, rows - start + 1, last_run[None, :] + rows + 1)
    return run, run[-1].copy(), raw[-1].copy()


class SampledImu:
    """Imu port: n samples at sample_rate_hz from a gyro driver (gyro_parts.py), or a sequence of them (a
    gyro array, chip 0 first, with one mounting matrix each), and an Adxl355 (all already open)."""

    def __init__(self, gyro: GyroDriver | Sequence[GyroDriver], accel: Adxl355, clock: Clock, sample_rate_hz: float, gyro_axes,
                 accel_axes: np.ndarray):
        if not sample_rate_hz > 0:
            raise ValueError(f"sample_rate_hz must be positive, got {sample_rate_hz!r}")
        gyros = tuple(gyro) if isinstance(gyro, Sequence) else (gyro,)
        axes = np.asarray(gyro_axes, dtype=float)
        axes = axes.reshape(1, 3, 3) if axes.shape == (3, 3) else axes
        if axes.shape != (len(gyros), 3, 3):
            raise ValueError(f"{len(gyros)} gyro chips need {len(gyros)} mounting matrices, got an array of shape {axes.shape}")
        for name, rate in [(g.where, g.settings.output_rate_hz) for g in gyros] + [("accelerometer", accel.settings.output_rate_hz)]:
            if rate < sample_rate_hz:
                raise ValueError(f"sample_rate_hz {sample_rate_hz} exceeds the {name}'s output rate {rate} Hz: samples would repeat")
        self.gyros = gyros
        self.gyro, self.accel, self.clock = gyros[0], accel, clock
        self.sample_rate_hz = float(sample_rate_hz)
        self._gyro_axes = axes
        self._accel_axes = np.asarray(accel_axes, dtype=float)
        self.last_stats: SamplingStats | None = None
        width = 3 * len(gyros) + 3
        self._last_raw = np.full(width, np.iinfo(np.int64).min, dtype=np.int64)
        self._run_length = np.zeros(width, dtype=np.int64)
        self._turn: _StepTimer | None = None

    @property
    def gyro_count(self) -> int:
        return len(self.gyros)

    def acquire(self, n_samples: int) -> ImuBlock:
        n = int(n_samples)
        if n < 1:
            raise ValueError(f"acquire needs at least one sample, got {n_samples!r}")
        dt = 1.0 / self.sample_rate_hz
        chips = len(self.gyros)
        t = np.empty(n)
        gyro = np.empty((n, chips, 3))
        accel = np.empty((n, 3))
        temp = np.empty((n, chips))
        graw = np.empty((n, chips, 3), dtype=np.int64)
        araw = np.empty((n, 3), dtype=np.int64)
        late = missed = not_ready = 0
        max_lag = 0.0
        due = self.clock.monotonic_s() + dt
        for i in range(n):
            now = self.clock.monotonic_s()
            while due + dt <= now or (i > 0 and due <= t[i - 1]):
                due += dt
                missed += 1
            self._wait_until(due, now)
            reads = [g.read() for g in self.gyros]
            if not self.accel.wait_data_ready():
                not_ready += 1
            a = self.accel.read()
            t[i] = self.clock.monotonic_s()
            lag = t[i] - due
            max_lag = max(max_lag, lag)
            if lag > LATE_FRACTION * dt:
                late += 1
            for k, g in enumerate(reads):
                gyro[i, k] = self._gyro_axes[k] @ g.rate_dps
                temp[i, k] = g.temp_c
                graw[i, k] = g.raw
            accel[i] = -(self._accel_axes @ a.accel_g) * STANDARD_GRAVITY_MPS2
            araw[i] = a.raw
            due += dt
        self.last_stats = SamplingStats(n, late, missed, max_lag, not_ready)
        self._check(graw.reshape(n, 3 * chips), araw, accel)
        if chips == 1:
            return ImuBlock(t_s=t, gyro_dps=gyro[:, 0, :], accel_mps2=accel, temp_c=temp[:, 0])
        return ImuBlock(t_s=t, gyro_dps=gyro[:, 0, :].copy(), accel_mps2=accel, temp_c=temp[:, 0].copy(), array_gyro_dps=gyro, array_temp_c=temp)

    def acquire_turning(self, n_samples: int, yaw, steps: int, step_period_s: float,
                        first_step_at_s: float | None = None) -> tuple[ImuBlock, np.ndarray]:
        """The carousel's TurningImu port: n_samples as acquire() while issuing `steps` (signed) on `yaw`
        (a stepper with step_now, the GPIO driver), one due every step_period_s from now (module
        docstring). Returns the block and, per sample, the steps issued by its stamp (signed, from this
        call's start); last_stats counts the steps and the late ones. A sensor error mid-leg still
        issues the leg's remaining steps on their times before it is raised (the stage ends where the
        leg ends, as the procedure counts it). first_step_at_s: a chunk of a leg (procedure/carousel.py
        TurningImu): the first step is due then, not now, so the chunks keep one step train."""
        if not hasattr(yaw, "step_now"):
            raise TypeError(f"acquire_turning steps the yaw stage between samples: it needs a stepper with step_now, got {type(yaw).__name__}")
        total = int(steps)
        if int(n_samples) < 1 or total == 0 or not step_period_s > 0.0:
            raise ValueError(f"a turning acquisition needs samples, steps and a positive step period, got {n_samples}, {steps}, {step_period_s!r}")
        now = self.clock.monotonic_s()
        timer = _StepTimer(yaw, total, float(step_period_s), now if first_step_at_s is None else max(now, float(first_step_at_s)))
        self._turn = timer
        try:
            block = self.acquire(n_samples)
        except Exception:
            self._turn = None
            self._finish(timer)
            raise
        finally:
            self._turn = None
        self._finish(timer)
        stats = self.last_stats
        assert stats is not None
        self.last_stats = replace(stats, steps=timer.issued, late_steps=timer.late, late_step_max_s=timer.worst_late_s)
        issued = np.searchsorted(np.asarray(timer.stamps_s), block.t_s, side="right")
        return block, timer.direction * issued.astype(np.int64)

    def _wait_until(self, due_s: float, now_s: float) -> None:
        """Until the tick due_s: a sleep, or, while turning, the steps due before it on their times."""
        timer = self._turn
        if timer is None:
            if now_s < due_s:
                self.clock.sleep_s(due_s - now_s)
            return
        while True:
            timer.issue_due(now_s)
            if now_s >= due_s:
                return
            self.clock.sleep_s(min(due_s, timer.next_due_s) - now_s)
            now_s = self.clock.monotonic_s()

    def _finish(self, timer: "_StepTimer") -> None:
        """The steps still due after the last sample, each on its time."""
        while not timer.done:
            now = self.clock.monotonic_s()
            if now < timer.next_due_s:
                self.clock.sleep_s(timer.next_due_s - now)
                now = self.clock.monotonic_s()
            timer.issue_due(now)

    def _check(self, graw: np.ndarray, araw: np.ndarray, accel_mps2: np.ndarray) -> None:
        """graw (n, 3G): each chip's x, y, z raw counts in turn; araw (n, 3)."""
        n = graw.shape[0]
        raw = np.hstack([graw, araw])
        run, self._run_length, self._last_raw = raw_run_lengths(raw, self._last_raw, self._run_length)
        longest = run.max(axis=0)
        stuck = np.flatnonzero(longest >= STUCK_MIN_SAMPLES)
        if stuck.size:
            device = int(stuck[0]) // 3
            where = self.gyros[device].where if device < len(self.gyros) else self.accel.where
            axes = ", ".join("xyz"[a % 3] for a in stuck if a // 3 == device)
            count = int(longest[stuck[0]])
            value = int(raw[int(np.argmax(run[:, stuck[0]])), stuck[0]])
            self._run_length[:] = 0
            raise SensorReadingError(f"{where}: chip axis {axes} stuck at raw {value} for {count} samples")
        g_norm = float(np.linalg.norm(accel_mps2.mean(axis=0))) / STANDARD_GRAVITY_MPS2
        if not GRAVITY_SANITY_G[0] <= g_norm <= GRAVITY_SANITY_G[1]:
            raise SensorReadingError(f"{self.accel.where}: mean acceleration {g_norm:.3f} g over {n} samples: not a still sensor on Earth")


class _StepTimer:
    """One turning acquisition's steps: step k due at t0 + k * period; each issued step's stamp."""

    def __init__(self, yaw, steps: int, step_period_s: float, t0_s: float):
        self.yaw, self.direction, self.total = yaw, (1 if steps > 0 else -1), abs(int(steps))
        self.period_s, self.t0_s = step_period_s, t0_s
        self.stamps_s: list[float] = []
        self.late = 0
        self.worst_late_s = 0.0

    @property
    def issued(self) -> int:
        return len(self.stamps_s)

    @property
    def done(self) -> bool:
        return self.issued >= self.total

    @property
    def next_due_s(self) -> float:
        return self.t0_s + self.issued * self.period_s if not self.done else float("inf")

    def issue_due(self, now_s: float) -> None:
        """Every step due by now_s, stamped now_s (each late by now_s - its due time)."""
        while not self.done and self.next_due_s <= now_s:
            late_s = now_s - self.next_due_s
            if late_s > self.period_s:
                self.late += 1
            self.worst_late_s = max(self.worst_late_s, late_s)
            self.yaw.step_now(self.direction)
            self.stamps_s.append(now_s)
