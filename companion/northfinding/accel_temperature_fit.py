"""Linear temperature model of the accelerometer offset and scale over many calibrations (Section 3.3).

Each stored calibration is one ellipsoid fit (centre, radii) at one temperature. Per axis the pairs
(centre_k, radius_k), ordered by temperature and detrended by a robust (Theil-Sen) line, pass through
the RKF (Eq. A5-A15, q = 1.0 as for acceleration); a calibration whose innovation (value minus the filter's
prediction from the calibrations before it) is more than OUTLIER_SD robust s.d. on either component is dropped (the paper removes outliers
with the RKF but does not say how it flags them; this is our reading; the detrending keeps the RKF's
start at the median from flagging the ends of a steep trend). Then value = slope * T + intercept by least squares on what remains.
With fewer than two distinct temperatures (spread < MIN_SPREAD_C) no slope can be measured: the
slope is 0 and the result says so.
"""

from dataclasses import dataclass

import numpy as np
from scipy.stats import theilslopes

from companion.domain.vectors import vec3
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.robust_kalman import (
    MAD_TO_SD,
    Q_ACCELERATION,
    robust_kalman_filter,
)

OUTLIER_SD = 4.0
MIN_SPREAD_C = 1.0
MIN_FOR_OUTLIERS = 5


@dataclass(frozen=True)
class TemperatureFit:
    model: AccelTemperatureModel
    used: tuple[bool, ...]
    slope_measured: bool
    temperature_span_c: tuple[float, float]


def accel_temperature_fit(temp_c, centres_g, radii_g) -> TemperatureFit:
    """temp_c (n,), centres_g (n, 3), radii_g (n, 3) of n calibrations -> the Eq. 3 temperature model."""
    t = np.asarray(temp_c, dtype=float)
    c = np.asarray(centres_g, dtype=float).reshape(-1, 3)
    r = np.asarray(radii_g, dtype=float).reshape(-1, 3)
    if t.ndim != 1 or t.size == 0 or c.shape[0] != t.size or r.shape[0] != t.size:
        raise ValueError(f"accel_temperature_fit: need n temperatures with n centres and radii, got {t.shape}, {c.shape}, {r.shape}")
    order = np.argsort(t, kind="stable")
    keep = np.ones(t.size, dtype=bool)
    if t.size >= MIN_FOR_OUTLIERS:
        for k in range(3):
            ts = t[order]
            y = np.column_stack([_detrended(ts, c[order, k]), _detrended(ts, r[order, k])])
            filtered = robust_kalman_filter(y, Q_ACCELERATION)
            predicted = np.vstack([np.median(y, axis=0), filtered[:-1]])
            resid = y - predicted
            scale = MAD_TO_SD * np.median(np.abs(resid - np.median(resid, axis=0)), axis=0)
            bad = np.any(np.abs(resid) > OUTLIER_SD * np.maximum(scale, 1e-12), axis=1)
            keep[order[bad]] = False
    tk = t[keep]
    measured = bool(tk.size >= 2 and np.ptp(tk) >= MIN_SPREAD_C)
    slopes_c: list[float] = []
    inter_c: list[float] = []
    slopes_r: list[float] = []
    inter_r: list[float] = []
    for k in range(3):
        for values, slopes, inters in ((c[keep, k], slopes_c, inter_c), (r[keep, k], slopes_r, inter_r)):
            if measured:
                s, i = np.polyfit(tk, values, 1)
            else:
                s, i = 0.0, float(np.mean(values))
            slopes.append(float(s))
            inters.append(float(i))
    model = AccelTemperatureModel(vec3(slopes_c), vec3(inter_c), vec3(slopes_r), vec3(inter_r))
    return TemperatureFit(model, tuple(bool(x) for x in keep), measured, (float(tk.min()), float(tk.max())))


def _detrended(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    if np.ptp(t) < MIN_SPREAD_C:
        return v - np.median(v)
    slope, intercept, _, _ = theilslopes(v, t)
    return v - (slope * t + intercept)
