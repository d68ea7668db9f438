"""The paper's method end to end (Hayashi & Terada 2026): dwells -> initial azimuth ("paper").

Per position: Eq. 3, RKF (Eq. A5-A15), Eq. 4-9, Eq. A2, Eq. 10-11 (position_pipeline). Per lap: gyro
bias removal (gyro_bias; the paper is silent), Eq. 12 fusion and missing rule, Eq. 2 phase fits of the
two half laps and their circular mean (phase_fit).

Combination over laps (our reading of Section 3.6): the paper's statistic is built from per-position
medians over laps (Algorithm 1), so the combined heading is the Eq. 2 half-lap azimuth of the
per-position median lap, median over all laps that have the position. It needs at least one lap that
gives an estimate by itself: a median lap patched together from laps none of which has enough positions
is no lap the paper would fit (a recording cut early gave 33.26 deg for a truth of 123 that way).

Sigma: three parts in quadrature (sigma_parts_deg), none of which the others contain.
- Lap scatter: whole laps resampled with replacement (fixed seed), the same statistic recomputed,
  circular s.d. of the replicates. It needs 2 or more laps with an estimate: with one lap there is no
  scatter to measure and the paper's pipeline has no within-lap noise model (its Eq. 10 values carry no
  error), so the method gives no heading rather than one without an uncertainty (MethodInputError).
- Fit bias: Eq. 2 fixes the amplitude at A = Omega cos L, while Eq. 12 with a = [0.6, 0.4, 0, 0] gives
  the fused signal the amplitude a0 A (omega^ar carries no Earth rate, docs/method.md "Caution (fit)"), so
  the 9-point second half's phase, and the lap azimuth, are off by up to +-2.15 deg depending on the
  heading (more with missing positions). That error is the paper's pipeline, not noise; it is known
  given the heading and the positions used, so it is computed (the same Eq. 12 weights and Eq. 2
  half-lap fits on the noise-free fused signal a0 A cos(psi + H) - a2 A sin(psi + H), with the median
  lap's positions) at the heading H whose noise-free estimate is the one made, and counted in sigma as
  a systematic error. On the noise-free `ideal`
  profile at heading 101.25 it is -0.654 deg, the whole error there.
- Resolution: 0.01 deg (RESOLUTION_DEG), the floor for laps that agree exactly (noise-free or copied
  data): Eq. 2 is solved with curve_fit, whose stopping tolerance leaves the phase up to 0.003 deg from
  the least-squares minimum (0.0018 on noise-free laps over headings 0..360 every 0.5 deg, 0.0026 with
  noise; tests), and the reported sigma must never claim better than the solver delivers.
So sigma_deg is an RMS error of this estimator about the truth, never 0 and never missing with a
heading; the notes give the parts.

The method needs the paper's schedule: position i at yaw i * 22.5 deg, i = 0..16.
"""

import warnings
from collections.abc import Iterable, Sequence

import numpy as np

from companion.domain.exceptions import MethodInputError
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.circular import circular_std_deg, wrap_180
from companion.northfinding.dwell_stats import DwellStats, require_stats
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.gyro_bias import lap_gyro_bias_dps
from companion.northfinding.heading_result import HeadingResult, PositionReport
from companion.northfinding.lap_subsets import paper_k_lap_estimates
from companion.northfinding.phase_fit import lap_initial_azimuth, lap_initial_azimuth_batch
from companion.northfinding.position_fusion import fuse_position
from companion.northfinding.position_pipeline import PaperPipelineParams, PositionMeans

METHOD_NAME = "paper"
POSITIONS_PER_LAP = 17
YAW_STEP_DEG = 22.5
RESOLUTION_DEG = 0.01
"""The floor of sigma: the Eq. 2 solver's resolution, 0.003 deg at worst (module docstring), with margin."""
_YAW_TOL_DEG = 0.1
"""Half a step of a 63.684:1 yaw stage is 0.088 deg: the paper's pipeline takes its nominal 22.5 deg
spacing (as the paper does) from a stage whose recorded angles are within this of it."""


def check_paper_schedule(dwells: Iterable[DwellStats]) -> None:
    """Raise MethodInputError unless every dwell sits at the paper's yaw i * 22.5 deg, i = 0..16 (within
    _YAW_TOL_DEG)."""
    for d in dwells:
        if not (0 <= d.position < POSITIONS_PER_LAP) or abs(d.yaw_deg - YAW_STEP_DEG * d.position) > _YAW_TOL_DEG:
            raise MethodInputError(
                f"method 'paper' needs the paper's schedule (position i at yaw i*22.5 deg, i = 0..16); "
                f"lap {d.lap} position {d.position} is at yaw {d.yaw_deg:g} deg"
            )


