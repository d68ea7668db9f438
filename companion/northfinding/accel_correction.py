"""Accelerometer offset and scale correction, Eq. 3, with the Section 3.3 linear temperature model.

alpha_n = (alpha_n^s - alpha^c(T)) / alpha^r(T), element-wise (Eq. 3), where the offset alpha^c and the
scale (ellipsoid radius) alpha^r are each linear in temperature: value = slope * T_degC + intercept
(Table 1). Units: g for the offset, dimensionless for the scale; the corrected vector is in g.
"""

from dataclasses import dataclass

import numpy as np

from companion.northfinding.sensor_health import MAX_PLAUSIBLE_TEMP_C

from companion.domain.units import STANDARD_GRAVITY_MPS2


@dataclass(frozen=True)
class AccelTemperatureModel:
    """Offset (g) and scale (-) of each S-frame axis as linear functions of temperature (degC)."""

    offset_slope_g_per_c: tuple[float, float, float]
    offset_intercept_g: tuple[float, float, float]
    scale_slope_per_c: tuple[float, float, float]
    scale_intercept: tuple[float, float, float]

    def __post_init__(self):
        for name in ("offset_slope_g_per_c", "offset_intercept_g", "scale_slope_per_c", "scale_intercept"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be three finite numbers (x, y, z), got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))

    def offset_g(self, temp_c) -> np.ndarray:
        """alpha^c(T): shape (..., 3) in g."""
        t = np.asarray(temp_c, dtype=float)[..., None]
        return np.asarray(self.offset_slope_g_per_c) * t + np.asarray(self.offset_intercept_g)

    def scale(self, temp_c) -> np.ndarray:
        """alpha^r(T): shape (..., 3), dimensionless."""
        t = np.asarray(temp_c, dtype=float)[..., None]
        return np.asarray(self.scale_slope_per_c) * t + np.asarray(self.scale_intercept)


IDENTITY_ACCEL_MODEL = AccelTemperatureModel((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (1.0,) * 3)


def correct_acceleration_g(accel_mps2, temp_c, model: AccelTemperatureModel) -> np.ndarray:
    """Eq. 3: raw S-frame acceleration (n, 3) in m/s^2 and temperature (n,) degC -> corrected (n, 3) in g.
    The linear temperature model is evaluated within +-MAX_PLAUSIBLE_TEMP_C (sensor_health.py): beyond it
    a temperature is a sensor fault (the dwell's health says so and the methods leave it out), and the
    model extrapolated there (a 1e5 degC cell) would give a scale <= 0, which is an error of the model only
    within that range."""
    raw_g = np.asarray(accel_mps2, dtype=float) / STANDARD_GRAVITY_MPS2
    temp_c = np.clip(np.asarray(temp_c, dtype=float), -MAX_PLAUSIBLE_TEMP_C, MAX_PLAUSIBLE_TEMP_C)
    scale = model.scale(temp_c)
    if np.any(scale <= 0.0):
        raise ValueError("accelerometer scale alpha^r must be positive at every temperature used")
    return (raw_g - model.offset_g(temp_c)) / scale
