"""The carousel schedule: the yaw stage turns continuously while the gyro samples (Prikhodko et al.,
"What is MEMS gyrocompassing? Comparative analysis of maytagging and carouseling", J. MEMS 22(6), 2013).

Turning moves the Earth-rate signal from the lap rate (about 1/170 Hz for a static lap) to the rotation
frequency, where a MEMS gyro's flicker bias is weaker. A cable allows only so many turns from the mark,
so the stage goes back and forth: a lap is `legs_per_lap` legs of `leg_turns` turns, alternately
positive and negative, each a segment of the recording (a Dwell with yaw_track_deg: every sample tagged
with the yaw its step count gives); with a slip ring (`wrap_limit_turns` None) every leg turns the same
way. The tilt changes between laps as the ordered schedule's tilt cycle does, so the gyro's
g-sensitivity stays separable from the heading. Legs are short (one turn each by default: 6.8 s at
8.8 rpm) so a crash loses at most the leg in progress (each is written and fsynced as it ends).

The 28BYJ-48's limit. Its common 5 V data sheet gives, unloaded, in its 1-2 phase (half-step) drive of
5.625/64 deg per pulse: idle in-traction (pull-in: start without a ramp) frequency > 600 Hz and idle
out-traction (pull-out: the fastest a running motor follows) > 1000 Hz. The gear is 63.684:1 on many
units (4075.8 half steps or 2037.9 full steps a turn, airsupplylab/ez-psoc's measured 63.68395:1),
so a full step is two half steps of rotor motion and the stage's top speeds are 600 / 4075.8 * 60 =
8.8 rpm starting without a ramp and 1000 / 4075.8 * 60 = 14.7 rpm running, either drive mode. Hobby
measurements (Arduino Stepper, full steps, 5 V) put the motor's practical top at about 15 rpm, the
same figure. The carousel starts each leg without a ramp, so its default rate is 8 rpm and it refuses
more than the pull-out 14.7 rpm; between 8.8 and 14.7 a loaded motor may fail to start a leg.
"""

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from companion.domain.ports import ImuBlock, Stepper
from companion.procedure.schedule import ORDERED_TILT_CYCLE_STEPS, Schedule


class TurningImu(Protocol):
    """An IMU that samples while the yaw stepper turns (the carousel's port): it issues `steps` (signed)
    to the yaw stepper, one every step_period_s, while taking n_samples, and gives the block and, per
    sample, the steps issued by that sample's time (signed, from the leg's start). The simulator
    implements it (sim/world.py acquire_turning); a hardware rig needs the stepping and the sampling on
    one time base (the stepper's thread stamps its steps with the IMU's clock).

    first_step_at_s (the chunk form, service/guards.py ChunkedImu): the call continues a leg's step train,
    its first step due at that clock time (not before now), and returns at its last sample (or its last
    step's issue, if later) instead of a step period after its last step, so the chunks of a leg make one
    train at one period on the IMU's one sample grid, as a single call would."""

    sample_rate_hz: float

    def acquire_turning(self, n_samples: int, yaw: Stepper, steps: int, step_period_s: float,
                        first_step_at_s: float | None = None) -> tuple[ImuBlock, np.ndarray]: ...

PULL_IN_HALF_STEPS_PER_S = 600.0
"""28BYJ-48 data sheet, idle in-traction frequency (> 600 Hz, half-step pulses): start without a ramp."""
PULL_OUT_HALF_STEPS_PER_S = 1000.0
"""28BYJ-48 data sheet, idle out-traction frequency (> 1000 Hz, half-step pulses): the running limit."""
CAROUSEL_GEAR_RATIO = 63.684
"""The gear the rpm limits are quoted for (many units; the nominal 64:1 gives 0.5 % lower rpm)."""
DEFAULT_RATE_RPM = 8.0
DEFAULT_LEG_TURNS = 1.0
DEFAULT_WRAP_LIMIT_TURNS = 1.0


def max_stage_rpm(half_steps_per_s: float = PULL_OUT_HALF_STEPS_PER_S, gear_ratio: float = CAROUSEL_GEAR_RATIO) -> float:
    """The yaw stage's top speed (rpm) for a rotor limit in half steps per second: 64 half steps per
    motor turn times the gear. Pull-out: 14.7 rpm at 63.684:1; pull-in: 8.8 rpm."""
    return 60.0 * half_steps_per_s / (64.0 * gear_ratio)


MAX_RATE_RPM = round(max_stage_rpm(), 1)
"""14.7 rpm: the data sheet's pull-out rate on a 63.684:1 gear (module docstring)."""