def lap_fused_values(dwells: list[DwellStats], means: list[PositionMeans], params: PaperPipelineParams):
    """Bias removal and Eq. 12 for one lap: list of (value_dps, missing_reason) in dwell order."""
    yaw = [d.yaw_deg for d in dwells]
    bias_x = lap_gyro_bias_dps(yaw, [m.omega_x_c for m in means])
    bias_y = lap_gyro_bias_dps(yaw, [m.omega_y_c for m in means])
    if not (np.isfinite(bias_x) and np.isfinite(bias_y)):
        return [(float("nan"), "lap has fewer than 3 distinct headings: gyro bias not removable")] * len(dwells)
    out = []
    for m in means:
        f = fuse_position(
            m.omega_x_c - bias_x, m.omega_x_ar, m.omega_y_c - bias_y, m.omega_y_ar,
            weights=params.fusion_weights, window_dps=params.window_dps,
        )
        out.append((f.rate_dps, f.missing_reason))
    return out


def estimate_paper(
    dwells: Sequence[DwellStats],
    latitude_deg: float,
    accel_model: AccelTemperatureModel,
    params: PaperPipelineParams = PaperPipelineParams(),
    bootstrap_resamples: int = 200,
    seed: int = 0,
) -> HeadingResult:
    """The paper's initial azimuth from dwells of any number of (possibly partial) laps: their DwellStats
    made with accel_model and params (dwell_stats.py; the caller summarises once). Raises MethodInputError when no lap gives
    an estimate, or (with a sigma asked for) fewer than 2 do. bootstrap_resamples < 2 computes no sigma
    (sigma_deg None), for callers that only take the estimates (sim/monte_carlo.py); every user-facing
    path (methods.estimate_heading, analyze) asks for the default 200."""
    dwells = list(dwells)
    if not dwells:
        raise MethodInputError("no dwell to estimate from")
    check_paper_schedule(dwells)
    dwells = require_stats(dwells, accel_model, params)
    amplitude = horizontal_earth_rate_dps(latitude_deg)
    laps = sorted({d.lap for d in dwells})
    x = np.full((len(laps), POSITIONS_PER_LAP), np.nan)
    reports = []
    per_lap = []
    for row, lap in enumerate(laps):
        lap_dwells = [d for d in dwells if d.lap == lap]
        means = [d.paper for d in lap_dwells if d.paper is not None]
        assert len(means) == len(lap_dwells)  # require_stats checked that each carries the pipeline's results
        for d, (value, reason) in zip(lap_dwells, lap_fused_values(lap_dwells, means, params)):
            x[row, d.position] = value
            reports.append(PositionReport(d.lap, d.position, d.yaw_deg, value, reason))
        per_lap.append(_azimuth_of(x[row], amplitude, params))
    used = int(np.sum(np.isfinite(per_lap)))
    if used == 0:
        raise MethodInputError(
            f"no lap has enough usable positions for the Eq. 2 fit ({params.min_points_per_half} in a half lap, after the "
            f"Eq. 12 window; {len(laps)} lap(s) recorded, see the missing positions)"
        )
    with_sigma = bootstrap_resamples >= 2
    if with_sigma and used < 2:
        raise MethodInputError(
            f"method 'paper' measures its uncertainty from the scatter between laps: {used} of {len(laps)} lap(s) gave an "
            "estimate, it needs 2 or more (record more laps, or use method 'kalman', which needs no second lap)"
        )
    heading = _combined_azimuth(x, amplitude, params)
    if not np.isfinite(heading):
        raise MethodInputError("the per-position median lap has too few usable positions for the Eq. 2 fit")
    notes = []
    sigma = None
    if with_sigma:
        parts = sigma_parts_deg(x, heading, amplitude, params, bootstrap_resamples, seed)
        sigma = parts["total"]
        notes.append(
            f"sigma {sigma:.3g} deg = lap scatter {parts['lap_scatter']:.3g}, Eq. 2 fit bias at this heading "
            f"{parts['fit_bias']:+.3g} (fixed amplitude A against the fused a0 A: docs/method.md 'Caution (fit)'), "
            f"resolution {parts['resolution']:g} deg, in quadrature"
        )
    else:
        notes.append("sigma not computed (bootstrap_resamples < 2)")
    recorded = {lap: sum(1 for d in dwells if d.lap == lap) for lap in laps}
    partial = [lap for lap in laps if recorded[lap] < POSITIONS_PER_LAP]
    if partial:
        notes.append(f"partial laps (fewer than {POSITIONS_PER_LAP} positions recorded): {partial}")
    return HeadingResult(
        method=METHOD_NAME,
        heading_deg=heading,
        sigma_deg=sigma,
        sigma_kind="RMS error: lap-bootstrap scatter of the median-lap azimuth, its Eq. 2 fit bias and the solver resolution",
        latitude_deg=float(latitude_deg),
        laps_total=len(laps),
        laps_used=used,
        per_lap_heading_deg=tuple(per_lap),
        positions=tuple(reports),
        notes=tuple(notes),
    )


