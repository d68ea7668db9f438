"""Carrying an aligned heading forward in time: heading plus the vehicle's yaw change since, and a sigma
that grows honestly.

sigma(t)^2 = sigma_0^2 + (b t)^2 + N^2 t, with b the s.d. of the residual bias of the yaw-rate
source (deg/s) and N its angle random walk (deg/sqrt(s)); t the time since alignment. The yaw change
is the integral of the yaw-rate source (trapezoid between samples); docs/service.md says which source.
"""

import math
from dataclasses import dataclass

from companion.northfinding.circular import wrap_360


@dataclass(frozen=True)
class CarryModel:
    gyro_bias_sd_dps: float
    angle_random_walk_deg_rts: float

    def __post_init__(self):
        if not (self.gyro_bias_sd_dps >= 0 and self.angle_random_walk_deg_rts >= 0):
            raise ValueError("carry model figures must be >= 0")


def carried_sigma_deg(sigma0_deg: float, elapsed_s: float, model: CarryModel) -> float:
    t = max(0.0, float(elapsed_s))
    return math.sqrt(sigma0_deg**2 + (model.gyro_bias_sd_dps * t) ** 2 + model.angle_random_walk_deg_rts**2 * t)


@dataclass(frozen=True)
class CarriedHeading:
    """Aligned heading (deg), its sigma at alignment (deg), the alignment time (s) and the yaw change
    integrated since (deg)."""

    heading0_deg: float
    sigma0_deg: float
    aligned_at_s: float
    yaw_change_deg: float = 0.0
    last_rate_dps: float | None = None
    last_rate_s: float | None = None

    def with_rate(self, rate_dps: float, t_s: float) -> "CarriedHeading":
        """Add a yaw-rate sample (trapezoid from the previous one; the first one only starts the integral)."""
        if self.last_rate_s is None or t_s <= self.last_rate_s:
            return CarriedHeading(self.heading0_deg, self.sigma0_deg, self.aligned_at_s, self.yaw_change_deg, rate_dps, max(t_s, self.aligned_at_s))
        dt = t_s - self.last_rate_s
        change = self.yaw_change_deg + 0.5 * (rate_dps + self.last_rate_dps) * dt
        return CarriedHeading(self.heading0_deg, self.sigma0_deg, self.aligned_at_s, change, rate_dps, t_s)

    def heading_deg(self) -> float:
        return wrap_360(self.heading0_deg + self.yaw_change_deg)

    def sigma_deg(self, now_s: float, model: CarryModel) -> float:
        return carried_sigma_deg(self.sigma0_deg, now_s - self.aligned_at_s, model)
