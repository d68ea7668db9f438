"""Safety and liveness between the procedure and the service: every stepper move is allowed by the
service first, and dwells and settles are taken in short pieces with the loop's checkpoint between them.

GuardedStepper.move() asks `permit()` before each move; permit (safety_gate.SafetyGate.permit_motion)
blocks at the checkpoint while the vehicle's state is unknown, and raises RunAborted when the vehicle is
armed or moving (or the run is cancelled). ChunkedImu acquires a dwell in chunks of `chunk_s`, passes
the checkpoint after each, and raises DwellDisturbed when the service saw motion during the dwell, so
the position is re-measured. PollingClock passes it between the slices of a sleep. The checkpoint
(domain/ports.Checkpoint) is the one way back into the service's loop.

While the yaw stage turns (a carousel leg, ChunkedImu.acquire_turning) the same rules hold: the leg is
taken in chunks of at most `chunk_s` of samples, each chunk's steps permitted by the yaw guard's permit()
first (so an arm mid-leg stops the stage within one chunk, and the run aborts or pauses as for a move),
the checkpoint after each chunk, and the guard told the steps each chunk made.
"""

import math
from typing import Callable

import numpy as np

from companion.domain.exceptions import DwellDisturbed, SensorError, TurntableError
from companion.domain.ports import Checkpoint, Imu, ImuBlock, Stepper


class GuardedStepper:
    """Moves in chunks of chunk_steps with permit() before each, so a move stops within one chunk
    (0.16 s at 16 steps) of arming; position_steps counts the steps actually made."""

    def __init__(self, motor: Stepper, permit: Callable[[], None], chunk_steps: int = 16, track=None):
        """track: told each move's intent before it starts, track.moving(from, to), and its arrival after,
        track.arrived(at) (stage_state.StageKeeper for the yaw stage). A move stopped by permit() arrives
        where its steps got to; one that never returns (the process died) never arrives."""
        self._motor = motor
        self._permit = permit
        self._chunk = int(chunk_steps)
        self._track = track
        self.steps_per_rev = motor.steps_per_rev
        self.step_period_s = motor.step_period_s
        self.position_steps = 0

    def move(self, steps: int) -> None:
        steps = int(steps)
        if steps == 0:
            return
        sign = 1 if steps > 0 else -1
        left = abs(steps)
        if self._track is not None:
            self._track.moving(self.position_steps, self.position_steps + steps)
        while left > 0:
            try:
                self._permit()
            except Exception:
                self._arrived()
                raise
            k = min(self._chunk, left)
            self._motor.move(sign * k)
            self.position_steps += sign * k
            left -= k
        self._arrived()

    def _arrived(self) -> None:
        if self._track is not None:
            self._track.arrived(self.position_steps)

    # ---- a turn that an IMU issues between its samples (ChunkedImu.acquire_turning) ----------------
    @property
    def motor(self) -> Stepper:
        """The stepper this guard drives, for a TurningImu that issues a permitted chunk's steps itself
        (on its own clock, between its samples). Nothing else may step it."""
        return self._motor

    def begin_turn(self, steps: int) -> None:
        """A turn of `steps` (signed) starts: its intent to the track, as a move's."""
        if self._track is not None:
            self._track.moving(self.position_steps, self.position_steps + int(steps))

    def permit_steps(self) -> None:
        """Before each chunk of a turn: permit() (which blocks or raises as before a move; the turn's
        owner then ends the turn, end_turn, where the count stands)."""
        self._permit()

    def made(self, steps: int) -> None:
        """A chunk of a turn made `steps` (signed): the count, the one owner of the position, follows."""
        self.position_steps += int(steps)

    def end_turn(self) -> None:
        self._arrived()

    def release(self) -> None:
        self._motor.release()

    @property
    def energised(self) -> bool:
        return self._motor.energised


