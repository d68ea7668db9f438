"""Lap schedules: the yaw of each position relative to the lap start, and the dwell at each."""

from dataclasses import dataclass

import numpy as np

PAPER_POSITIONS = 17
PAPER_YAW_STEP_DEG = 22.5
PAPER_DWELL_S = 25.0


@dataclass(frozen=True)
class Schedule:
    """Positions of one lap (deg, clockwise from the lap start, in visiting order) and dwell per position (s)."""

    yaw_deg: tuple[float, ...]
    dwell_s: float
    name: str = "custom"
    tilt_cycle_steps: tuple[tuple[int, int], ...] = ((0, 0),)

    def __post_init__(self):
        if len(self.yaw_deg) < 1:
            raise ValueError("a schedule needs at least one position")
        if not all(np.isfinite(self.yaw_deg)) or min(self.yaw_deg) < 0.0 or max(self.yaw_deg) > 360.0:
            raise ValueError(f"schedule yaws must lie in [0, 360] deg, got {self.yaw_deg!r}")
        if not (np.isfinite(self.dwell_s) and self.dwell_s > 0):
            raise ValueError(f"dwell_s must be positive, got {self.dwell_s!r}")
        object.__setattr__(self, "yaw_deg", tuple(float(y) for y in self.yaw_deg))
        cycle = tuple((int(r), int(p)) for r, p in self.tilt_cycle_steps)
        if not cycle or any(abs(r) > 8 or abs(p) > 8 for r, p in cycle):
            raise ValueError(f"tilt_cycle_steps must be (roll, pitch) step offsets within +-8, got {self.tilt_cycle_steps!r}")
        object.__setattr__(self, "tilt_cycle_steps", cycle)

    def tilt_steps_for_lap(self, lap: int) -> tuple[int, int]:
        """(roll, pitch) offset in steps from the leveled position for this lap."""
        return self.tilt_cycle_steps[lap % len(self.tilt_cycle_steps)]

    @property
    def positions_per_lap(self) -> int:
        return len(self.yaw_deg)

    @property
    def nominal_step_deg(self) -> float:
        """Smallest spacing of the distinct headings (the recording's nominal yaw_step_deg)."""
        distinct = np.unique(np.mod(self.yaw_deg, 360.0))
        gaps = np.diff(np.concatenate([distinct, [distinct[0] + 360.0]]))
        return float(gaps.min()) if distinct.size > 1 else 360.0


def paper_schedule(dwell_s: float = PAPER_DWELL_S) -> Schedule:
    """The paper's lap: 17 positions at i * 22.5 deg, i = 0..16 (16 coincides with 0), in order."""
    return Schedule(tuple(PAPER_YAW_STEP_DEG * i for i in range(PAPER_POSITIONS)), dwell_s, name="paper")


ORDERED_YAW_DEG = (0.0, 180.0, 90.0, 270.0, 45.0, 225.0, 135.0, 315.0)
ORDERED_DWELL_LIMITS_S = (10.0, 60.0)
ORDERED_TILT_CYCLE_STEPS = ((0, 0), (4, 0), (0, 4), (-4, 0), (0, -4))


def ordered_schedule(white_noise_dps_rthz: float, bias_instability_dps: float) -> Schedule:
    """Our lap: headings in an ordered symmetric sequence (each reversal next to its pair 180 deg away,
    then the orthogonal pair, then the same 45 deg on), with the dwell set from the gyro's Allan curve.
    Eight headings rather than four: with four, any error that varies as the third harmonic of yaw
    aliases exactly onto the Earth-rate signal (measured: an error floor of 1.7 deg on datasheet-mpu9250
    after 5 h with four, none visible with eight).

    Rule: dwell = the white-noise/floor corner of the Allan curve, tau_c = (N / B)^2, limited to
    [10, 60] s. Below tau_c averaging longer still beats the drift; beyond it the bias wanders more
    within a dwell than white noise averages away, so reversing sooner is better. Consecutive dwells
    180 deg apart turn slow drift into a common-mode term the estimator's drift model absorbs.
    Successive laps tilt the yaw axis by (0, 0), (+4, 0), (0, +4), (-4, 0), (0, -4) roll/pitch steps
    (2.8 deg) from level, so the gyro's g-sensitivity, which a single tilt makes look exactly like Earth
    rate, becomes separable from the heading (the measured tilt removes the vertical Earth-rate leak it
    adds). Measured on datasheet-mpu9250 (30 runs, 5.4 h): RMS 2.63 -> 2.22 deg against the earlier
    (0, 0), (+2, 0), (0, +2) cycle; no change on tactical-mems.
    """
    if not (white_noise_dps_rthz > 0 and bias_instability_dps > 0):
        raise ValueError("the ordered schedule needs positive white noise and bias instability figures")
    corner = (white_noise_dps_rthz / bias_instability_dps) ** 2
    dwell = float(np.clip(corner, *ORDERED_DWELL_LIMITS_S))
    return Schedule(ORDERED_YAW_DEG, round(dwell, 1), name="ordered", tilt_cycle_steps=ORDERED_TILT_CYCLE_STEPS)
