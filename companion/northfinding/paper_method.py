"""The paper's method end to end (Hayashi & Terada 2026): dwells -> initial azimuth ("paper").

Per position: Eq. 3, RKF (Eq. A5-A15), Eq. 4-9, Eq. A2, Eq. 10-11 (position_pipeline). Per lap: gyro
bias removal (gyro_bias; the paper is silent), Eq. 12 fusion and missing rule, Eq. 2 phase fits of the
two half laps and their circular mean (phase_fit).

Combination over laps (our reading of Section 3.6): the paper's statistic is built from per-position
medians over laps (Algorithm 1), so the combined heading is the Eq. 2 half-lap azimuth of the
per-position median lap, median over all laps that have the position. Its sigma is a lap bootstrap:
whole laps resampled with replacement (fixed seed), the same statistic recomputed, circular s.d. of the
replicates. That describes the scatter of this estimator, not its bias (the fixed-amplitude fit with
a = [0.6, 0.4, 0, 0] is biased, METHOD.md "Caution (fit)").

The method needs the paper's schedule: position i at yaw i * 22.5 deg, i = 0..16.
"""

import warnings

import numpy as np

from companion.domain.exceptions import MethodInputError
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.circular import circular_std_deg
from companion.northfinding.dwell_stats import DwellStats, as_dwell_stats
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.gyro_bias import lap_gyro_bias_dps
from companion.northfinding.heading_result import HeadingResult, PositionReport
from companion.northfinding.lap_subsets import paper_k_lap_estimates
from companion.northfinding.phase_fit import lap_initial_azimuth
from companion.northfinding.position_fusion import fuse_position
from companion.northfinding.position_pipeline import PaperPipelineParams, PositionMeans

METHOD_NAME = "paper"
POSITIONS_PER_LAP = 17
YAW_STEP_DEG = 22.5
_YAW_TOL_DEG = 0.1
"""Half a step of a 63.684:1 yaw stage is 0.088 deg: the paper's pipeline takes its nominal 22.5 deg
spacing (as the paper does) from a stage whose recorded angles are within this of it."""


def check_paper_schedule(dwells) -> None:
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
    dwells,
    latitude_deg: float,
    accel_model: AccelTemperatureModel,
    params: PaperPipelineParams = PaperPipelineParams(),
    bootstrap_resamples: int = 200,
    seed: int = 0,
) -> HeadingResult:
    """The paper's initial azimuth from dwells of any number of (possibly partial) laps: Dwells or their
    DwellStats made with accel_model and params (dwell_stats.py)."""
    dwells = list(dwells)
    if not dwells:
        raise MethodInputError("no dwell to estimate from")
    check_paper_schedule(dwells)
    dwells = as_dwell_stats(dwells, accel_model, params)
    amplitude = horizontal_earth_rate_dps(latitude_deg)
    laps = sorted({d.lap for d in dwells})
    x = np.full((len(laps), POSITIONS_PER_LAP), np.nan)
    reports = []
    per_lap = []
    for row, lap in enumerate(laps):
        lap_dwells = [d for d in dwells if d.lap == lap]
        means = [d.paper for d in lap_dwells]
        for d, (value, reason) in zip(lap_dwells, lap_fused_values(lap_dwells, means, params)):
            x[row, d.position] = value
            reports.append(PositionReport(d.lap, d.position, d.yaw_deg, value, reason))
        per_lap.append(_azimuth_of(x[row], amplitude, params))
    heading = _combined_azimuth(x, amplitude, params)
    notes = []
    if not np.isfinite(heading):
        raise MethodInputError("no lap has enough usable positions for the Eq. 2 fit (see the missing positions)")
    used = int(np.sum(np.isfinite(per_lap)))
    sigma = _lap_bootstrap_sigma(x, amplitude, params, bootstrap_resamples, seed)
    if sigma is None:
        notes.append("sigma not available: needs at least 2 laps")
    recorded = {lap: sum(1 for d in dwells if d.lap == lap) for lap in laps}
    partial = [lap for lap in laps if recorded[lap] < POSITIONS_PER_LAP]
    if partial:
        notes.append(f"partial laps (fewer than {POSITIONS_PER_LAP} positions recorded): {partial}")
    return HeadingResult(
        method=METHOD_NAME,
        heading_deg=heading,
        sigma_deg=sigma,
        sigma_kind="lap-bootstrap scatter of the median-lap azimuth (excludes fit bias)",
        latitude_deg=float(latitude_deg),
        laps_total=len(laps),
        laps_used=used,
        per_lap_heading_deg=tuple(per_lap),
        positions=tuple(reports),
        notes=tuple(notes),
    )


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


def _combined_azimuth(x: np.ndarray, amplitude: float, params: PaperPipelineParams) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        median_lap = np.nanmedian(x, axis=0)
    return _azimuth_of(median_lap, amplitude, params)


def _lap_bootstrap_sigma(x, amplitude, params, resamples: int, seed: int) -> float | None:
    n = x.shape[0]
    if n < 2 or resamples < 2:
        return None
    rng = np.random.Generator(np.random.PCG64(seed))
    reps = paper_k_lap_estimates(x[rng.integers(0, n, size=(resamples, n))], amplitude, params.min_points_per_half)
    reps = reps[np.isfinite(reps)]
    return circular_std_deg(reps) if reps.size >= 2 else None
