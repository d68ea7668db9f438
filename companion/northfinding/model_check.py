"""The model check: whether an estimate's own data agree with the model it was computed under.

Every heading is judged before anyone may use it, by four tests; the verdict is ok, degraded (sigma
inflated by a stated factor, with the reason) or rejected (no heading, with the reason).

1. Earth-rate amplitude (Eq. 1). The data's own horizontal Earth rate A_hat against A = Omega cos L.
   Our filter leaves A free, so A_hat is the norm of its (u, v) state; the paper's method fixes A and
   its Eq. 12 fusion and window change the amplitude of its values, so for it A_hat comes from a
   free-amplitude fit to the robust means of the dwells it used. The norm is corrected for its upward
   (Rice) bias at low signal-to-noise (earth_rate_fit_uv). A wrong latitude, a gyro scale-factor error,
   a vehicle that turned and a bias jump all move A_hat. z = (A_hat - A) / sd with sd = sd(A_hat)
   combined with AMPLITUDE_MODEL_SD_FRACTION of A: a MEMS gyro's scale factor is only known to a few
   per cent (MPU-9250 data sheet: sensitivity tolerance +-3 %, the simulator's MPU-9250 profiles draw
   within it), and our heading does not depend on it (A is free), so a unit's ordinary scale error must not
   degrade its heading; the fits also leave out effects such as cos(tilt).
   |z| > Z_REJECT with a relative misfit |A_hat / A - 1| above AMPLITUDE_REJECT_FRACTION rejects (the
   model is wrong, not slightly off; the reason gives the latitude the data fit instead). Any other
   |z| > Z_LIMIT degrades: a disturbance of the (u, v) vector that changes its length by dA turns it,
   in a random direction, by about dA / A rad too, so sigma becomes sqrt(sigma^2 + (dA / A)^2) (deg).
2. Innovations' chi-square. With the right noise and drift model, the filter's standardised innovations
   are white with unit variance; their sum of squares over m scalar measurements is chi-square(m). A
   p-value below CHI2_P_LIMIT degrades with sigma times sqrt(chi2 / m) (the noise is larger than the
   model says); a factor above CHI2_REJECT_FACTOR rejects.
3. Observability. The used headings' unit vectors must span the circle: the smaller eigenvalue of the
   covariance of (cos psi, sin psi) over the used dwells, times 2 (1 for evenly spread headings, 0 for
   one heading), below OBSERVABILITY_REJECT rejects: a bias is then indistinguishable from the signal.
4. Sensor health (sensor_health.py). Dwells with non-finite, out-of-range, saturated or quantised
   gyro samples are left out by the methods; this check rejects when every dwell's gyro output was
   constant and equal across headings (stuck), and when no sigma can be given (None, zero, non-finite).
5. Accelerometer calibration fit (gravity). At a still dwell the Eq. 3-corrected acceleration of a unit
   whose calibration fits it has length 1 g; its median over the used dwells (gravity_g) off by more
   than GRAVITY_TOLERANCE_G says the calibration is another unit's (the shipped Table 1 on a unit of
   the same part: ADXL355 offsets spread +-25 mg, scales a few per cent). The tolerance covers a
   calibration's own fit (1e-4 g rms in the simulator's sweep), its temperature model (about 1 mg over
   the run's few degC when no slope is measured yet) and local gravity against the calibration site
   (up to +-2.7 mg between equator and pole, WGS-84 normal gravity 9.780-9.832 m/s^2). Only the part
   of the mismatch along gravity is seen: an x or y offset of a level sensor changes the length only to
   second order (and looks exactly like a mount tilt). The finding is a warning, not a degradation:
   both methods' headings do not depend on it, because an offset or scale error is constant in the
   sensor frame, so the tilt error it makes leaks a constant rate that the per-axis (ours) or per-lap
   (the paper's) gyro bias absorbs. Measured on the default simulated unit (seed 1, Table 1 against
   its own calibration from `north-finder calibrate`): ours +1.14 vs +1.18 deg error, sigma 0.93 vs
   0.92 deg; the paper's -1.28 vs -1.20 deg. Its cost is elsewhere: leveling levels the sensor to the
   wrong attitude by the x/y offset error, so the yaw axis is tilted and a gyro's g-sensitivity leaks
   more (ours carries that in its sigma); the warning says to calibrate.
"""

