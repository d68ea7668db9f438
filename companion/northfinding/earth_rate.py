"""Earth rotation rate and its components seen by a gyro (docs/method.md "Frames, signs, units", Eq. 1).

Frames: NED navigation frame; S-frame x forward, y right, z down. A level gyro whose x axis points at
heading psi (clockwise from true north) reads omega_x = A cos psi, omega_y = -A sin psi,
omega_z = -Omega sin L, with A = Omega cos L.
"""

import numpy as np

from companion.domain.units import MAX_ABS_LATITUDE_DEG

SIDEREAL_DAY_S = 86164.0905
EARTH_RATE_DPS = 360.0 / SIDEREAL_DAY_S
"""Omega, one turn per sidereal day (deg/s): 15.041 deg/h.

>>> round(EARTH_RATE_DPS * 3600.0, 3)
15.041
"""


def horizontal_earth_rate_dps(latitude_deg: float) -> float:
    """A = Omega cos L, the amplitude of Eq. 1 (deg/s): 3.41e-3 deg/s (12.28 deg/h) at the paper's 35.26 N
    (the paper's 3.40e-3 takes the 86400 s solar day).

    >>> f"{horizontal_earth_rate_dps(35.26):.2e} deg/s, {horizontal_earth_rate_dps(35.26) * 3600:.2f} deg/h"
    '3.41e-03 deg/s, 12.28 deg/h'
    >>> horizontal_earth_rate_dps(90.0)
    Traceback (most recent call last):
    ...
    ValueError: latitude_deg 90 deg is beyond +-89 deg: the horizontal Earth rate (Omega cos L) vanishes near the poles, so no heading can be found there
    """
    _check_latitude(latitude_deg)
    return EARTH_RATE_DPS * float(np.cos(np.radians(latitude_deg)))


def vertical_earth_rate_dps(latitude_deg: float) -> float:
    """Down component of Earth rate in NED, -Omega sin L (deg/s).

    >>> f"{vertical_earth_rate_dps(35.26):.3e}"
    '-2.412e-03'
    """
    _check_latitude(latitude_deg)
    return -EARTH_RATE_DPS * float(np.sin(np.radians(latitude_deg)))


def earth_rate_ned_dps(latitude_deg: float) -> np.ndarray:
    """Earth rate vector in the NED frame, [Omega cos L, 0, -Omega sin L] (deg/s)."""
    return np.array([horizontal_earth_rate_dps(latitude_deg), 0.0, vertical_earth_rate_dps(latitude_deg)])


def level_gyro_earth_rate_dps(heading_deg, latitude_deg: float) -> np.ndarray:
    """Earth rate read by a level S-frame gyro at the given heading(s): shape (..., 3), deg/s (Eq. 1).
    Facing east (90 deg) the x axis reads nothing of A and y reads -A:

    >>> [round(float(v), 6) for v in level_gyro_earth_rate_dps(90.0, 35.26)]
    [0.0, -0.003412, -0.002412]
    """
    psi = np.radians(np.asarray(heading_deg, dtype=float))
    a = horizontal_earth_rate_dps(latitude_deg)
    return np.stack(
        [a * np.cos(psi), -a * np.sin(psi), np.full_like(psi, vertical_earth_rate_dps(latitude_deg))], axis=-1
    )


def latitude_problem(latitude_deg) -> str | None:
    """Why this latitude cannot be used (None if it can): the text every layer puts in its error."""
    if isinstance(latitude_deg, bool) or not isinstance(latitude_deg, (int, float, np.floating, np.integer)) or not np.isfinite(latitude_deg):
        return f"must be a finite number of degrees, got {latitude_deg!r}"
    if abs(float(latitude_deg)) > MAX_ABS_LATITUDE_DEG:
        return (f"{float(latitude_deg):g} deg is beyond +-{MAX_ABS_LATITUDE_DEG:g} deg: the horizontal Earth rate "
                "(Omega cos L) vanishes near the poles, so no heading can be found there")
    return None


def _check_latitude(latitude_deg: float) -> None:
    problem = latitude_problem(latitude_deg)
    if problem is not None:
        raise ValueError(f"latitude_deg {problem}")
