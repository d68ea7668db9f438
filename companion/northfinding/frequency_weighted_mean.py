"""Frequency-weighted mean of one dwell's filtered signal, Eq. 10-11.

The samples are sorted into `n_bins` equal bins spanning [min, max] of the signal; m_i is the count of
bin i, omega_i^m its centre value, m_max the largest count. Eq. 10: the mean of the bin values weighted
by their counts over the bins with m_i > gamma * m_max. Eq. 11 adds the condition |omega_i^m| < limit
(0.02 deg/s for the accelerometer-derived rate). NaN when no bin qualifies. A constant signal returns
its value; so does one whose range is too small for n_bins distinct bin edges at its magnitude (all
its values agree to float resolution). A range that overflows (values near +-1e308 of both signs) has
no bins: NaN, so Eq. 12 reports the position missing.
"""

import numpy as np

PAPER_BINS = 500
PAPER_GAMMA = 0.5
PAPER_ACCEL_RATE_LIMIT_DPS = 0.02


def frequency_weighted_mean(
    values, n_bins: int = PAPER_BINS, gamma: float = PAPER_GAMMA, abs_limit: float | None = None
) -> float:
    """Eq. 10 (abs_limit None) or Eq. 11 (abs_limit given) of a 1-D signal."""
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        return float("nan")
    if not np.all(np.isfinite(v)):
        raise ValueError("frequency-weighted mean of a signal containing NaN or inf")
    if not (0.0 < gamma < 1.0) or n_bins < 1:
        raise ValueError(f"need 0 < gamma < 1 and n_bins >= 1, got gamma={gamma!r}, n_bins={n_bins!r}")
    lo, hi = float(v.min()), float(v.max())
    if not np.isfinite(hi - lo):
        return float("nan")
    if hi == lo or not np.all(np.diff(np.linspace(lo, hi, n_bins + 1)) > 0):
        centres = np.array([0.5 * lo + 0.5 * hi])
        counts = np.array([v.size])
    else:
        counts, edges = np.histogram(v, bins=n_bins, range=(lo, hi))
        centres = 0.5 * (edges[:-1] + edges[1:])
    keep = counts > gamma * counts.max()
    if abs_limit is not None:
        keep &= np.abs(centres) < abs_limit
    if not keep.any():
        return float("nan")
    return float(np.sum(centres[keep] * counts[keep]) / np.sum(counts[keep]))
