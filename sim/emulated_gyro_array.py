"""The physics behind each further chip of an emulated gyro array: N chips of one part on one board.

Chip 0 of an array reads the simulated world's own gyro (sim/world.py: its errors are the unit that
`simulation.seed` draws, so a one-chip run and chip 0 of an array see the same sensor). Every further
chip k draws its own errors from the same noise profile with its own seed stream
(numpy SeedSequence [seed, CHIP_SEED_TAG, k]): turn-on bias, scale factor and misalignment, the 3x3
g-sensitivity, temperature coefficient (per axis the profile's magnitude times a uniform 0.5..1.5, with a
random sign: the profile's figure is a typical unit's, the data sheet gives a limit, not a sign) and its own white noise, bias instability and rate random walk (sim/sensor_noise.py).

What the chips share, because they sit on one board: the true rotation (Earth rate, the base's and the
vehicle's turning, the stage attitude), gravity, and the board temperature (each chip reads it through
its own temperature-sensor noise). So a temperature swing moves every chip's bias at once, each by its
own coefficient, and a table error (tilt, gear) is common to all of them: the array's gain over one chip
is an upper bound, not a given (northfinding/gyro_array.py says how the fusion treats it).

The formulas for the true rates are those of SimWorld.readings (kept in step by
tests/hardware/test_gyro_array_rig.py, which checks them against the world's truth for a still vehicle).
"""

from dataclasses import dataclass

import numpy as np

from companion.domain.ports import ImuBlock
from sim.emulated_devices import PhysicsSource
from sim.noise_profile import GyroNoise
from sim.sensor_noise import SensorNoise
from sim.world import SimWorld

CHIP_SEED_TAG = 4242
"""Second word of each further chip's seed sequence, so its draws never coincide with the world's streams."""


