"""A simulated home (index) switch: a hall-effect sensor on the base and a magnet on the stage's output.

Active while the output shaft is within `window_steps` above the switch's positive edge. The edge sits
half a step below the motor step that trips it (`offset_steps` below the mark), so a positive approach
trips at the same step every time unless the edge's repeatability moves it: each time the switch
releases, its next trip point is drawn afresh, N(0, repeatability_sd_steps) about the nominal edge.
For a stage that turns all the way round (yaw) the window repeats every turn.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SimHomeSwitchSpec:
    """offset_steps: motor steps from the switch's positive edge to the mark; window_steps: how far the
    switch stays active above its edge; repeatability_sd_steps: the s.d. of the trip point."""

    offset_steps: int
    window_steps: float = 30.0
    repeatability_sd_steps: float = 0.1

    def __post_init__(self):
        if int(self.offset_steps) != self.offset_steps:
            raise ValueError(f"offset_steps {self.offset_steps!r} must be a whole number of steps")
        if not 1.0 <= self.window_steps < 1e6:
            raise ValueError(f"window_steps {self.window_steps!r} must be >= 1")
        if not 0.0 <= self.repeatability_sd_steps < 0.5:
            raise ValueError(f"repeatability_sd_steps {self.repeatability_sd_steps!r} must be in [0, 0.5)")


class SimHomeSwitch:
    """Implements the HomeSwitch port over a SimStepper's true output shaft position."""

    def __init__(self, motor, spec: SimHomeSwitchSpec, backlash_steps: float, rng: np.random.Generator, wraps: bool):
        self._motor = motor
        self.spec = spec
        self._rng = rng
        self._wraps = wraps
        self._edge_steps = -float(backlash_steps) - spec.offset_steps - 0.5
        self._jitter_steps = self._draw()
        self._active = False

    def _draw(self) -> float:
        sd = self.spec.repeatability_sd_steps
        return float(self._rng.normal(0.0, sd)) if sd > 0 else 0.0

    def active(self) -> bool:
        x = self._motor.output_steps - self._edge_steps
        if self._wraps:
            x %= self._motor.steps_per_rev
        upper = self.spec.window_steps
        now = (0.0 <= x - self._jitter_steps) and x < upper if not self._active else 0.0 <= x < upper
        if self._active and not now:
            self._jitter_steps = self._draw()
        self._active = now
        return now
