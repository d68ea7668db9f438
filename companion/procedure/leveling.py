"""Leveling of the turntable (Appendix B.1): roll/pitch steps until both tilts are below one step.

Tilt comes from the corrected accelerometer (Eq. 3, Eq. 4-8). phi_c is the right-handed roll; Eq. 8's
theta_c is positive nose-down, so the right-handed pitch is -theta_c. Leveling is done at yaw 0, where
the roll and pitch stages act on the sensor's roll and pitch directly.
"""

from dataclasses import dataclass

import numpy as np

from companion.domain.exceptions import TurntableError
from companion.northfinding.accel_correction import (
    AccelTemperatureModel,
    correct_acceleration_g,
)
from companion.domain.ports import Imu
from companion.northfinding.attitude import right_handed_tilt_rad
from companion.procedure.still_acquire import acquire_still
from companion.procedure.turntable import Turntable

_GRAVITY_TOLERANCE_G = 0.05


@dataclass(frozen=True)
class LevelingResult:
    roll_deg: float
    pitch_deg: float
    iterations: int
    roll_steps: int
    pitch_steps: int


def tilt_deg(accel_mps2, temp_c, accel_model: AccelTemperatureModel) -> tuple[float, float, float]:
    """(right-handed roll, right-handed pitch, |g| in g) of the mean corrected acceleration."""
    alpha = correct_acceleration_g(accel_mps2, temp_c, accel_model).mean(axis=0)
    roll_rad, pitch_rad = right_handed_tilt_rad(alpha)
    return float(np.degrees(roll_rad)), float(np.degrees(pitch_rad)), float(np.linalg.norm(alpha))


def level_turntable(
    turntable: Turntable,
    imu: Imu,
    accel_model: AccelTemperatureModel,
    samples: int = 100,
    max_iterations: int = 12,
    max_steps_per_axis: int = 128,
) -> LevelingResult:
    """Level to within one roll/pitch step (0.703 deg for 512 steps per turn) or raise TurntableError."""
    if turntable.yaw_index != 0:
        turntable.move_yaw_to(0.0)
    step_deg = 360.0 / turntable.roll.steps_per_rev
    roll0, pitch0 = turntable.roll_index, turntable.pitch_index
    for iteration in range(1, max_iterations + 1):
        block = acquire_still(imu, samples)
        roll, pitch, g_norm = tilt_deg(block.accel_mps2, block.temp_c, accel_model)
        if abs(g_norm - 1.0) > _GRAVITY_TOLERANCE_G:
            raise TurntableError(
                f"leveling: accelerometer reads {g_norm:.3f} g, not 1 g: sensor faulty or the vehicle is accelerating"
            )
        if abs(roll) < step_deg and abs(pitch) < step_deg:
            return LevelingResult(roll, pitch, iteration, turntable.roll_index - roll0, turntable.pitch_index - pitch0)
        roll_cmd, pitch_cmd = -int(round(roll / step_deg)), -int(round(pitch / step_deg))
        if abs(turntable.roll_index + roll_cmd - roll0) > max_steps_per_axis or abs(turntable.pitch_index + pitch_cmd - pitch0) > max_steps_per_axis:
            raise TurntableError(
                f"leveling: tilt roll {roll:.2f} deg, pitch {pitch:.2f} deg needs more than {max_steps_per_axis} steps per axis: "
                "base tilted beyond range"
            )
        turntable.step_roll(roll_cmd)
        turntable.step_pitch(pitch_cmd)
        turntable.settle()
    raise TurntableError(f"leveling: still tilted (roll {roll:.2f} deg, pitch {pitch:.2f} deg) after {max_iterations} iterations")
