"""Tilt from the accelerometer: quaternion (Eq. 4-7) and Euler angles (Eq. 8), S-frame.

Eq. 4-7 build the quaternion that rotates the normalised corrected acceleration alpha_hat onto the
level reference alpha_0 = [0, 0, 1]. As printed, m = alpha_hat . alpha_0 (a cosine) and
r = alpha_hat x alpha_0 (not unit length); we use the geometrically correct form (docs/method.md):
m = arccos(alpha_hat . alpha_0), r = (alpha_hat x alpha_0) / |alpha_hat x alpha_0|.

Eq. 8 as printed: phi_c = atan2(2(q0 q1 + q2 q3), q0^2 - q1^2 - q2^2 + q3^2),
theta_c = asin(2(q1 q3 - q0 q2)). With a sensor reading +1 g on z when level, phi_c is the right-handed
roll about x (right side down positive), and theta_c equals asin(alpha_x) (Eq. A4), i.e. positive
nose-down: the negative of the right-handed pitch about y. Both in degrees. Eq. 4-8 serve the paper's
pipeline (position_pipeline.py); everything else (our dwell summaries, leveling, the closure and resume
checks) takes its tilt from right_handed_tilt_rad, the one right-handed form.
"""

import numpy as np

REFERENCE_GRAVITY = np.array([0.0, 0.0, 1.0])


def tilt_quaternion(accel) -> np.ndarray:
    """Eq. 4-7: quaternions [q0, q1, q2, q3] (n, 4) rotating each alpha_hat (n, 3) onto [0, 0, 1]."""
    a = np.atleast_2d(np.asarray(accel, dtype=float))
    norm = np.linalg.norm(a, axis=1, keepdims=True)
    if np.any(norm == 0.0) or not np.all(np.isfinite(a)):
        raise ValueError("acceleration vector is zero or not finite; cannot derive tilt")
    unit = a / norm
    cross = np.cross(unit, REFERENCE_GRAVITY)
    sin_m = np.linalg.norm(cross, axis=1)
    m = np.arctan2(sin_m, unit @ REFERENCE_GRAVITY)
    axis = np.divide(cross, sin_m[:, None], out=np.zeros_like(cross), where=sin_m[:, None] > 1e-15)
    half = 0.5 * m
    return np.column_stack([np.cos(half), axis * np.sin(half)[:, None]])


def euler_from_tilt_quaternion(q) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 8 as printed: (phi_c_deg, theta_c_deg) from quaternions (n, 4)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    q0, q1, q2, q3 = q.T
    phi = np.arctan2(2.0 * (q0 * q1 + q2 * q3), q0**2 - q1**2 - q2**2 + q3**2)
    theta = np.arcsin(np.clip(2.0 * (q1 * q3 - q0 * q2), -1.0, 1.0))
    return np.degrees(phi), np.degrees(theta)


def tilt_from_acceleration(accel) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4-8 in one step: (phi_c_deg, theta_c_deg) from corrected accelerations (n, 3), any unit."""
    return euler_from_tilt_quaternion(tilt_quaternion(accel))


def right_handed_tilt_rad(alpha) -> tuple[np.ndarray, np.ndarray]:
    """Right-handed roll phi (right side down positive) and pitch theta (nose up positive), rad, of
    gravity-direction vectors alpha (..., 3) in the S-frame (z down; a level sensor reads +z), any unit:
    phi = atan2(alpha_y, alpha_z), theta = atan2(-alpha_x, hypot(alpha_y, alpha_z)). theta is exactly
    -theta_c of Eq. 8 (= -asin(alpha_x / |alpha|), Eq. A4); phi equals Eq. 8's phi_c to second order."""
    a = np.asarray(alpha, dtype=float)
    return np.arctan2(a[..., 1], a[..., 2]), np.arctan2(-a[..., 0], np.hypot(a[..., 1], a[..., 2]))
