"""The paper's statistics (Section 3.6, Algorithm 1, Figures 10-12), implemented exactly.

Algorithm 1: X is the 17 x laps matrix of per-position values (Eq. 12). For every position a and every
bootstrap lap b (5 000), draw `laps` lap indices uniformly with replacement and take the median of
X[a, drawn]: X*[a, b]. The draws come from numpy Generator(PCG64(seed=9)) as one integers() call of
shape (17, 5000, laps), i.e. in the loop order of Algorithm 1 (a outer, then b, then i). Missing values
(NaN) are skipped by the median.

Multi-lap trials (Figure 12): 10 000 draws with replacement of k bootstrap laps for k = 1..K; the trial's
estimate is the circular mean of the k bootstrap-lap azimuths; RMS error against the truth or a
reference heading. CAUTION (docs/method.md): every bootstrap lap is a median over all laps, so k bootstrap
laps carry the information of the whole data set, not of k laps. This measures resampling spread.
"""

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.special import stdtrit

from companion.northfinding.circular import MAX_ERROR_DEG, circular_mean_deg, wrap_180
from companion.northfinding.phase_fit import lap_initial_azimuth_batch

PAPER_BOOTSTRAP_LAPS = 5000
PAPER_TRIALS = 10000
PAPER_SEED = 9


def bootstrap_laps(x, n_boot: int = PAPER_BOOTSTRAP_LAPS, seed: int = PAPER_SEED) -> np.ndarray:
    """Algorithm 1: x (laps, positions) -> X* (n_boot, positions), each value a median over resampled laps."""
    x = np.asarray(x, dtype=float)
    laps, positions = x.shape
    rng = np.random.Generator(np.random.PCG64(seed))
    out = np.empty((n_boot, positions))
    for a, draws in enumerate(_position_draws(rng, laps, n_boot, positions)):
        sample = x[draws, a]
        if np.isnan(sample).any():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                out[:, a] = np.nanmedian(sample, axis=1)
        else:
            out[:, a] = np.median(sample, axis=1)
    return out


def _position_draws(rng: np.random.Generator, laps: int, n_boot: int, positions: int):
    """The (n_boot, laps) draws of each position, in turn: the draws of one integers() call of shape
    (positions, n_boot, laps), made one position at a time (52 MB less at 77 laps). Bounded integers below
    2^32 come two from each 64-bit output, so an even count per call leaves the stream unchanged; an odd
    one is drawn whole."""
    if (n_boot * laps) % 2 == 1 and laps - 1 <= 0xFFFFFFFF:
        yield from rng.integers(0, laps, size=(positions, n_boot, laps))
        return
    for _ in range(positions):
        yield rng.integers(0, laps, size=(n_boot, laps))


def trial_rms_deg(azimuths_deg, truth_deg: float, max_laps: int, n_trials: int = PAPER_TRIALS, seed: int = PAPER_SEED) -> np.ndarray:
    """Figure 12: RMS error (deg) for k = 1..max_laps of the circular mean of k resampled azimuths."""
    az = np.asarray(azimuths_deg, dtype=float)
    az = az[np.isfinite(az)]
    if az.size == 0:
        return np.full(max_laps, np.nan)
    rng = np.random.Generator(np.random.PCG64(seed))
    u = np.exp(1j * np.radians(az))
    rms = np.empty(max_laps)
    for k in range(1, max_laps + 1):
        pick = rng.integers(0, az.size, size=(n_trials, k))
        est = np.degrees(np.angle(u[pick].sum(axis=1)))
        rms[k - 1] = np.sqrt(np.mean(wrap_180(est - truth_deg) ** 2))
    return rms


def first_k_below(rms_deg, threshold_deg: float) -> int | None:
    """The first k (1-based) whose RMS is below the threshold, or None."""
    below = np.flatnonzero(np.asarray(rms_deg) < threshold_deg)
    return int(below[0]) + 1 if below.size else None


@dataclass(frozen=True)
class TTestRegion:
    """Figures 10-11: two-sided t-test 5 % critical values of the per-lap estimates (deg). lower_deg and
    upper_deg lie within MAX_ERROR_DEG of the mean; covers_circle says the half-width t s reached it."""

    centre_deg: float
    lower_deg: float
    upper_deg: float
    sd_deg: float
    n: int
    covers_circle: bool = False


def t_test_region(per_lap_deg, alpha: float = 0.05) -> TTestRegion:
    """mean -+ t_{1-alpha/2, n-1} s of the per-lap headings (deviations taken about their circular mean)."""
    a = np.asarray(per_lap_deg, dtype=float)
    a = a[np.isfinite(a)]
    if a.size < 2:
        raise ValueError("the t-test region needs at least 2 per-lap estimates")
    centre = circular_mean_deg(a)
    dev = wrap_180(a - centre)
    mean = centre + float(np.mean(dev))
    sd = float(np.std(dev, ddof=1))
    t = float(stdtrit(a.size - 1, 1.0 - alpha / 2.0))
    half_width = min(t * sd, MAX_ERROR_DEG)
    return TTestRegion(centre_deg=mean % 360.0, lower_deg=mean - half_width, upper_deg=mean + half_width, sd_deg=sd, n=int(a.size),
                       covers_circle=bool(t * sd >= MAX_ERROR_DEG))


def bootstrap_lap_azimuths(x_star, amplitude_dps: float, min_points_per_half: int = 3) -> np.ndarray:
    """Eq. 2 half-lap azimuth of every bootstrap lap (NaN where not estimable)."""
    return lap_initial_azimuth_batch(x_star, amplitude_dps, min_points_per_half)