def sigma_parts_deg(x, heading_deg: float, amplitude: float, params: PaperPipelineParams, resamples: int, seed: int) -> dict:
    """The parts of the paper method's sigma (module docstring), deg: lap_scatter, fit_bias (signed),
    resolution, and total (their quadrature sum). x: (laps, 17) Eq. 12 values with 2 or more laps that
    give an estimate."""
    scatter = _lap_bootstrap_scatter(x, amplitude, params, resamples, seed)
    bias = fit_bias_at_estimate_deg(heading_deg, np.isfinite(_median_lap(x)), amplitude, params)
    return {"lap_scatter": scatter, "fit_bias": bias, "resolution": RESOLUTION_DEG,
            "total": float(np.sqrt(scatter**2 + bias**2 + RESOLUTION_DEG**2))}


def fit_bias_at_estimate_deg(estimate_deg: float, used, amplitude: float, params: PaperPipelineParams, iterations: int = 8) -> float:
    """The fit bias b(H) at the true heading H whose noise-free estimate is estimate_deg: H + b(H) = estimate,
    solved by fixed-point iteration H <- estimate - b(H) (b changes by at most 0.1 deg per deg of heading,
    so each step gains a factor of 10 or more). b(estimate) itself would be off by b' b: 0.04 deg at 101.25."""
    h = estimate_deg
    for _ in range(iterations):
        h = estimate_deg - fit_bias_deg(h, used, amplitude, params)
    return wrap_180(estimate_deg - h)


def fit_bias_deg(heading_deg: float, used, amplitude: float, params: PaperPipelineParams) -> float:
    """The error (deg, signed) the Eq. 12 weights and the fixed-amplitude Eq. 2 half-lap fits make on
    noise-free data at heading_deg with the positions `used` (17 booleans): omega_x^c = A cos(psi + H),
    omega_y^c = -A sin(psi + H), omega^ar = 0 (a still platform), fused by Eq. 12 (docs/method.md "Caution (fit)")."""
    psi = np.radians(np.arange(POSITIONS_PER_LAP) * YAW_STEP_DEG + heading_deg)
    w = params.fusion_weights
    fused = np.where(np.asarray(used, dtype=bool), amplitude * (w[0] * np.cos(psi) - w[2] * np.sin(psi)), np.nan)
    fitted = lap_initial_azimuth_batch(fused[None, :], amplitude, params.min_points_per_half)[0]
    return wrap_180(fitted - heading_deg) if np.isfinite(fitted) else 0.0


def position_matrix(result) -> np.ndarray:
    """X of Algorithm 1, as (laps, 17): the Eq. 12 value of every (lap, position), NaN when missing."""
    laps = sorted({p.lap for p in result.positions})
    row = {lap: i for i, lap in enumerate(laps)}
    x = np.full((len(laps), POSITIONS_PER_LAP), np.nan)
    for p in result.positions:
        x[row[p.lap], p.position] = p.value_dps
    return x


def _azimuth_of(lap_values: np.ndarray, amplitude: float, params: PaperPipelineParams) -> float:
    idx = np.arange(POSITIONS_PER_LAP)
    return lap_initial_azimuth(idx, idx * YAW_STEP_DEG, lap_values, amplitude, params.min_points_per_half).azimuth_deg


def _median_lap(x: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(x, axis=0)


def _combined_azimuth(x: np.ndarray, amplitude: float, params: PaperPipelineParams) -> float:
    return _azimuth_of(_median_lap(x), amplitude, params)


def _lap_bootstrap_scatter(x, amplitude, params, resamples: int, seed: int) -> float:
    """Circular s.d. (deg) of the median-lap azimuth over lap bootstrap replicates (0 when they agree)."""
    n = x.shape[0]
    rng = np.random.Generator(np.random.PCG64(seed))
    reps = paper_k_lap_estimates(x[rng.integers(0, n, size=(resamples, n))], amplitude, params.min_points_per_half)
    reps = reps[np.isfinite(reps)]
    return circular_std_deg(reps) if reps.size >= 2 else 0.0
