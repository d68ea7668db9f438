"""The gyro's health in one dwell: what its samples say about the sensor, before any estimate trusts them.

A dwell is measured for the faults that make a dwell mean meaningless without making it look odd:
- non-finite samples (NaN, inf) and values beyond any supported part's full scale (out of range);
- saturation: a run of samples pinned at the dwell's extreme value beyond MAX_STILL_RATE_DPS (a clipped
  output repeats its limit; no supported part has a turn-on bias near 20 deg/s, so a still gyro is never
  there);
- a stuck output: every sample of the dwell equal (with noise, a live MEMS gyro never repeats itself for a
  whole dwell; a noise-free simulation does, so "stuck" for the whole record is decided by model_check.py
  from whether the dwells' values also fail to change between headings);
- quantisation: so few distinct values (2 or 3 in QUANTISED_MIN_SAMPLES or more samples) that the noise
  no longer dithers the quantiser, so the mean is biased by up to half a step;
- dropouts: samples missing against the dwell's own median spacing.
The counts are sufficient statistics (dwell_stats.py keeps them); the judgement is model_check.py's.
"""

from dataclasses import dataclass

import numpy as np

MAX_PLAUSIBLE_RATE_DPS = 4000.0
MAX_STILL_RATE_DPS = 20.0
SATURATION_RUN_FRACTION = 0.01
QUANTISED_DISTINCT_VALUES = 4
QUANTISED_MIN_SAMPLES = 20
GAP_FACTOR = 1.5


@dataclass(frozen=True)
class GyroHealth:
    """Counts for gyro x and y over one dwell (tuples are (x, y))."""

    n_samples: int
    nonfinite: tuple[int, int]
    out_of_range: tuple[int, int]
    at_extreme_fraction: tuple[float, float]
    distinct_values: tuple[int, int]
    missing_fraction: float

    def problems(self) -> tuple[str, ...]:
        """Faults that make this dwell's gyro mean unusable, in words (empty when it is usable)."""
        out = []
        for name, nf, oor, ext, nd in zip(("x", "y"), self.nonfinite, self.out_of_range, self.at_extreme_fraction, self.distinct_values):
            if nf:
                out.append(f"gyro {name}: {nf} non-finite sample(s)")
            if oor:
                out.append(f"gyro {name}: {oor} sample(s) beyond +-{MAX_PLAUSIBLE_RATE_DPS:g} deg/s")
            if ext >= SATURATION_RUN_FRACTION:
                out.append(f"gyro {name}: saturated ({100 * ext:.0f} % of samples at the extreme value)")
            elif 1 < nd < QUANTISED_DISTINCT_VALUES and self.n_samples >= QUANTISED_MIN_SAMPLES:
                out.append(f"gyro {name}: quantised to {nd} distinct values (the noise no longer dithers the output)")
        if self.missing_fraction > 0.5:
            out.append(f"dropouts: {100 * self.missing_fraction:.0f} % of the samples missing")
        return tuple(out)

    @property
    def constant(self) -> tuple[bool, bool]:
        """Whether each axis gave one value for the whole dwell (stuck, or a noise-free simulation)."""
        return (self.distinct_values[0] <= 1, self.distinct_values[1] <= 1)


def gyro_health(t_s: np.ndarray, gyro_dps: np.ndarray) -> GyroHealth:
    """GyroHealth of one dwell's samples (t_s (n,), gyro_dps (n, >=2), deg/s)."""
    n = int(t_s.shape[0])
    nonfinite, oor, ext, distinct = [], [], [], []
    for k in (0, 1):
        x = np.asarray(gyro_dps[:, k], dtype=float)
        finite = np.isfinite(x)
        nonfinite.append(int(n - finite.sum()))
        xf = x[finite]
        oor.append(int(np.sum(np.abs(xf) > MAX_PLAUSIBLE_RATE_DPS)))
        values = np.unique(xf)
        distinct.append(int(values.size))
        pinned = [v for v in (values[:1], values[-1:]) if v.size and abs(v[0]) > MAX_STILL_RATE_DPS and _longest_run(xf, v[0]) > 2]
        ext.append(max((np.sum(xf == v[0]) / n for v in pinned), default=0.0))
    missing = 0.0
    if n >= 3:
        dt = np.diff(t_s)
        step = float(np.median(dt))
        span = float(t_s[-1] - t_s[0])
        if step > 0 and np.isfinite(span):
            expected = span / step + 1.0
            missing = max(0.0, 1.0 - n / expected)
    return GyroHealth(n, (nonfinite[0], nonfinite[1]), (oor[0], oor[1]), (float(ext[0]), float(ext[1])), (distinct[0], distinct[1]),
                      float(missing))


def _longest_run(x: np.ndarray, value: float) -> int:
    hit = np.concatenate(([0], (x == value).astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(hit))
    return int(np.max(edges[1::2] - edges[::2])) if edges.size else 0