def true_rates(world: SimWorld, t: np.ndarray, yaw_deg: np.ndarray | None = None,
               table_rate_dps: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The error-free S-frame rotation rate (deg/s, (n, 3)), gravity direction (g, (n, 3)) and board
    temperature (degC, (n,)) at times t: what every chip on the board senses, before its own errors.
    yaw_deg, table_rate_dps (n,): while the yaw stage turns, its true angle at each sample interval's
    middle and its mean rate over the interval (sim/turning_stage.py sampled_motion), the motion chip 0's
    reading used (SimWorld.readings); None: the stage stands."""
    t = np.asarray(t, dtype=float)
    if yaw_deg is None:
        g_s, w_s = world.still_frames(t)
    else:
        g_s, w_s = world._turning_frames(t, np.asarray(yaw_deg, dtype=float), np.asarray(table_rate_dps, dtype=float))
    return w_s, g_s, world.temperature.temp_c(t)


@dataclass
class ChipErrors:
    """One chip's own error model (drawn once): S-frame reading = matrix @ true + bias + temp_coeff (T - T_ref)
    + g_sensitivity @ gravity + noise (white, bias instability, rate random walk)."""

    bias_dps: np.ndarray
    matrix: np.ndarray
    g_sensitivity_dps_per_g: np.ndarray
    temp_coefficient_dps_per_c: np.ndarray
    noise: SensorNoise
    rng: np.random.Generator

    @classmethod
    def draw(cls, g: GyroNoise, seed: int, chip: int) -> "ChipErrors":
        unit_rng, noise_rng, event_rng = np.random.default_rng([int(seed), CHIP_SEED_TAG, int(chip)]).spawn(3)
        bias = unit_rng.uniform(-1, 1, 3) * g.initial_bias_max_dps
        matrix = (np.eye(3) + np.diag(unit_rng.uniform(-1, 1, 3) * g.scale_factor_error_max)
                  + (1 - np.eye(3)) * unit_rng.uniform(-1, 1, (3, 3)) * g.misalignment_max_rad)
        g_sens = unit_rng.uniform(-1, 1, (3, 3)) * g.g_sensitivity_max_dps_per_g
        signs = np.where(unit_rng.random(3) < 0.5, -1.0, 1.0)
        temp_coeff = signs * np.abs(np.asarray(g.temp_coefficient_dps_per_c)) * unit_rng.uniform(0.5, 1.5, 3)
        noise = SensorNoise(g.white_noise_dps_rthz, g.bias_instability_dps, g.rate_random_walk_dps_rts, 0.0, noise_rng)
        return cls(bias, matrix, g_sens, temp_coeff, noise, event_rng)


class ChipModel:
    """Chip k >= 1 of an array on a SimWorld: its S-frame gyro readings and its temperature readings at
    times t (ascending; white noise for a sample period dt), quantised as the profile says."""

    def __init__(self, world: SimWorld, chip: int):
        self.world = world
        self.chip = int(chip)
        self.errors = ChipErrors.draw(world.profile.gyro, world.scenario.seed, chip)

    def temperature_c(self, t: np.ndarray) -> np.ndarray:
        truth = self.world.temperature.temp_c(t)
        return truth + self.errors.rng.standard_normal(t.shape[0]) * self.world.profile.temperature_sensor_noise_c

    def gyro_dps(self, t: np.ndarray, dt: float, yaw_deg: np.ndarray | None = None, table_rate_dps: np.ndarray | None = None,
                 stage_shake_dps: np.ndarray | None = None) -> np.ndarray:
        """yaw_deg, table_rate_dps: the turning stage's motion at each sample (true_rates), None when still;
        stage_shake_dps (n, 3): the stage's vibration while it turns (SimWorld.last_stage_shake_dps), common to
        every chip of the array (one stage shakes them all)."""
        w_s, g_s, temp = true_rates(self.world, t, yaw_deg, table_rate_dps)
        e = self.errors
        g = self.world.profile.gyro
        out = w_s @ e.matrix.T + e.bias_dps + np.outer(temp - self.world.scenario.gyro_reference_temp_c, e.temp_coefficient_dps_per_c)
        out = out + g_s @ e.g_sensitivity_dps_per_g.T + e.noise.sample(float(t[0]), t.shape[0], dt)
        if self.world.coils_energised and g.vibration_noise_dps > 0:
            out = out + e.rng.standard_normal((t.shape[0], 3)) * g.vibration_noise_dps
        if stage_shake_dps is not None:
            out = out + stage_shake_dps
        if g.lsb_per_dps is not None:
            out = np.round(out * g.lsb_per_dps) / g.lsb_per_dps
        return np.clip(out, -g.range_dps, g.range_dps)


class ChipPhysicsSource:
    """A PhysicsSource for chip k >= 1 of an emulated array: the board's true rates through this chip's own
    errors, once per clock time (as PhysicsSource); the accelerometer reading is the world's (shared)."""

    def __init__(self, world: SimWorld, board: PhysicsSource, chip: int):
        self.world = world
        self.board = board
        self.model = ChipModel(world, chip)
        self.errors = self.model.errors
        self._t: float | None = None
        self._reading = None

    def now(self):
        t = self.world.clock.monotonic_s()
        if t != self._t:
            _, accel_s, _ = self.board.now()
            at = np.array([t])
            motion = self.board.motion  # the turning stage as chip 0's reading saw it (None: still)
            yaw, rate = (None, None) if motion is None else (np.array([motion[0]]), np.array([motion[1]]))
            self._reading = (self.model.gyro_dps(at, self.board.sample_period_s, yaw, rate)[0], accel_s, float(self.model.temperature_c(at)[0]))
            self._t = t
        return self._reading


class SimArrayImu:
    """The Imu port of a simulated rig with `gyro_count` chips (no registers): chip 0 is the world's own
    gyro (SimWorld.acquire's samples, unchanged), chips 1.. are ChipModels read at the same times."""

    def __init__(self, world: SimWorld, gyro_count: int):
        if gyro_count < 1:
            raise ValueError(f"gyro_count must be >= 1, got {gyro_count!r}")
        self.world = world
        self.sample_rate_hz = world.scenario.sample_rate_hz
        self.chips = [ChipModel(world, k) for k in range(1, int(gyro_count))]

    @property
    def gyro_count(self) -> int:
        return 1 + len(self.chips)

    def acquire(self, n_samples: int) -> ImuBlock:
        n = int(n_samples)
        if n < 1:
            raise ValueError(f"acquire needs at least one sample, got {n_samples!r}")
        dt = 1.0 / self.sample_rate_hz
        t = self.world.clock.monotonic_s() + dt * np.arange(1, n + 1)
        block = self.world.readings(t, dt)
        self.world.clock.sleep_s(n * dt)
        return self._with_chips(block, dt)

    def acquire_turning(self, n_samples: int, yaw, steps: int, step_period_s: float,
                        first_step_at_s: float | None = None) -> tuple[ImuBlock, np.ndarray]:
        """The carousel's TurningImu port (procedure/carousel.py): chip 0 is SimWorld.acquire_turning's (the
        world's own yaw stepper turns, as sim/world.py SimImu), and every further chip reads the same
        motion of the stage at the same times: the leg's angle at each sample interval's middle and its
        mean rate over the interval (sim/turning_stage.py; SimWorld.last_turning_motion), so every
        chip sees the table rate and the turning attitude, each through its own errors. first_step_at_s: a
        chunk of a leg (SimWorld.acquire_turning)."""
        n, total, period = int(n_samples), int(steps), float(step_period_s)
        if n < 1 or total == 0:
            raise ValueError(f"a turning acquisition needs samples and steps, got n={n_samples!r}, steps={steps!r}")
        w = self.world
        dt = 1.0 / self.sample_rate_hz
        block, issued = w.acquire_turning(n, self.sample_rate_hz, total, period, first_step_at_s)
        assert w.last_turning_motion is not None
        yaw_deg, rate_dps = w.last_turning_motion
        return self._with_chips(block, dt, yaw_deg, rate_dps, w.last_stage_shake_dps), issued

    def _with_chips(self, block: ImuBlock, dt: float, yaw_deg: np.ndarray | None = None, rate_dps: np.ndarray | None = None,
                    stage_shake_dps: np.ndarray | None = None) -> ImuBlock:
        """Chip 0's block with the further chips read at its times (the stage's motion when it turned)."""
        if not self.chips:
            return block
        t = block.t_s
        gyros = [block.gyro_dps] + [c.gyro_dps(t, dt, yaw_deg, rate_dps, stage_shake_dps) for c in self.chips]
        temps = [block.temp_c] + [c.temperature_c(t) for c in self.chips]
        return ImuBlock(t_s=t, gyro_dps=block.gyro_dps, accel_mps2=block.accel_mps2, temp_c=block.temp_c,
                        array_gyro_dps=np.stack(gyros, axis=1), array_temp_c=np.stack(temps, axis=1))