import enum
import math
from dataclasses import dataclass, replace

import numpy as np

from companion.northfinding.earth_rate import EARTH_RATE_DPS, horizontal_earth_rate_dps
from companion.northfinding.heading_result import HeadingResult, finite_or_none
from companion.northfinding.sensor_health import QUANTISED_MIN_SAMPLES

Z_LIMIT = 3.0
Z_REJECT = 5.0
AMPLITUDE_MODEL_SD_FRACTION = 0.02
AMPLITUDE_REJECT_FRACTION = 0.25
CHI2_P_LIMIT = 1e-3
CHI2_REJECT_FACTOR = 3.0
OBSERVABILITY_REJECT = 0.05
GRAVITY_TOLERANCE_G = 0.005


class Quality(enum.Enum):
    OK = "ok"
    DEGRADED = "degraded"
    REJECTED = "rejected"


@dataclass(frozen=True)
class EarthRateFit:
    """The data's own horizontal Earth-rate amplitude (deg/s) and its 1-sigma."""

    amplitude_dps: float
    amplitude_sd_dps: float


@dataclass(frozen=True)
class InnovationTest:
    """Sum of squared standardised innovations and the number of scalar measurements."""

    chi2: float
    count: int
    what: str = "innovation"
    """What the statistic sums, as the reasons name it (the carousel's: "lap-consistency")."""


@dataclass(frozen=True)
class ModelCheck:
    """Verdict and the figures behind it (JSON via to_dict)."""

    quality: Quality
    reasons: tuple[str, ...]
    sigma_factor: float
    earth_rate_expected_dps: float
    earth_rate_fitted_dps: float | None
    earth_rate_z: float | None
    latitude_fitted_deg: float | None
    chi2: float | None
    chi2_count: int | None
    chi2_p: float | None
    observability: float
    gravity_g: float | None = None
    warnings: tuple[str, ...] = ()
    """Findings that do not change the verdict (test 5): the caller's output shows them beside it."""

    def to_dict(self) -> dict:
        return {
            "quality": self.quality.value,
            "quality_reasons": list(self.reasons),
            "sigma_factor": finite_or_none(self.sigma_factor),
            "earth_rate_expected_dph": self.earth_rate_expected_dps * 3600.0,
            "earth_rate_fitted_dph": None if self.earth_rate_fitted_dps is None else finite_or_none(self.earth_rate_fitted_dps * 3600.0),
            "earth_rate_z": finite_or_none(self.earth_rate_z),
            "latitude_fitted_deg": finite_or_none(self.latitude_fitted_deg),
            "innovation_chi2": finite_or_none(self.chi2),
            "innovation_count": self.chi2_count,
            "innovation_p": finite_or_none(self.chi2_p),
            "observability": finite_or_none(self.observability),
            "gravity_g": finite_or_none(self.gravity_g),
            "warnings": list(self.warnings),
        }


def observability(yaw_deg) -> float:
    """2 x the smaller eigenvalue of the covariance of (cos psi, sin psi): 1 for headings spread evenly
    around the circle, 0 when they are all one heading (test 3)."""
    psi = np.radians(np.asarray(yaw_deg, dtype=float))
    if psi.size < 2:
        return 0.0
    c = np.cov(np.vstack([np.cos(psi), np.sin(psi)]), bias=True)
    return float(max(0.0, 2.0 * np.linalg.eigvalsh(c)[0]))


def earth_rate_fit_uv(rate_uv_dps, cov_dps2) -> EarthRateFit:
    """A_hat from the (u, v) state and its covariance: |(u, v)| with the noise across the fitted direction
    taken out (sqrt(|(u, v)|^2 - var_perp), the first-order correction of the norm's upward bias, which
    matters when sigma is large: a Rice-distributed norm), and its sd along the fitted direction."""
    u, v = float(rate_uv_dps[0]), float(rate_uv_dps[1])
    a = math.hypot(u, v)
    if not (a > 0 and math.isfinite(a)):
        return EarthRateFit(a, float("inf"))
    e = np.array([u, v]) / a
    perp = np.array([-e[1], e[0]])
    c = np.asarray(cov_dps2)
    a_rice = math.sqrt(max(a * a - max(float(perp @ c @ perp), 0.0), 0.0))
    return EarthRateFit(a_rice, float(math.sqrt(max(float(e @ c @ e), 0.0))))


