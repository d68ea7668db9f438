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
- dropouts: samples missing against the dwell's own median spacing;
- the accelerometer: non-finite samples, values beyond MAX_PLAUSIBLE_ACCEL_MPS2 (16 g, the widest full
  scale of the supported accelerometers: MPU-9250 and ICM-42688-P at +-16 g, ADXL355 at +-2 g), and a
  dwell whose mean specific force is not about 1 g (STILL_GRAVITY_G, the sampler's sanity range): a
  dwell is taken still, so its mean reads gravity; an accelerometer reading 0 (unpowered, a zero-filled
  file) or a unit scale error reads otherwise. The tilt (Eq. 3) and the paper's Eq. 4-9 take the
  accelerometer at face value, so one impossible cell would move the heading without changing its sigma;
- the temperature: non-finite values, or beyond MAX_PLAUSIBLE_TEMP_C (no part works there; a 1e308 cell
  overflows the temperature regressors).
The counts are sufficient statistics (dwell_stats.py keeps them); the judgement is model_check.py's.
"""

from dataclasses import dataclass, replace

import numpy as np

from companion.domain.units import STANDARD_GRAVITY_MPS2

MAX_PLAUSIBLE_RATE_DPS = 4000.0
MAX_STILL_RATE_DPS = 20.0
SATURATION_RUN_FRACTION = 0.01
QUANTISED_DISTINCT_VALUES = 4
QUANTISED_MIN_SAMPLES = 20
GAP_FACTOR = 1.5
MAX_PLAUSIBLE_ACCEL_MPS2 = 16.0 * STANDARD_GRAVITY_MPS2
STILL_GRAVITY_G = (0.7, 1.3)
MAX_PLAUSIBLE_TEMP_C = 200.0
ACCEL_COLUMNS = ("ax", "ay", "az")


@dataclass(frozen=True)
class GyroHealth:
    """Counts for gyro x and y over one dwell (tuples are (x, y)), and for the accelerometer's three axes
    and the temperature when they were given (their defaults: nothing wrong)."""

    n_samples: int
    nonfinite: tuple[int, int]
    out_of_range: tuple[int, int]
    at_extreme_fraction: tuple[float, float]
    distinct_values: tuple[int, int]
    missing_fraction: float
    accel_nonfinite: tuple[int, int, int] = (0, 0, 0)
    accel_out_of_range: tuple[int, int, int] = (0, 0, 0)
    accel_mean_g: float = 1.0
    """Length of the dwell's mean specific force over its finite, in-range samples (g); NaN when none."""
    temp_bad: int = 0
    """Temperature samples not finite or beyond +-MAX_PLAUSIBLE_TEMP_C."""
    temp_column: str = "temp_c"
    """The recording's column the temperature came from (an array's chip k > 0: temp{k}_c), for the reason."""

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
        return tuple(out) + self.accel_problems()

    def accel_problems(self) -> tuple[str, ...]:
        """The accelerometer's and the temperature's faults in words, each naming its column."""
        out = []
        for name, nf, oor in zip(ACCEL_COLUMNS, self.accel_nonfinite, self.accel_out_of_range):
            if nf:
                out.append(f"accelerometer {name}_mps2: {nf} non-finite sample(s)")
            if oor:
                out.append(f"accelerometer {name}_mps2: {oor} sample(s) beyond +-{MAX_PLAUSIBLE_ACCEL_MPS2:.0f} m/s^2 "
                           f"(+-{MAX_PLAUSIBLE_ACCEL_MPS2 / STANDARD_GRAVITY_MPS2:g} g)")
        g = self.accel_mean_g
        if not any(self.accel_nonfinite) and not any(self.accel_out_of_range) and not STILL_GRAVITY_G[0] <= g <= STILL_GRAVITY_G[1]:
            out.append(f"accelerometer: the still dwell's mean specific force is {g:.3g} g, outside "
                       f"{STILL_GRAVITY_G[0]:g}-{STILL_GRAVITY_G[1]:g} g (a still sensor reads gravity, 1 g)")
        if self.temp_bad:
            out.append(f"temperature {self.temp_column}: {self.temp_bad} sample(s) not finite or beyond +-{MAX_PLAUSIBLE_TEMP_C:g} degC")
        return tuple(out)

    @property
    def constant(self) -> tuple[bool, bool]:
        """Whether each axis gave one value for the whole dwell (stuck, or a noise-free simulation)."""
        return (self.distinct_values[0] <= 1, self.distinct_values[1] <= 1)


def gyro_health(t_s: np.ndarray, gyro_dps: np.ndarray, accel_mps2: np.ndarray | None = None, temp_c: np.ndarray | None = None,
                temp_column: str = "temp_c") -> GyroHealth:
    """GyroHealth of one dwell's samples (t_s (n,), gyro_dps (n, >=2), deg/s; accel_mps2 (n, 3), m/s^2, and
    temp_c (n,), degC, when given; temp_column: the recording's column temp_c came from, named in the reason)."""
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
    health = GyroHealth(n, (nonfinite[0], nonfinite[1]), (oor[0], oor[1]), (float(ext[0]), float(ext[1])), (distinct[0], distinct[1]),
                        float(missing))
    if accel_mps2 is not None:
        a = np.asarray(accel_mps2, dtype=float).reshape(n, 3)
        finite = np.isfinite(a)
        inside = finite & (np.abs(np.where(finite, a, 0.0)) <= MAX_PLAUSIBLE_ACCEL_MPS2)
        rows = np.all(inside, axis=1)
        mean_g = float(np.linalg.norm(a[rows].mean(axis=0))) / STANDARD_GRAVITY_MPS2 if rows.any() else float("nan")
        health = replace(health, accel_nonfinite=_three(n - finite.sum(axis=0)), accel_out_of_range=_three(finite.sum(axis=0) - inside.sum(axis=0)),
                         accel_mean_g=mean_g)
    if temp_c is not None:
        temp = np.asarray(temp_c, dtype=float)
        finite = np.isfinite(temp)
        health = replace(health, temp_bad=int(temp.size - np.sum(np.abs(temp[finite]) <= MAX_PLAUSIBLE_TEMP_C)), temp_column=temp_column)
    return health


def _three(counts: np.ndarray) -> tuple[int, int, int]:
    return (int(counts[0]), int(counts[1]), int(counts[2]))


def _longest_run(x: np.ndarray, value: float) -> int:
    hit = np.concatenate(([0], (x == value).astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(hit))
    return int(np.max(edges[1::2] - edges[::2])) if edges.size else 0