@dataclass(frozen=True)
class CarouselSchedule(Schedule):
    """A lap of `legs_per_lap` legs of leg_turns turns at rate_rpm. wrap_limit_turns: how far the cable
    lets the stage turn from its mark (back and forth within it); None: a slip ring (every leg the same
    way). yaw_deg: each leg's start (mod 360, for the progress reports); dwell_s: one leg's duration.
    Build it with carousel_schedule()."""

    rate_rpm: float = DEFAULT_RATE_RPM
    leg_turns: float = DEFAULT_LEG_TURNS
    wrap_limit_turns: float | None = DEFAULT_WRAP_LIMIT_TURNS
    legs_per_lap: int = 2

    def __post_init__(self):
        super().__post_init__()
        if not (math.isfinite(self.rate_rpm) and 0.0 < self.rate_rpm <= MAX_RATE_RPM):
            raise ValueError(f"carousel rate_rpm must be in (0, {MAX_RATE_RPM:g}] (the 28BYJ-48's pull-out rate), got {self.rate_rpm!r}")
        if not (math.isfinite(self.leg_turns) and self.leg_turns > 0):
            raise ValueError(f"carousel leg_turns must be positive, got {self.leg_turns!r}")
        if self.wrap_limit_turns is not None:
            if not (math.isfinite(self.wrap_limit_turns) and self.wrap_limit_turns > 0):
                raise ValueError(f"wrap_limit_turns must be positive (or null: a slip ring), got {self.wrap_limit_turns!r}")
            if self.leg_turns > self.wrap_limit_turns:
                raise ValueError(f"carousel leg_turns {self.leg_turns:g} exceed the cable's wrap_limit_turns {self.wrap_limit_turns:g}")
            if self.legs_per_lap % 2:
                raise ValueError(f"back-and-forth legs_per_lap must be even (a lap ends at the mark, where the tilt changes), got {self.legs_per_lap}")
        if self.legs_per_lap != len(self.yaw_deg):
            raise ValueError(f"legs_per_lap {self.legs_per_lap} but {len(self.yaw_deg)} leg start yaws")

    @property
    def continuous(self) -> bool:
        """True with a slip ring: every leg turns the same way."""
        return self.wrap_limit_turns is None

    def leg_direction(self, leg: int) -> int:
        """+1 or -1: back and forth within the wrap limit, always +1 with a slip ring."""
        return 1 if self.continuous or leg % 2 == 0 else -1

    def plan(self, steps_per_rev: float, sample_rate_hz: float) -> "LegPlan":
        """The steps, step period and samples of one leg on a stage of steps_per_rev steps a turn."""
        steps = int(round(self.leg_turns * steps_per_rev))
        period = 60.0 / (self.rate_rpm * steps_per_rev)
        return LegPlan(steps=steps, step_period_s=period, n_samples=max(2, int(round(steps * period * sample_rate_hz))))

    def metadata(self) -> dict:
        """What a recording's sensors.carousel states of the schedule."""
        return {"rate_rpm": float(self.rate_rpm), "leg_turns": float(self.leg_turns), "legs_per_lap": int(self.legs_per_lap),
                "wrap_limit_turns": None if self.wrap_limit_turns is None else float(self.wrap_limit_turns)}


@dataclass(frozen=True)
class LegPlan:
    """One leg: |steps| issued one every step_period_s while n_samples are taken."""

    steps: int
    step_period_s: float
    n_samples: int


def carousel_schedule(rate_rpm: float = DEFAULT_RATE_RPM, leg_turns: float = DEFAULT_LEG_TURNS,
                      wrap_limit_turns: float | None = DEFAULT_WRAP_LIMIT_TURNS, legs_per_lap: int = 2,
                      tilt_cycle_steps: tuple[tuple[int, int], ...] = ORDERED_TILT_CYCLE_STEPS) -> CarouselSchedule:
    """A carousel (module docstring); by default one turn forward and one back per lap at 8 rpm, the
    ordered schedule's tilt cycle from lap to lap."""
    if not (isinstance(legs_per_lap, int) and legs_per_lap >= 1):
        raise ValueError(f"legs_per_lap must be a whole number >= 1, got {legs_per_lap!r}")
    if not (math.isfinite(rate_rpm) and rate_rpm > 0 and math.isfinite(leg_turns) and leg_turns > 0):
        raise ValueError(f"carousel rate_rpm and leg_turns must be positive, got {rate_rpm!r} and {leg_turns!r}")
    starts = []
    turns = 0.0
    for leg in range(legs_per_lap):
        starts.append((360.0 * turns) % 360.0)
        turns += leg_turns * (1 if wrap_limit_turns is None or leg % 2 == 0 else -1)
    return CarouselSchedule(tuple(starts), leg_turns * 60.0 / rate_rpm, name="carousel", tilt_cycle_steps=tilt_cycle_steps,
                            rate_rpm=rate_rpm, leg_turns=leg_turns, wrap_limit_turns=wrap_limit_turns, legs_per_lap=legs_per_lap)