def earth_rate_fit_dwells(lap, yaw_deg, gyro_xy_dps) -> EarthRateFit | None:
    """Free-amplitude least-squares fit of the dwells' robust gyro x and y means (RobustDwellMeans) to
    x = u cos psi - v sin psi + b_x,lap and y = -u sin psi - v cos psi + b_y,lap (a level gyro, Eq. 1 with
    A free; heading_kalman.py's measurement model without drift, tilt or temperature), each axis weighted
    by its own residual variance; A_hat = |(u, v)| with its sd from the residual scatter, so drift within
    a lap widens it. Method-independent: it judges the data the method used. None when too few dwells."""
    lap = np.asarray(lap)
    psi = np.radians(np.asarray(yaw_deg, dtype=float))
    g = np.asarray(gyro_xy_dps, dtype=float).reshape(-1, 2)
    ok = np.all(np.isfinite(g), axis=1)
    lap, psi, g = lap[ok], psi[ok], g[ok]
    laps = np.unique(lap)
    n_par = 2 + 2 * laps.size
    if 2 * psi.size < n_par + 4:
        return None
    one_hot = (lap[:, None] == laps[None, :]).astype(float)
    zeros = np.zeros_like(one_hot)
    x = np.vstack([np.column_stack([np.cos(psi), -np.sin(psi), one_hot, zeros]),
                   np.column_stack([-np.sin(psi), -np.cos(psi), zeros, one_hot])])
    y = np.concatenate([g[:, 0], g[:, 1]])
    w = np.ones_like(y)
    n = psi.size
    for _ in range(2):
        coef, *_ = np.linalg.lstsq(x * w[:, None], y * w, rcond=None)
        r = y - x @ coef
        dof = max(n - 1 - laps.size, 1)
        var = np.array([float(r[:n] @ r[:n]) / dof, float(r[n:] @ r[n:]) / dof])
        if not np.all(var > 0):
            break
        w = np.concatenate([np.full(n, var[0] ** -0.5), np.full(n, var[1] ** -0.5)])
    xw = x * w[:, None]
    try:
        cov = np.linalg.inv(xw.T @ xw)[:2, :2] * (float(((y - x @ coef) * w) @ ((y - x @ coef) * w)) / max(2 * n - n_par, 1))
    except np.linalg.LinAlgError:
        return None
    return earth_rate_fit_uv(coef[:2], cov)


def stuck_reason(dwells) -> str:
    """Why the gyro is stuck ("" when it is not): a gyro axis constant within every dwell and equal
    across all of them (a noise-free simulation is constant within a dwell, but its value follows the
    heading). dwells: DwellStats."""
    dwells = list(dwells)
    if not dwells:
        return ""
    for axis, name in ((0, "x"), (1, "y")):
        if all(d.health.constant[axis] for d in dwells):
            values = np.array([d.gyro_mean_dps[axis] for d in dwells])
            if np.all(values == values[0]):
                return f"gyro {name} is stuck: {float(values[0]):g} deg/s in every sample of all {len(dwells)} dwells"
    return ""


def dwell_problems(dwells) -> list[tuple[str, ...]]:
    """Each dwell's sensor faults in words (empty when usable): its own health (sensor_health.py) and a
    gyro frozen part-way. An axis that gives one value for a whole dwell of QUANTISED_MIN_SAMPLES or more
    samples while it varies within other dwells of the same recording is stuck there: a live gyro's noise
    never stops for one dwell, and a noise-free simulation is constant in every dwell (stuck_reason
    judges a gyro stuck in all of them). dwells: DwellStats."""
    dwells = list(dwells)
    varies = [any(not d.health.constant[axis] for d in dwells) for axis in (0, 1)]
    out = []
    for d in dwells:
        problems = d.health.problems()
        if d.health.n_samples >= QUANTISED_MIN_SAMPLES:
            stuck = [name for axis, name in ((0, "x"), (1, "y")) if varies[axis] and d.health.constant[axis]]
            if stuck:
                values = ", ".join(f"{d.gyro_mean_dps[axis]:g}" for axis, name in ((0, "x"), (1, "y")) if name in stuck)
                problems += (f"gyro {' and '.join(stuck)} stuck: one value ({values} deg/s) in all {d.health.n_samples} samples, "
                             "while the gyro varies within other dwells",)
        out.append(problems)
    return out


