"""The heading as the autopilots accept it.

ArduPilot / ArduSub EKF3 (VISO_TYPE=1, EK3_SRC1_YAW=6): VISION_POSITION_ESTIMATE at about 10 Hz with
finite x = y = z = 0 (a NaN position makes the EKF drop the whole sample, yaw included), roll = pitch
= 0, yaw = true heading of the vehicle body (rad, NED), the yaw variance in covariance[20] (rad^2, the
upper-triangle index of (yaw, yaw)), the other entries finite (0: unknown ones must not inflate
ArduPilot's angle error, which it forms as cbrt(cov[15]^2 + cov[18]^2 + cov[20]^2), then floors at
VISO_YAW_M_NSE and the EKF's 5 deg per sample), usec from a monotonic clock, reset_counter incremented
for each new alignment.

PX4: MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE (620; param3 heading deg, param7 accuracy deg) where the
firmware acknowledges it (PX4 does not: MAV_RESULT_UNSUPPORTED); otherwise ODOMETRY in MAV_FRAME_LOCAL_NED,
estimator_type 2 (vision), position x = y = z = 0 (finite: PX4 takes the pose frame, NED, only from a
finite position, else EKF2 treats the yaw as FRD, of unknown heading, and refuses it on a vehicle with
GPS; EKF2_EV_CTRL = 8 fuses no position), NaN velocities, the yaw quaternion and its pose covariance
(EKF2_EV_NOISE_MD=0 to use it). 620 is not in pymavlink 2.4.50's XML, so our dialect borrows it (mavlink_defs/northfinder.xml).
"""

import math

from companion.mavlink.enums import MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE, MAV_ESTIMATOR_TYPE_VISION, MAV_FRAME_BODY_FRD, MAV_FRAME_LOCAL_NED

NAN = float("nan")


def yaw_rad_ned(heading_deg: float) -> float:
    """Heading (deg, [0, 360)) as the NED yaw angle in (-pi, pi]."""
    return math.atan2(math.sin(math.radians(heading_deg)), math.cos(math.radians(heading_deg)))


def vision_position_estimate(mav, usec: int, heading_deg: float, sigma_deg: float, reset_counter: int):
    cov = [0.0] * 21
    cov[20] = math.radians(sigma_deg) ** 2
    return mav.vision_position_estimate_encode(int(usec), 0.0, 0.0, 0.0, 0.0, 0.0, yaw_rad_ned(heading_deg), cov, int(reset_counter) & 0xFF)


def external_attitude_command(mav, target_system: int, target_component: int, heading_deg: float, sigma_deg: float):
    return mav.command_long_encode(target_system, target_component, MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE, 0,
                                   NAN, NAN, float(heading_deg), NAN, NAN, NAN, float(sigma_deg))


def odometry(mav, usec: int, heading_deg: float, sigma_deg: float, reset_counter: int):
    half = 0.5 * yaw_rad_ned(heading_deg)
    q = [math.cos(half), 0.0, 0.0, math.sin(half)]
    var = math.radians(sigma_deg) ** 2
    pose_cov = [NAN] * 21
    pose_cov[15] = pose_cov[18] = pose_cov[20] = var
    vel_cov = [NAN] * 21
    return mav.odometry_encode(int(usec), MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_FRD, 0.0, 0.0, 0.0, q, NAN, NAN, NAN, NAN, NAN, NAN,
                               pose_cov, vel_cov, int(reset_counter) & 0xFF, MAV_ESTIMATOR_TYPE_VISION, 100)
