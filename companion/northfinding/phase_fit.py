"""Phase fit of the Earth-rate cosine, Eq. 2, and the half-lap initial azimuth (Section 3.2).

Eq. 2: a_hat = argmin_a sum_i (omega_x,i - A cos(psi_i + a))^2 with the amplitude A = Omega cos L fixed,
solved with scipy.optimize.curve_fit. psi_i is the yaw of position i from the lap start (clockwise), so
a_hat is the heading of the S-frame x axis at the lap start (yaw 0), clockwise from true north.

Each lap is split as in the paper: first half positions 0..7 (8 points), second half 8..16 (9 points);
the lap's initial azimuth is the circular mean of the two phases. A half with fewer than
`min_points_per_half` usable positions is left out; a lap with neither half is missing.
"""

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

from companion.northfinding.circular import circular_mean_deg, wrap_360

FIRST_HALF = range(0, 8)
SECOND_HALF = range(8, 17)
_GRID_DEG = np.arange(0.0, 360.0, 5.0)


def fit_phase_deg(yaw_deg, rate_dps, amplitude_dps: float) -> float:
    """Eq. 2 for one set of positions: the phase a (deg, [0, 360)); needs at least two finite points."""
    yaw = np.asarray(yaw_deg, dtype=float).ravel()
    rate = np.asarray(rate_dps, dtype=float).ravel()
    ok = np.isfinite(yaw) & np.isfinite(rate)
    yaw, rate = np.radians(yaw[ok]), rate[ok]
    if yaw.size < 2:
        raise ValueError(f"phase fit needs at least 2 positions, got {yaw.size}")

    def model(psi, a):
        return amplitude_dps * np.cos(psi + a)

    grid = np.radians(_GRID_DEG)
    cost = ((rate[None, :] - amplitude_dps * np.cos(yaw[None, :] + grid[:, None])) ** 2).sum(axis=1)
    start = float(grid[np.argmin(cost)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)
        try:
            popt, _ = curve_fit(model, yaw, rate, p0=[start])
        except RuntimeError:
            # curve_fit gave up (its evaluation limit, seen on values that barely vary): the same
            # least-squares problem solved by Newton steps from the same grid start.
            return float(fit_phase_deg_batch(np.degrees(yaw), rate[None, :], amplitude_dps)[0])
    return wrap_360(np.degrees(popt[0]))


@dataclass(frozen=True)
class LapAzimuth:
    """Half-lap phases and the lap's initial azimuth (deg); NaN where not estimable."""

    first_half_deg: float
    second_half_deg: float
    azimuth_deg: float


def lap_initial_azimuth(
    position_index, yaw_deg, rate_dps, amplitude_dps: float, min_points_per_half: int = 3
) -> LapAzimuth:
    """Section 3.2: fit Eq. 2 to positions 0..7 and 8..16 separately, circular mean of the two phases."""
    idx = np.asarray(position_index, dtype=int).ravel()
    yaw = np.asarray(yaw_deg, dtype=float).ravel()
    rate = np.asarray(rate_dps, dtype=float).ravel()
    phases = []
    for half in (FIRST_HALF, SECOND_HALF):
        sel = np.isin(idx, list(half)) & np.isfinite(rate)
        phases.append(fit_phase_deg(yaw[sel], rate[sel], amplitude_dps) if sel.sum() >= min_points_per_half else float("nan"))
    valid = [p for p in phases if np.isfinite(p)]
    azimuth = circular_mean_deg(valid) if valid else float("nan")
    return LapAzimuth(first_half_deg=phases[0], second_half_deg=phases[1], azimuth_deg=azimuth)


_BATCH_ROWS = 500


def fit_phase_deg_batch(yaw_deg, rates_dps, amplitude_dps: float, iterations: int = 30) -> np.ndarray:
    """Eq. 2 for many position sets sharing one yaw vector: rates (m, n) with NaN for missing -> (m,) deg.

    The same least-squares problem as fit_phase_deg, solved for all rows at once: the best start of a
    5-degree grid, then Newton steps on the cost (Gauss-Newton where the cost is not convex). Rows with
    fewer than 2 finite values give NaN. It reaches the minimum at least as closely as curve_fit, whose
    stopping tolerance can leave it a few hundredths of a degree away on a flat minimum (tests). Rows are
    independent, so they are solved _BATCH_ROWS at a time (the grid search holds rows x 72 x n values).
    """
    y = np.atleast_2d(np.asarray(rates_dps, dtype=float))
    if y.shape[0] > _BATCH_ROWS:
        return np.concatenate([fit_phase_deg_batch(yaw_deg, y[i:i + _BATCH_ROWS], amplitude_dps, iterations)
                               for i in range(0, y.shape[0], _BATCH_ROWS)])
    psi = np.radians(np.asarray(yaw_deg, dtype=float).ravel())
    w = np.isfinite(y)
    y0 = np.where(w, y, 0.0)
    grid = np.radians(_GRID_DEG)
    model = amplitude_dps * np.cos(psi[None, :] + grid[:, None])
    cost = (w[:, None, :] * (y0[:, None, :] - model[None, :, :]) ** 2).sum(axis=2)
    a = grid[np.argmin(cost, axis=1)]
    for _ in range(iterations):
        arg = psi[None, :] + a[:, None]
        model_now = amplitude_dps * np.cos(arg)
        resid = w * (y0 - model_now)
        jac = w * amplitude_dps * np.sin(arg)
        grad = (jac * resid).sum(axis=1)
        gauss_newton = (jac * jac).sum(axis=1)
        newton = gauss_newton + (resid * w * model_now).sum(axis=1)
        curvature = np.where(newton > 0, newton, gauss_newton)
        step = -np.divide(grad, curvature, out=np.zeros_like(a), where=curvature > 0)
        a = a + np.clip(step, -0.2, 0.2)
    out = np.mod(np.degrees(a), 360.0)
    out[w.sum(axis=1) < 2] = np.nan
    return out


def lap_initial_azimuth_batch(rates_dps, amplitude_dps: float, min_points_per_half: int = 3) -> np.ndarray:
    """lap_initial_azimuth for many paper laps at once: rates (m, 17) by position index -> azimuths (m,) deg."""
    x = np.atleast_2d(np.asarray(rates_dps, dtype=float))
    yaw = 22.5 * np.arange(x.shape[1])
    phases = []
    for half in (FIRST_HALF, SECOND_HALF):
        cols = list(half)
        p = fit_phase_deg_batch(yaw[cols], x[:, cols], amplitude_dps)
        p[np.isfinite(x[:, cols]).sum(axis=1) < min_points_per_half] = np.nan
        phases.append(p)
    rad = np.radians(np.stack(phases, axis=1))
    ok = np.isfinite(rad)
    s = np.where(ok, np.sin(rad), 0.0).sum(axis=1)
    c = np.where(ok, np.cos(rad), 0.0).sum(axis=1)
    out = np.mod(np.degrees(np.arctan2(s, c)), 360.0)
    out[~ok.any(axis=1)] = np.nan
    return out