def stuck_dwells_note(dwells, problems) -> str:
    """One line naming the dwells dwell_problems found stuck ("" when none): the first and last, and how many."""
    stuck = [d for d, p in zip(dwells, problems) if any(" stuck: " in q for q in p)]
    if not stuck:
        return ""
    first, last = stuck[0], stuck[-1]
    return (f"gyro stuck in {len(stuck)} dwell(s), lap {first.lap} position {first.position} to lap {last.lap} position {last.position}: "
            "left out")


def check_estimate(
    result: HeadingResult,
    latitude_deg: float,
    used_yaw_deg,
    earth_rate: EarthRateFit | None,
    innovations: InnovationTest | None,
    sensor_reason: str = "",
) -> ModelCheck:
    """The verdict on one estimate (module docstring). used_yaw_deg: yaw of every dwell the method used;
    sensor_reason: why the gyro's data cannot give a heading at all ("" when they can), e.g. stuck_reason."""
    expected = horizontal_earth_rate_dps(latitude_deg)
    rejected, degraded = [], []
    factor = 1.0
    sigma = result.sigma_deg
    if sensor_reason:
        rejected.append(sensor_reason)
    if not math.isfinite(result.heading_deg):
        rejected.append("the method gave no finite heading")
    if sigma is None or not math.isfinite(sigma) or sigma <= 0.0:
        rejected.append("the method gave no uncertainty" if sigma is None else f"the method's sigma {sigma!r} deg is not a positive number")
    obs = observability(used_yaw_deg)
    if obs < OBSERVABILITY_REJECT:
        rejected.append(f"the used headings span too little of the circle (observability {obs:.3f} < {OBSERVABILITY_REJECT}): "
                        "a gyro bias cannot be told from the Earth rate")
    fitted = z = lat_fit = None
    if earth_rate is not None and math.isfinite(earth_rate.amplitude_dps):
        fitted = earth_rate.amplitude_dps
        sd = math.hypot(earth_rate.amplitude_sd_dps, AMPLITUDE_MODEL_SD_FRACTION * expected)
        z = (fitted - expected) / sd if sd > 0 and math.isfinite(sd) else (0.0 if fitted == expected else math.copysign(math.inf, fitted - expected))
        ratio = min(fitted / EARTH_RATE_DPS, 1.0)
        lat_fit = math.degrees(math.acos(ratio))
        if abs(z) > Z_LIMIT:
            rel = fitted / expected - 1.0
            what = (f"fitted horizontal Earth rate {fitted * 3600:.2f} deg/h vs {expected * 3600:.2f} deg/h expected at latitude "
                    f"{latitude_deg:g} deg ({100 * rel:+.0f} %, z = {z:+.1f}; the data fit latitude {lat_fit:.0f} deg)")
            if abs(rel) > AMPLITUDE_REJECT_FRACTION and abs(z) > Z_REJECT:
                rejected.append(what + ": check the latitude, the gyro scale factor and that the vehicle stayed still")
            elif sigma is not None and sigma > 0:
                widened = math.hypot(sigma, math.degrees(abs(rel)))
                factor = max(factor, widened / sigma)
                degraded.append(what + f": sigma widened by the turn such a disturbance causes ({widened / sigma:.2f}x)")
    c2 = p = None
    count = None
    if innovations is not None and innovations.count > 0:
        c2, count = innovations.chi2, innovations.count
        p = _chi2_sf(c2, count)
        if p < CHI2_P_LIMIT:
            f = math.sqrt(c2 / count) if math.isfinite(c2) else math.inf
            if f > CHI2_REJECT_FACTOR:
                rejected.append(f"the residuals are {f:.1f}x the noise model's size ({innovations.what} chi-square {c2:.0f} for {count}, p = {p:.1g})")
            else:
                factor *= f
                degraded.append(f"the residuals exceed the noise model ({innovations.what} chi-square {c2:.0f} for {count}, p = {p:.1g}): "
                                f"sigma x {f:.2f}")
    if rejected:
        quality, reasons = Quality.REJECTED, tuple(rejected + degraded)
    elif degraded:
        quality, reasons = Quality.DEGRADED, tuple(degraded)
    else:
        quality, reasons = Quality.OK, ()
    return ModelCheck(quality, reasons, factor if quality is not Quality.REJECTED else math.nan, expected, fitted, z, lat_fit,
                      c2, count, p, obs)


