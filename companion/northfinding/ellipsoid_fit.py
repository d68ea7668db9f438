"""Axis-aligned ellipsoid fit of still accelerometer readings (Eq. A1, Appendix B.1).

argmin over centre c and radii r of  sum_i (1 - sum_k (alpha_ik - c_k)^2 / r_k^2)^2, solved with
scipy.optimize.minimize as the paper does (BFGS on the analytic gradient, started from the centre of
the data's range and unit radii). The centre is Eq. 3's offset alpha^c and the radii its scale
alpha^r, both in g. Sweep points (Algorithm A1) are the means of 30 samples at 169 attitudes.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from companion.domain.vectors import vec3


@dataclass(frozen=True)
class EllipsoidFit:
    """Centre (g), radii (g), RMS of the Eq. A1 residual (dimensionless), points used."""

    centre_g: tuple[float, float, float]
    radii_g: tuple[float, float, float]
    rms_residual: float
    n_points: int


def _cost(p: np.ndarray, a: np.ndarray):
    c, r = p[:3], p[3:]
    d = (a - c) / r
    res = 1.0 - np.sum(d * d, axis=1)
    grad_c = np.sum(res[:, None] * 4.0 * d / r, axis=0)
    grad_r = np.sum(res[:, None] * 4.0 * d * d / r, axis=0)
    return float(res @ res), np.concatenate([grad_c, grad_r])


def ellipsoid_fit(points_g) -> EllipsoidFit:
    """Fit Eq. A1 to points (n, 3) in g; needs at least 6 points that span all three axes."""
    a = np.asarray(points_g, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 6:
        raise ValueError(f"ellipsoid_fit needs at least 6 points of shape (n, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("ellipsoid_fit: points contain NaN or inf")
    span = a.max(axis=0) - a.min(axis=0)
    if np.any(span < 0.5):
        raise ValueError(f"ellipsoid_fit: points span only {np.round(span, 3).tolist()} g per axis; the sweep must turn every axis through gravity")
    x0 = np.concatenate([(a.max(axis=0) + a.min(axis=0)) / 2.0, span / 2.0])
    out = minimize(_cost, x0, args=(a,), jac=True, method="BFGS", options={"gtol": 1e-12, "maxiter": 2000})
    c, r = out.x[:3], np.abs(out.x[3:])
    res = 1.0 - np.sum(((a - c) / r) ** 2, axis=1)
    return EllipsoidFit(vec3(c), vec3(r), float(np.sqrt(np.mean(res**2))), int(a.shape[0]))
