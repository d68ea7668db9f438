"""Our model of ArduSub EKF3's yaw with external-nav yaw aiding, fitted to ArduSub SITL (ArduPilot
64a9c787, 2026-03) and to its source.

From the source (libraries/AP_NavEKF3):
- the first external yaw after tilt alignment, and the first one after the yaw *source type* changed,
  snaps the yaw ("EKF3 IMU0 yaw aligned": `alignYawAngle` in SelectMagFusion when `yaw_source_reset`;
  `setYawSource` sets that flag only when the active set's EK3_SRCn_YAW differs from the last one it saw,
  once per EKF update, so switching to a set with the same yaw source, or switching away and back
  within one update, resets nothing);
- later samples are fused (`fuseEulerYaw`), and the correction goes into the gyro bias states too, so
  the reported body rate (ATTITUDE.yawspeed = raw gyro minus the bias estimate) absorbs any change of
  the injected yaw: a static vehicle then reports a yaw rate;
- the measurement noise is sqrt(cov[15] + cov[18] + cov[20]) (GCS_Common.cpp), constrained to
  [VISO_YAW_M_NSE, 1.5] rad (AP_VisualOdom_MAV.cpp), then floored at 5 deg (AP_NavEKF3_Measurements.cpp).

Fitted to SITL (issue 18's measurement): after a 90 deg change of the injected yaw the yaw slews at up
to 3.5 deg/s and overshoots by about 19 deg near 44 s. A second-order tracking loop reproduces that:
yaw rate = clip(raw rate - bias + K_YAW * innovation, +-3.5 deg/s), d(bias)/dt = -K_BIAS * innovation.
The gains are the fit, not EKF3's covariance algebra; the small-signal behaviour (a zero-innovation
sample changes nothing, a persistent innovation is absorbed into the bias) is the part that matters to
the service.
"""

import math
from dataclasses import dataclass

from companion.northfinding.circular import wrap_180, wrap_360

SLEW_LIMIT_DPS = 3.5
K_YAW_PER_S = 0.1
K_BIAS_PER_S2 = 0.002
EKF_MIN_YAW_NOISE_RAD = math.radians(5.0)
MAX_ANGLE_ERR_RAD = 1.5


def ext_nav_yaw_noise_rad(covariance, viso_yaw_m_nse_rad: float) -> float:
    """The angle noise EKF3 uses for a VISION_POSITION_ESTIMATE's yaw (rad)."""
    ang_err = math.sqrt(covariance[15] + covariance[18] + covariance[20]) if math.isfinite(covariance[0]) else 0.0
    ang_err = min(max(ang_err, viso_yaw_m_nse_rad), MAX_ANGLE_ERR_RAD)
    return max(ang_err, EKF_MIN_YAW_NOISE_RAD)


@dataclass
class Ekf3Yaw:
    """Yaw (deg, NED) and z gyro bias estimate (deg/s) of one EKF core."""

    aligned: bool = False
    yaw_deg: float = 0.0
    bias_dps: float = 0.0
    innovation_deg: float = 0.0
    yaw_source: float | None = None
    source_reset: bool = False

    def see_yaw_source(self, source: float) -> None:
        """Once per EKF update: EKF3's setYawSource."""
        if source != self.yaw_source:
            self.yaw_source = source
            self.source_reset = True

    def predict(self, raw_rate_dps: float, dt_s: float) -> None:
        if not self.aligned or dt_s <= 0:
            return
        rate = raw_rate_dps - self.bias_dps + K_YAW_PER_S * self.innovation_deg
        rate = max(-SLEW_LIMIT_DPS, min(SLEW_LIMIT_DPS, rate))
        self.bias_dps -= K_BIAS_PER_S2 * self.innovation_deg * dt_s
        self.yaw_deg = wrap_360(self.yaw_deg + rate * dt_s)
        self.innovation_deg = wrap_180(self.innovation_deg - rate * dt_s)

    def fuse(self, measured_yaw_deg: float) -> bool:
        """One external-nav yaw sample; True when it snapped the yaw (first alignment or a source reset)."""
        if not self.aligned or self.source_reset:
            self.aligned, self.source_reset = True, False
            self.yaw_deg, self.innovation_deg = wrap_360(measured_yaw_deg), 0.0
            return True
        self.innovation_deg = wrap_180(measured_yaw_deg - self.yaw_deg)
        return False

    def reported_rate_dps(self, raw_rate_dps: float) -> float:
        """ATTITUDE.yawspeed: the raw rate less the bias estimate (what absorbs injected yaw)."""
        return raw_rate_dps - self.bias_dps if self.aligned else raw_rate_dps