def gravity_warning(gravity_g) -> tuple[float | None, str]:
    """Test 5 on the used dwells' corrected-acceleration lengths (g): (their median, the warning or "")."""
    g = np.asarray([v for v in gravity_g if math.isfinite(v)], dtype=float)
    if g.size == 0:
        return None, ""
    median = float(np.median(g))
    off_mg = 1000.0 * (median - 1.0)
    if abs(median - 1.0) <= GRAVITY_TOLERANCE_G:
        return median, ""
    return median, (f"the accelerometer calibration does not fit this unit: still dwells read {median:.4f} g ({off_mg:+.1f} mg, "
                    f"tolerance {1000 * GRAVITY_TOLERANCE_G:.0f} mg); the heading does not depend on it, but leveling does: "
                    "run north-finder calibrate and set accel_calibration")


def with_gravity_check(result: HeadingResult, gravity_g) -> HeadingResult:
    """The result with test 5 added to its model check (and its warning to the notes); the verdict and the
    sigma are unchanged. gravity_g: RobustDwellMeans.gravity_g of the dwells the method used."""
    median, warning = gravity_warning(gravity_g)
    if result.check is None:
        return result
    check = replace(result.check, gravity_g=median, warnings=result.check.warnings + ((warning,) if warning else ()))
    return replace(result, check=check, notes=result.notes + ((warning,) if warning else ()))


def apply_check(result: HeadingResult, check: ModelCheck) -> HeadingResult:
    """The result as it may be used: ok unchanged; degraded with sigma (and the per-lap sigmas) times the
    stated factor; rejected with no heading (NaN inside, null in JSON, refused by every consumer)."""
    if check.quality is Quality.OK:
        return replace(result, check=check)
    if check.quality is Quality.DEGRADED and result.sigma_deg is not None:
        f = check.sigma_factor
        return replace(result, sigma_deg=result.sigma_deg * f, sigma_after_lap_deg=tuple(s * f for s in result.sigma_after_lap_deg), check=check)
    return replace(result, heading_deg=math.nan, sigma_deg=None, check=check)


def with_degradation(check: ModelCheck, reason: str, factor: float) -> ModelCheck:
    """The check with one more degradation (a method's own test: carousel_method.py's direction split):
    an ok verdict becomes degraded, a degraded one multiplies its factor; a rejection stays."""
    if check.quality is Quality.REJECTED:
        return replace(check, reasons=check.reasons + (reason,))
    return replace(check, quality=Quality.DEGRADED, reasons=check.reasons + (reason,), sigma_factor=check.sigma_factor * factor)


def chi2_sf(x: float, dof: int) -> float:
    """P(chi-square(dof) > x) (_chi2_sf)."""
    return _chi2_sf(x, dof)


def _chi2_sf(x: float, dof: int) -> float:
    """P(chi-square(dof) > x) = Q(dof / 2, x / 2), the regularised upper incomplete gamma function, by its
    series below a + 1 and its continued fraction (modified Lentz) above (Numerical Recipes 6.2). Plain
    Python: scipy.special would add some 24 MB to the service on the Pi for this one number."""
    if not math.isfinite(x):
        return 0.0
    a, y = 0.5 * dof, 0.5 * max(x, 0.0)
    if y == 0.0:
        return 1.0
    log_front = a * math.log(y) - y - math.lgamma(a)
    if y < a + 1.0:
        term = total = 1.0 / a
        k = a
        while abs(term) > abs(total) * 1e-15:
            k += 1.0
            term *= y / k
            total += term
        return max(0.0, 1.0 - total * math.exp(log_front))
    tiny = 1e-300
    b = y + 1.0 - a
    c, d = 1.0 / tiny, 1.0 / b
    h = d
    for i in range(1, 10_000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return min(1.0, math.exp(log_front) * h)

