"""The simulated world: Earth, the turntable's true attitude, the sensors' errors and the vehicle.

Frames: NED navigation; S-frame x forward, y right, z down. C (body to NED) of the sensor is
  R_z(H) R_y(base pitch) R_x(base roll) . R_x(roll stage) R_y(pitch stage) R_z(yaw stage) . R_y(mount pitch) R_x(mount roll)
with H the true base heading: the yaw-0 mark's (a shared sim.vehicle_heading.BaseHeading, so the base
turns when the simulated vehicle does, about NED down at its rate) plus the yaw backlash, because the
mark is where the output shaft sits after a positive approach to index 0. The gyro reads C^T (Earth rate + vehicle rate); the accelerometer reads
the gravity direction C^T [0, 0, 1] g (a level still sensor reads +1 g on z), minus vehicle acceleration,
through the unit's own Eq. 3 offset and scale (`accel_model`, drawn per unit from the profile's
accel.unit_calibration, sim/noise_profile.py), not the estimator's default Table 1.

While the yaw stage turns (`acquire_turning`, a carousel leg) the yaw in C is the output shaft's true
angle at each sample (sim/turning_stage.py: discrete steps, backlash, the gear's once-per-turn ripple,
a stall) and the gyro also reads the table's own rate about the yaw axis, mount^T [0, 0, rate]: through
each chip's scale factor and misalignment (a bias that flips with the direction of rotation), with
gravity turning in the sensor frame under the tilt (g-sensitivity) and the coils' heat and vibration.
A gyro array (`scenario.gyro_count` > 1, sim/gyro_array.py) fills ImuBlock.array_gyro_dps.
"""

import numpy as np

from companion.domain.units import STANDARD_GRAVITY_MPS2
from companion.northfinding.earth_rate import earth_rate_ned_dps
from companion.domain.ports import ImuBlock
from companion.domain.exceptions import TurntableError
from sim.clock import PacedClock, VirtualClock
from sim.gyro_array import chip_reading, draw_array_chips, draw_chip
from sim.home_switch import SimHomeSwitch
from sim.noise_profile import NoiseProfile, load_noise_profile
from sim.rotations import heading_of_x_deg, rot_x, rot_y, rot_z
from sim.scenario import SimScenario
from sim.stage_vibration import tone_readings_dps
from sim.sensor_noise import SensorNoise
from sim.temperature import SensorTemperature
from sim.turntable import SimStepper, StepperSpec
from sim.turning_stage import TurningLeg, TurningStageSpec, sampled_motion, wrap_problem
from sim.vehicle_heading import BaseHeading
from sim.vehicle_motion import VehicleMotion

MPU9250_TEMP_LSB_PER_C = 333.87


