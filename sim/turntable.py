"""Simulated 28BYJ-48 steppers of the compact 3-axis turntable (Appendix A).

Roll and pitch: 512 steps per turn (0.703 deg/step); yaw: 2048 steps per turn (0.176 deg/step); 0.01 s
per step, so moves take simulated time. Optional backlash (the output shaft lags the motor by up to
`backlash_steps` after a reversal) and missed steps (each commanded step fails with a probability; a
fault injection the open-loop controller cannot see). Implements the Stepper port.
"""

from dataclasses import dataclass

import numpy as np

from sim.clock import VirtualClock


@dataclass(frozen=True)
class StepperSpec:
    """steps_per_rev: steps per output turn at the nominal 64:1 gear; gear_ratio: the unit's actual one (the
    output turns 360 / (steps_per_rev * gear_ratio / 64) deg per step)."""

    steps_per_rev: int
    step_period_s: float = 0.01
    backlash_steps: float = 0.0
    missed_step_probability: float = 0.0
    gear_ratio: float = 64.0

    @property
    def steps_per_output_rev(self) -> float:
        return self.steps_per_rev * self.gear_ratio / 64.0


class SimStepper:
    """One axis. output_steps is the true shaft position (in steps); the controller never sees it."""

    def __init__(self, name: str, spec: StepperSpec, clock: VirtualClock, rng: np.random.Generator, on_coils=None):
        self.name = name
        self.spec = spec
        self.steps_per_rev = spec.steps_per_output_rev
        self.step_period_s = spec.step_period_s
        self._clock = clock
        self._rng = rng
        self._on_coils = on_coils
        self.motor_steps = 0
        self.output_steps = 0.0
        self.missed_steps = 0
        self._energised = False

    @property
    def energised(self) -> bool:
        return self._energised

    @property
    def output_deg(self) -> float:
        return 360.0 * self.output_steps / self.steps_per_rev

    def move(self, steps: int) -> None:
        if int(steps) != steps:
            raise ValueError(f"{self.name}: steps must be a whole number, got {steps!r}")
        steps = int(steps)
        if steps == 0:
            return
        self._set_coils(True)
        n = abs(steps)
        p = self.spec.missed_step_probability
        missed = int(self._rng.binomial(n, p)) if p > 0 else 0
        self.missed_steps += missed
        self.motor_steps += int(np.sign(steps)) * (n - missed)
        b = self.spec.backlash_steps
        self.output_steps = float(np.clip(self.output_steps, self.motor_steps - b, self.motor_steps))
        self._clock.sleep_s(n * self.step_period_s)

    def release(self) -> None:
        self._set_coils(False)

    def _set_coils(self, on: bool) -> None:
        if on != self._energised:
            self._energised = on
            if self._on_coils is not None:
                self._on_coils()
