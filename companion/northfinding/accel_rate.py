"""Angular rate from the accelerometer, Eq. A2: omega^alpha_n = [(phi_n - phi_{n-1})/dt, (theta_n - theta_{n-1})/dt].

A still platform has no tilt change, so omega^alpha carries no Earth rate: its mean over a dwell
telescopes to (tilt_end - tilt_start) / dwell (docs/method.md). The first sample has no predecessor; its rate
is taken as zero so the output keeps the input's length.
"""

import numpy as np


def accel_rate_dps(phi_c_deg, theta_c_deg, sample_interval_s) -> np.ndarray:
    """Eq. A2: tilt angles (..., n) in degrees -> rates (..., n, 2) in deg/s.

    sample_interval_s is a number or one per leading index (shape (...)).
    """
    dt = np.asarray(sample_interval_s, dtype=float)
    if not np.all(dt > 0.0):
        raise ValueError(f"sample interval must be positive, got {sample_interval_s!r}")
    angles = np.stack([np.asarray(phi_c_deg, dtype=float), np.asarray(theta_c_deg, dtype=float)], axis=-1)
    rate = np.zeros_like(angles)
    rate[..., 1:, :] = np.diff(angles, axis=-2) / dt[..., None, None]
    return rate