class SimWorld:
    """Owns the virtual clock, the three steppers and the sensor error state of one simulated rig."""

    def __init__(self, scenario: SimScenario, profile: NoiseProfile | None = None, stepper_time: bool = True,
                 base_heading: BaseHeading | None = None):
        """stepper_time False: the motors' steps take no simulated time (a driver above them sleeps instead);
        base_heading: the vehicle's truth when something else (the simulated autopilot, SITL) turns it."""
        self.scenario = scenario
        self.profile = profile if profile is not None else load_noise_profile(scenario.profile)
        self.clock = PacedClock() if scenario.real_time else VirtualClock()
        streams = np.random.default_rng(scenario.seed).spawn(10)
        unit_rng, gyro_rng, accel_rng, event_rng, vehicle_rng, stepper_rng, temp_rng, switch_rng, array_rng, vibration_rng = streams
        self._event_rng = event_rng
        self._temp_rng = temp_rng
        g = self.profile.gyro
        chip0 = draw_chip(g, unit_rng, gyro_rng, event_rng)
        self.chips = [chip0]
        self.gyro_bias_dps, self.gyro_matrix, self.gyro_g_sensitivity_dps_per_g = chip0.bias_dps, chip0.matrix, chip0.g_sensitivity_dps_per_g
        # The unit's own accelerometer calibration (its truth), drawn after the gyro's per-unit constants so
        # those stay what they were for a seed; the estimator is told only what its config says.
        self.accel_model = self.profile.accel.unit_calibration.draw(unit_rng)
        self.gyro_noise = chip0.noise
        self.chips += draw_array_chips(g, scenario.gyro_count, array_rng)
        self._array_temp_rng = array_rng.spawn(1)[0] if scenario.gyro_count > 1 else None
        # The stage's vibration while it turns (sim/stage_vibration.py): the rig's phase of each tone
        # (drawn once: a property of this unit) and the broadband part's stream; the tenth stream, so the
        # first nine (every other draw of a seed) are what they were before it existed.
        self._vibration_rng = vibration_rng
        self.vibration_phases_rad = vibration_rng.uniform(0.0, 2.0 * np.pi, (len(g.stage_vibration.electrical_harmonics_dps), 3))
        a = self.profile.accel
        self.accel_noise = SensorNoise(a.white_noise_mps2_rthz, a.bias_instability_mps2, a.random_walk_mps2_rts, 0.0, accel_rng)
        self.temperature = SensorTemperature(scenario.temperature)
        self.vehicle = VehicleMotion(scenario.vehicle, vehicle_rng)
        self.earth_rate_ned_dps = earth_rate_ned_dps(scenario.latitude_deg)
        period = scenario.step_period_s if stepper_time else 0.0
        rp = StepperSpec(scenario.roll_pitch_steps_per_rev, period, scenario.roll_pitch_backlash_steps, scenario.missed_step_probability)
        yaw = StepperSpec(scenario.yaw_steps_per_rev, period, scenario.yaw_backlash_steps, scenario.missed_step_probability, scenario.yaw_gear_ratio)
        r1, r2, r3 = stepper_rng.spawn(3)
        self.roll = SimStepper("roll", rp, self.clock, r1, self._coils_changed)
        self.pitch = SimStepper("pitch", rp, self.clock, r2, self._coils_changed)
        self.yaw = SimStepper("yaw", yaw, self.clock, r3, self._coils_changed)
        motors = {"roll": (self.roll, scenario.roll_pitch_backlash_steps), "pitch": (self.pitch, scenario.roll_pitch_backlash_steps),
                  "yaw": (self.yaw, scenario.yaw_backlash_steps)}
        self.home_switches = {name: SimHomeSwitch(motors[name][0], spec, motors[name][1], rng, wraps=name == "yaw")
                              for (name, spec), rng in zip(scenario.home_switches, switch_rng.spawn(3))}
        self.base_heading = base_heading if base_heading is not None else BaseHeading(scenario.true_heading_deg)
        self._base_tilt = rot_y(scenario.base_tilt_deg[1]) @ rot_x(scenario.base_tilt_deg[0])
        self._mount = rot_y(scenario.sensor_mount_tilt_deg[1]) @ rot_x(scenario.sensor_mount_tilt_deg[0])
        self.turning_spec = TurningStageSpec(
            steps_per_output_rev=self.yaw.steps_per_rev, backlash_steps=scenario.yaw_backlash_steps,
            speed_ripple_fraction=scenario.yaw_speed_ripple_fraction, ripple_phase_deg=scenario.yaw_ripple_phase_deg,
            step_transition_fraction=scenario.yaw_step_transition_fraction, max_step_rate_hz=scenario.yaw_max_step_rate_hz,
            wrap_limit_turns=scenario.yaw_wrap_limit_turns)
        self._train: TurningLeg | None = None
        """The step train that a chunked leg's calls continue (acquire_turning first_step_at_s)."""
        self.last_turning_motion: tuple[np.ndarray, np.ndarray] | None = None
        self.last_stage_shake_dps: np.ndarray | None = None
        """(n, 3) the stage's vibration (tones and broadband) of the last turning reading, None when none."""
        """The last acquire_turning's (true angle at each sample interval's middle (deg), mean rate (deg/s)):
        what every further chip of an array sees (sim/emulated_gyro_array.py)."""

    @property
    def coils_energised(self) -> bool:
        return self.roll.energised or self.pitch.energised or self.yaw.energised

    def sensor_to_ned(self, yaw_deg: float | None = None) -> np.ndarray:
        """True C (S-frame to NED) for the current stage angles (or another yaw stage angle)."""
        yaw = self.true_yaw_deg() if yaw_deg is None else yaw_deg
        return self._below_yaw() @ rot_z(yaw) @ self._mount

    def true_yaw_deg(self) -> float:
        """The yaw output shaft's true angle from the mark now (the gear's once-per-turn error included)."""
        if self.scenario.yaw_speed_ripple_fraction == 0.0:
            return self.yaw.output_deg
        return float(self.turning_spec.output_deg(self.yaw.output_steps))

    def _below_yaw(self) -> np.ndarray:
        """Base heading, base tilt, roll and pitch stages: everything between NED and the yaw stage."""
        return rot_z(self.base_heading.heading_deg + self.scenario.home_lag_deg) @ self._base_tilt @ rot_x(self.roll.output_deg) @ rot_y(self.pitch.output_deg)

    def sensor_heading_deg(self) -> float:
        """True heading of the sensor x axis now (the truth for the lap start when called there)."""
        return heading_of_x_deg(self.sensor_to_ned())

    def _coils_changed(self) -> None:
        self.temperature.set_coils(self.clock.monotonic_s(), self.coils_energised)

    def acquire(self, n: int, sample_rate_hz: float) -> ImuBlock:
        """n samples at sample_rate_hz from now; advances the clock by n / sample_rate_hz."""
        if n < 1:
            raise ValueError(f"acquire needs at least one sample, got {n}")
        dt = 1.0 / sample_rate_hz
        t = self.clock.monotonic_s() + dt * np.arange(1, n + 1)
        block = self.readings(t, dt)
        self.clock.sleep_s(n * dt)
        return block

    def acquire_turning(self, n: int, sample_rate_hz: float, steps: int, step_period_s: float,
                        first_step_at_s: float | None = None) -> tuple[ImuBlock, np.ndarray]:
        """Issue `steps` yaw steps (signed), one every step_period_s from now, while taking n samples at
        sample_rate_hz from now; advances the clock by the longer of the two. Returns the block and the
        steps issued by each sample's time (signed, from this leg's start): what the controller's step
        count says. The yaw motor's coils stay energised (heat, vibration) and the stage ends where the
        physics put it (a stall leaves it where it was: the missed steps are counted).

        first_step_at_s: this call continues a leg taken in chunks (the TurningImu port's chunk form,
        service/guards.py ChunkedImu): its first step is due then (not before now) and the call returns at
        its last sample or its last step's issue, whichever is later, so consecutive calls make one step
        train at one period on one sample grid, as one call would. The stage's state after it is its last
        step's motion completed (the rotor finishes within step_transition_fraction of a period)."""
        if n < 1 or steps == 0:
            raise ValueError(f"a turning acquisition needs samples and steps, got n={n}, steps={steps}")
        self.yaw._set_coils(True)
        dt = 1.0 / sample_rate_hz
        t0 = self.clock.monotonic_s()
        start = t0 if first_step_at_s is None else max(t0, float(first_step_at_s))
        train, before = self._train, 0
        if (first_step_at_s is not None and train is not None and train.step_period_s == float(step_period_s)
                and train.direction == (1 if steps > 0 else -1) and float(self.yaw.motor_steps) == train.motor0 + train.steps
                and abs(train.end_s - start) < 1e-6 * train.step_period_s):
            # the next chunk of the same train: its motion is the whole train's (a step's ramp across the chunks' boundary included)
            before = train.steps
            leg = TurningLeg(train.t0_s, train.steps + int(steps), train.step_period_s, train.motor0, train.output0)
        else:
            leg = TurningLeg(start, int(steps), float(step_period_s), float(self.yaw.motor_steps), float(self.yaw.output_steps))
        self._train = leg if first_step_at_s is not None else None
        t = t0 + dt * np.arange(1, n + 1)
        angle_deg, rate_dps = sampled_motion(leg, self.turning_spec, t, dt)  # angle at each interval's middle
        self.last_turning_motion = (angle_deg, rate_dps)
        if first_step_at_s is None:
            end_s = state_s = max(leg.end_s, float(t[-1]))
        else:
            end_s, state_s = max(float(t[-1]), leg.end_s - leg.step_period_s), max(float(t[-1]), leg.end_s)
        problem = wrap_problem(self.turning_spec, (float(leg.output(np.array([state_s]), self.turning_spec)[0]), leg.output0))
        if problem is not None:
            raise TurntableError(problem)
        stepping = (leg.t0_s, leg.motor0, 1.0 / leg.step_period_s, leg.direction)  # the whole train's, across chunks
        block = self.readings(t, dt, yaw_deg=angle_deg, table_rate_dps=rate_dps, stepping=stepping)
        issued = leg.issued(t) - before  # this call's own steps (signed), as a single call counts them
        if leg.stalled(self.turning_spec):
            self.yaw.missed_steps += abs(int(steps))
        else:
            self.yaw.motor_steps += int(steps)
            self.yaw.output_steps = float(leg.output(np.array([state_s]), self.turning_spec)[0])
        self.clock.sleep_s(end_s - t0)
        return block, issued

    def still_frames(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The true gravity direction (g, (n, 3)) and rotation rate (deg/s, (n, 3)) in the S-frame at times t
        with the yaw stage standing at its current angle: the Earth's rate, the base's heading drift and
        the vehicle's motion (when enabled), before any sensor error. Every chip on the board senses these."""
        n = t.shape[0]
        c = self.sensor_to_ned()
        gravity_ned, turn_ned_dps = self._ned_vectors()
        if self.scenario.vehicle.enabled:
            g_ned, w_ned = self._moved_ned(t, gravity_ned, turn_ned_dps)
            return g_ned @ c, w_ned @ c
        return np.broadcast_to(gravity_ned @ c, (n, 3)), np.broadcast_to(turn_ned_dps @ c, (n, 3))

    def _ned_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """Gravity's direction (g) and the rotation rate (deg/s) in NED of a still vehicle: the Earth's rate
        plus the base's heading drift."""
        return np.array([0.0, 0.0, 1.0]), self.earth_rate_ned_dps + np.array([0.0, 0.0, self.base_heading.rate_dps])

    def _moved_ned(self, t: np.ndarray, gravity_ned: np.ndarray, turn_ned_dps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, 3) gravity (g) and rotation rate (deg/s) in NED with the vehicle's motion at times t: its
        attitude change delta, its own rate and its heave."""
        delta, rate_dps, heave = self.vehicle.motion(t)
        g_ned = gravity_ned - np.cross(delta, gravity_ned)
        g_ned[:, 2] -= heave / STANDARD_GRAVITY_MPS2
        return g_ned, turn_ned_dps - np.cross(delta, self.earth_rate_ned_dps) + rate_dps

    def readings(self, t: np.ndarray, dt: float, yaw_deg: np.ndarray | None = None, table_rate_dps: np.ndarray | None = None,
                 stepping: tuple[float, float, float, int] | None = None) -> ImuBlock:
        """S-frame gyro and accelerometer readings at times t (ascending, not before the last reading),
        white noise for a sample period dt; does not move the clock (register emulations use it).
        yaw_deg (n,), table_rate_dps (n,): the yaw stage's true angle and mean rate at each sample while
        it turns (acquire_turning); None: it stands at its current angle. stepping: (t0_s, motor0_steps,
        full-step rate Hz, direction) of the yaw stepper's steps during these samples, for the stage's
        vibration (profile gyro.stage_vibration); None: no steps issued."""
        t = np.asarray(t, dtype=float)
        if yaw_deg is None:
            g_s, w_s = self.still_frames(t)
        else:
            g_s, w_s = self._turning_frames(t, np.asarray(yaw_deg, dtype=float), np.asarray(table_rate_dps, dtype=float))
        temp = self.temperature.temp_c(t)
        gyro, array = self._gyro_readings(t, dt, w_s, g_s, temp, stepping)
        accel = self._accel_reading(t, dt, g_s, temp)
        temp_meas = self._temp_reading(temp, self._temp_rng)
        if array is None:
            return ImuBlock(t_s=t, gyro_dps=gyro, accel_mps2=accel, temp_c=temp_meas)
        array_temp = np.column_stack([temp_meas] + [self._temp_reading(temp, self._array_temp_rng) for _ in range(len(self.chips) - 1)])
        return ImuBlock(t_s=t, gyro_dps=gyro, accel_mps2=accel, temp_c=temp_meas, array_gyro_dps=array, array_temp_c=array_temp)

    def _temp_reading(self, temp: np.ndarray, rng) -> np.ndarray:
        p = self.profile
        temp_meas = temp + rng.standard_normal(temp.shape[0]) * p.temperature_sensor_noise_c
        if p.gyro.lsb_per_dps is not None:
            temp_meas = np.round(temp_meas * MPU9250_TEMP_LSB_PER_C) / MPU9250_TEMP_LSB_PER_C
        return temp_meas

    def _turning_frames(self, t, yaw_deg, table_rate_dps) -> tuple[np.ndarray, np.ndarray]:
        """(gravity (g), rate (deg/s)) in the S-frame at each sample while the yaw stage turns: C per
        sample from the true yaw, plus the table's own rate about the yaw axis seen through the mount."""
        below = self._below_yaw()
        cy, sy = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
        rz = np.zeros((yaw_deg.shape[0], 3, 3))
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = cy, -sy, sy, cy, 1.0
        c = below @ rz @ self._mount  # (n, 3, 3) S-frame to NED
        gravity_ned, turn_ned_dps = self._ned_vectors()
        if self.scenario.vehicle.enabled:
            g_ned, w_ned = self._moved_ned(t, gravity_ned, turn_ned_dps)
        else:
            g_ned = np.broadcast_to(gravity_ned, (t.shape[0], 3))
            w_ned = np.broadcast_to(turn_ned_dps, (t.shape[0], 3))
        g_s = np.einsum("nij,ni->nj", c, g_ned)
        w_s = np.einsum("nij,ni->nj", c, w_ned) + np.outer(table_rate_dps, self._mount.T @ np.array([0.0, 0.0, 1.0]))
        offset = np.asarray(self.scenario.sensor_offset_from_yaw_axis_m, dtype=float)
        if np.any(offset != 0.0):
            g_s = g_s - self._turning_acceleration_mps2(table_rate_dps, offset) @ self._mount / STANDARD_GRAVITY_MPS2
        return g_s, w_s

    def _turning_acceleration_mps2(self, table_rate_dps: np.ndarray, offset_m: np.ndarray) -> np.ndarray:
        """(n, 3) kinematic acceleration (m/s^2, yaw-stage frame) of a sensor offset_m (x, y) from the yaw
        axis: centripetal -w^2 r and tangential alpha x r, from each sample's mean rate w and the change of
        it from the previous sample (alpha). The accelerometer (and the gyro's g-sensitivity) reads gravity
        minus it. (The mean rate's square stands for the mean of the square: within a sample the step train
        makes the latter larger; the stage's true motion between steps is not modelled closer than that.)"""
        w = np.radians(table_rate_dps)
        alpha = np.diff(np.concatenate([[w[0]], w])) * self.scenario.sample_rate_hz
        r = np.array([offset_m[0], offset_m[1], 0.0])
        centripetal = -np.outer(w * w, r)
        tangential = np.outer(alpha, np.array([-r[1], r[0], 0.0]))  # z x r, times alpha
        return centripetal + tangential

    def _gyro_readings(self, t, dt, w_s, g_s, temp, stepping=None) -> tuple[np.ndarray, np.ndarray | None]:
        """Chip 0's reading (n, 3) and, for an array, every chip's (n, G, 3) (chip 0 first): each chip's own
        constants and noise on the shared rate, gravity, temperature and coil vibration (the legacy white
        term whenever a coil is energised; the stage's tones and broadband part while steps are issued)."""
        g = self.profile.gyro
        n = t.shape[0]
        vibration = None
        if self.coils_energised and g.vibration_noise_dps > 0:
            vibration = self._event_rng.standard_normal((n, 3)) * g.vibration_noise_dps
        self.last_stage_shake_dps = None
        if stepping is not None and g.stage_vibration.active:
            shake = self.stage_vibration_dps(t, dt, stepping)
            self.last_stage_shake_dps = shake  # the further chips of a SimArrayImu shake with the same stage
            vibration = shake if vibration is None else vibration + shake
        ref = self.scenario.gyro_reference_temp_c
        out = [chip_reading(g, chip, t, dt, w_s, g_s, temp, ref, vibration) for chip in self.chips]
        if len(out) == 1:
            return out[0], None
        return out[0], np.stack(out, axis=1)

    def stage_vibration_dps(self, t: np.ndarray, dt: float, stepping: tuple[float, float, float, int]) -> np.ndarray:
        """(n, 3) the stage's vibration as the gyro records it at times t (sim/stage_vibration.py): the
        tones through the profile's signal chain, plus the broadband density's white part, D / sqrt(dt)
        per sample. Common to every chip of an array (one stage shakes them all)."""
        g = self.profile.gyro
        t0, motor0, step_rate_hz, direction = stepping
        out = tone_readings_dps(t, t0, motor0, step_rate_hz, direction, g.stage_vibration, self.vibration_phases_rad,
                                g.signal_chain, 1.0 / dt)
        d = g.stage_vibration.broadband_dps_rthz
        if d > 0:
            out = out + self._vibration_rng.standard_normal((t.shape[0], 3)) * d / np.sqrt(dt)
        return out

    def _accel_reading(self, t, dt, g_s, temp) -> np.ndarray:
        a = self.profile.accel
        n = t.shape[0]
        out_g = self.accel_model.offset_g(temp) + self.accel_model.scale(temp) * g_s
        out_g = out_g + self.accel_noise.sample(float(t[0]), n, dt) / STANDARD_GRAVITY_MPS2
        if self.coils_energised and a.vibration_noise_mps2 > 0:
            out_g = out_g + self._event_rng.standard_normal((n, 3)) * a.vibration_noise_mps2 / STANDARD_GRAVITY_MPS2
        if a.lsb_per_g is not None:
            out_g = np.round(out_g * a.lsb_per_g) / a.lsb_per_g
        return np.clip(out_g, -a.range_g, a.range_g) * STANDARD_GRAVITY_MPS2


class SimImu:
    """Implements the Imu port on a SimWorld."""

    def __init__(self, world: SimWorld):
        self._world = world
        self.sample_rate_hz = world.scenario.sample_rate_hz
        self.gyro_count = world.scenario.gyro_count

    def acquire(self, n_samples: int) -> ImuBlock:
        return self._world.acquire(int(n_samples), self.sample_rate_hz)

    def acquire_turning(self, n_samples: int, yaw, steps: int, step_period_s: float,
                        first_step_at_s: float | None = None) -> tuple[ImuBlock, np.ndarray]:
        """The carousel's TurningImu port (procedure/carousel.py): the world's own yaw stepper turns (the
        `yaw` a turntable holds may wrap it, so it is not stepped through). first_step_at_s: a chunk of a
        leg (SimWorld.acquire_turning)."""
        return self._world.acquire_turning(int(n_samples), self.sample_rate_hz, int(steps), float(step_period_s), first_step_at_s)
