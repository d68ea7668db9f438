"""Elementary rotation matrices (body-to-navigation, right-handed, angles in degrees)."""

import numpy as np


def rot_x(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def heading_of_x_deg(c_body_to_ned: np.ndarray) -> float:
    """Heading (deg, [0, 360), clockwise from north) of the body x axis projected on the horizontal."""
    return float(np.degrees(np.arctan2(c_body_to_ned[1, 0], c_body_to_ned[0, 0])) % 360.0)


def tilt_of_z_deg(c_body_to_ned: np.ndarray) -> float:
    """Angle (deg) between the body z axis and the local vertical."""
    return float(np.degrees(np.arccos(np.clip(c_body_to_ned[2, 2], -1.0, 1.0))))