class ChunkedImu:
    def __init__(self, imu: Imu, chunk_s: float, checkpoint: Checkpoint, disturbed_since: Callable[[float], bool], clock):
        self._imu = imu
        self.sample_rate_hz = imu.sample_rate_hz
        self._chunk = max(1, int(round(chunk_s * imu.sample_rate_hz)))
        self._checkpoint = checkpoint
        self._disturbed_since = disturbed_since
        self._clock = clock
        self.last_turn_late_steps: tuple[int, float] = (0, 0.0)

    def acquire(self, n_samples: int) -> ImuBlock:
        start = self._clock.monotonic_s()
        blocks = []
        left = int(n_samples)
        while left > 0:
            k = min(self._chunk, left)
            blocks.append(self._imu.acquire(k))
            left -= k
            self._checkpoint.checkpoint()
            if self._disturbed_since(start):
                raise DwellDisturbed(f"the vehicle moved during the dwell started at t = {start:.1f} s")
        return concat_blocks(blocks)

    @property
    def gyro_count(self) -> int:
        return int(getattr(self._imu, "gyro_count", 1))

    def acquire_turning(self, n_samples: int, yaw: Stepper, steps: int, step_period_s: float) -> tuple[ImuBlock, np.ndarray]:
        """The carousel's TurningImu port (procedure/carousel.py) through the service: the leg in chunks of
        at most chunk_s of samples, each with the steps due by its last sample (step j due at the leg's
        start + j step_period_s; the last chunk takes the rest), passed in the port's chunk form
        (first_step_at_s: each chunk's first step at its due time, the call ending at its last sample), so
        the chunks make the one step train on the one sample grid that a single call makes: the stage
        turns as in `simulate`, and each sample's tag (the steps issued by its stamp) means the same. Before
        each chunk that steps, the yaw guard's permit (an arm stops the stage within one chunk); after each,
        the guard is told the chunk's steps and the checkpoint passes. A vehicle that moved during the leg: the leg's remaining steps are made (the
        guard's permit waits for stillness first), so the stage ends where the leg ends, and
        DwellDisturbed is raised (the leg is lost, not re-measured: the stage is past it). A SensorError
        in a chunk likewise ends the leg's turn before it is raised (the procedure counts the leg's steps
        made). yaw: the service turntable's yaw guard (GuardedStepper), never a bare motor.
        last_turn_late_steps: (steps issued more than a step period late, the worst lateness in s) of the
        leg, from a driver sampler's stats ((0, 0.0) on the simulator)."""
        if not isinstance(yaw, GuardedStepper):
            raise TypeError(f"the service turns the yaw stage only through its guard (GuardedStepper), got {type(yaw).__name__}")
        if not hasattr(self._imu, "acquire_turning"):
            raise TurntableError("this rig's IMU cannot sample while the yaw stage turns (no acquire_turning): the carousel schedule needs it")
        n, total = int(n_samples), int(steps)
        if n < 1 or total == 0 or not step_period_s > 0.0:
            raise ValueError(f"a turning acquisition needs samples, steps and a positive step period, got {n}, {total}, {step_period_s!r}")
        sign = 1 if total > 0 else -1
        rate = self.sample_rate_hz
        start = self._clock.monotonic_s()
        blocks: list[ImuBlock] = []
        tracks: list[np.ndarray] = []
        done_samples = done_steps = 0
        late, worst_late_s = 0, 0.0
        self.last_turn_late_steps = (0, 0.0)
        yaw.begin_turn(total)
        try:
            while done_samples < n:
                k = min(self._chunk, n - done_samples)
                end = done_samples + k
                due = abs(total) if end == n else min(abs(total), int(math.floor(end / rate / step_period_s + 1e-9)) + 1)
                chunk_steps = due - done_steps
                try:
                    if chunk_steps > 0:
                        yaw.permit_steps()
                        block, issued = self._imu.acquire_turning(k, yaw.motor, sign * chunk_steps, step_period_s,
                                                                  first_step_at_s=start + done_steps * step_period_s)
                    else:
                        block, issued = self._imu.acquire(k), np.zeros(k, dtype=np.int64)
                except SensorError:
                    yaw.made(sign * chunk_steps)
                    self._finish_turn(yaw, sign * (abs(total) - due))
                    raise
                yaw.made(sign * chunk_steps)
                stats = getattr(self._imu, "last_stats", None)  # a driver sampler counts its late steps (hardware/sampler.py)
                if chunk_steps > 0 and stats is not None:
                    late, worst_late_s = late + stats.late_steps, max(worst_late_s, stats.late_step_max_s)
                blocks.append(block)
                tracks.append(sign * done_steps + np.asarray(issued, dtype=np.int64))
                done_samples, done_steps = end, due
                self._checkpoint.checkpoint()
                if self._disturbed_since(start):
                    self._finish_turn(yaw, sign * (abs(total) - due))
                    raise DwellDisturbed(f"the vehicle moved during the carousel leg started at t = {start:.1f} s: the leg is lost")
        except Exception:  # aborted, stopped, disturbed, a sensor: the track arrives where the count stands
            yaw.end_turn()  # (a process that dies never gets here: the intent stays on disk, the position unknown)
            raise
        yaw.end_turn()
        self.last_turn_late_steps = (late, worst_late_s)
        return concat_blocks(blocks), np.concatenate(tracks)

    @staticmethod
    def _finish_turn(yaw: "GuardedStepper", rest: int) -> None:
        """The leg's remaining steps, as a guarded move (permitted chunk by chunk), then its arrival."""
        if rest:
            yaw.move(rest)
        yaw.end_turn()


def concat_blocks(blocks: list[ImuBlock]) -> ImuBlock:
    """Consecutive blocks as one (a gyro array's per-chip arrays too)."""
    arrays = blocks[0].array_gyro_dps is not None
    return ImuBlock(
        t_s=np.concatenate([b.t_s for b in blocks]),
        gyro_dps=np.concatenate([b.gyro_dps for b in blocks]),
        accel_mps2=np.concatenate([b.accel_mps2 for b in blocks]),
        temp_c=np.concatenate([b.temp_c for b in blocks]),
        array_gyro_dps=np.concatenate([b.array_gyro_dps for b in blocks if b.array_gyro_dps is not None]) if arrays else None,
        array_temp_c=np.concatenate([b.array_temp_c for b in blocks if b.array_temp_c is not None]) if arrays else None,
    )


class PollingClock:
    """The service's clock as the procedure sees it: a sleep (the turntable's settle after each move) is
    taken in slices of at most `slice_s` with the loop's checkpoint after each, so a second of settling does
    not silence the link. On ArduSub SITL the service sent nothing for 1.27 s after every move (a 1 s
    settle) and 2.2 s after the tilt changes of a lap end, past QGroundControl's 1.2 s command timeout."""

    def __init__(self, clock, checkpoint: Checkpoint, slice_s: float):
        if not slice_s > 0.0:
            raise ValueError(f"slice_s must be positive, got {slice_s!r}")
        self._clock, self._checkpoint, self._slice_s = clock, checkpoint, float(slice_s)

    def monotonic_s(self) -> float:
        return self._clock.monotonic_s()

    def sleep_s(self, duration_s: float) -> None:
        if not duration_s >= 0.0:
            raise ValueError(f"cannot sleep a negative or NaN duration: {duration_s!r}")
        if duration_s == 0.0:
            return
        slices = max(1, math.ceil(duration_s / self._slice_s - 1e-9))
        for _ in range(slices):
            self._clock.sleep_s(duration_s / slices)
            self._checkpoint.checkpoint()
