"""The selectable estimation methods, by name. Each takes the dwells' statistics (DwellStats, summarised
once by the caller) and returns a HeadingResult."""

import math
from collections.abc import Sequence

from companion.domain.enums import Method
from companion.domain.exceptions import MethodInputError
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.heading_result import HeadingResult
from companion.domain.gyro_datasheets import g_sensitivity_from_sensors, part_figures
from companion.northfinding.kalman_method import estimate_kalman
from companion.northfinding.carousel_method import estimate_carousel
from companion.northfinding.dwell_stats import DwellStats, require_stats
from companion.northfinding.gyro_array import chip_inputs, estimate_array
from companion.northfinding.model_check import (
    apply_check,
    check_estimate,
    dwell_problems,
    earth_rate_fit_dwells,
    stuck_reason,
    with_gravity_check,
)
from companion.northfinding.position_pipeline import PaperPipelineParams

METHOD_NAMES = tuple(m.value for m in Method)


def estimate_heading(
    method: Method | str,
    stats: Sequence[DwellStats],
    latitude_deg: float,
    accel_model: AccelTemperatureModel,
    pipeline: PaperPipelineParams = PaperPipelineParams(),
    sensors: dict | None = None,
    bias_epochs_s: tuple[float, ...] = (),
) -> HeadingResult:
    """stats: the dwells' statistics (dwell_stats.summarise_dwells; with `pipeline` for the paper's method:
    SummaryCollector and storage/recording/summaries.py make them so), checked by each method.
    A recording with carousel legs (segments taken while the yaw stage turned) goes to the carousel
    estimator (carousel_method.py) under `kalman`; the paper's method refuses it (MethodInputError).
    sensors: the recording's `sensors` metadata; `kalman` reads its gyro g-sensitivity figure there (or
    the data-sheet figure of its gyro part; neither is an error: domain/gyro_datasheets.py).
    bias_epochs_s: the recording's restarts (Recording.restarts_after_s); `kalman` re-estimates the gyro
    biases after each (the paper's method fits each lap's own bias anyway).
    A gyro array's still dwells (several chips): each chip is estimated alone and the headings fused
    (gyro_array.py: failed chips left out and named, sigma widened by the chips' scatter); an array's
    carousel legs are fitted jointly by the carousel estimator (each chip its own nuisances, the chips'
    shared noise measured, a failing chip left out and named)."""
    stats = require_stats(stats, accel_model)
    moving = sum(1 for d in stats if d.carousel is not None)
    per_chip = None if moving else chip_inputs(stats)
    if per_chip is not None:
        return estimate_array(lambda chip: estimate_heading(method, chip, latitude_deg, accel_model, pipeline, sensors, bias_epochs_s), per_chip)
    if method == Method.PAPER and moving:
        raise MethodInputError(f"method 'paper' takes still dwells only (Eq. 10-12 average a dwell at one heading), but {moving} of the "
                               f"{len(stats)} segments were taken while the yaw stage turned (a carousel recording): use method 'kalman'")
    if method == Method.PAPER:
        from companion.northfinding.paper_method import estimate_paper  # lazy: the paper's pipeline (scipy.optimize) adds ~38 MB to the service

        return check_paper(estimate_paper(stats, latitude_deg, accel_model, pipeline), stats, latitude_deg)
    if method == Method.KALMAN:
        g, note = g_sensitivity_from_sensors(sensors)
        if moving:
            align_sd, align_note = alignment_floor_sd_deg(sensors)
            result = estimate_carousel(stats, latitude_deg, g, note, tuple(bias_epochs_s), align_sd, align_note)
            return with_gravity_check(result, _used_gravity_g(result, stats))
        result = estimate_kalman(stats, latitude_deg, accel_model, g, tuple(bias_epochs_s), g_sensitivity_note=note)
        return with_gravity_check(result, _used_gravity_g(result, stats))
    raise MethodInputError(f"unknown method {method!r}; known: {', '.join(METHOD_NAMES)}")


CROSS_AXIS_KEY = "gyro_cross_axis_max"
"""sensors key: the gyro's cross-axis sensitivity limit as a fraction (data sheet, e.g. the ICM-42688-P's
+-1.25 % is 0.0125; a simulated unit's profile misalignment_max_rad)."""


def alignment_floor_sd_deg(sensors: dict | None) -> tuple[float, str]:
    """The s.d. (deg) of the heading error from the rotation of the gyro's x and y sensing axes about z
    against the sensor frame, and a note; (0, "") when the recording does not give `gyro_cross_axis_max`.
    Why: a gyro reads M w, M = I + scale + cross-axis coupling; its skew part about z,
    (m_xy - m_yx) / 2, turns the measured Earth-rate vector by that angle, which is the heading error
    itself (measured, docs/estimator.md); rotating the stage about z cannot tell it from the heading and
    no averaging removes it. With each coupling uniform within +-c (the data sheet's limit), its s.d. is
    c / sqrt(6) rad."""
    sensors = sensors or {}
    value = sensors.get(CROSS_AXIS_KEY)
    source = ""
    if value is None:
        try:
            f = part_figures(sensors)
        except KeyError:
            f = None
        if f is None:
            return 0.0, ""
        value, source = f.cross_axis_max, f" ({f.display_name} data sheet; the recording does not give sensors.{CROSS_AXIS_KEY})"
    try:
        c = float(value)
    except (TypeError, ValueError):
        c = float("nan")
    if not (math.isfinite(c) and 0.0 <= c < 0.5):
        raise MethodInputError(f"recording.yaml sensors.{CROSS_AXIS_KEY} must be a fraction in [0, 0.5), got {value!r}")
    sd = math.degrees(c / math.sqrt(6.0))
    return sd, (f"gyro axis alignment: cross-axis sensitivity +-{100 * c:.3g} % turns the gyro's axes by up to {math.degrees(c):.2f} deg "
                f"about z (s.d. {sd:.2f} deg per chip), which turning about z cannot see: in the sigma{source}") if c > 0 else ""


def check_paper(result: HeadingResult, stats: Sequence[DwellStats], latitude_deg: float) -> HeadingResult:
    """The model check of the paper's method (model_check.py): the Earth-rate amplitude of a
    free-amplitude fit to the robust means of the dwells it used, the observability of those positions, a stuck
    gyro; and, since the paper has no rule to leave a faulty dwell out, a rejection when it used one."""
    used = [p for p in result.positions if not p.missing_reason]
    by_key = {(d.lap, d.position): d for d in stats}
    used_stats = [by_key[(p.lap, p.position)] for p in used if (p.lap, p.position) in by_key]
    fit = earth_rate_fit_dwells([d.lap for d in used_stats], [d.yaw_deg for d in used_stats],
                                [d.summary.gyro_mean_dps[:2] for d in used_stats])
    faults = {(d.lap, d.position): f for d, f in zip(stats, dwell_problems(stats))}
    bad = [f"lap {d.lap} position {d.position}: {'; '.join(problems)}" for d in used_stats if (problems := faults[(d.lap, d.position)])]
    sensor = stuck_reason(stats) or (f"method paper used {len(bad)} dwell(s) with sensor faults (it cannot leave them out); first: {bad[0]}"
                                    if bad else "")
    checked = apply_check(result, check_estimate(result, latitude_deg, [p.yaw_deg for p in used], fit, None, sensor))
    return with_gravity_check(checked, [d.summary.gravity_g for d in used_stats])


def _used_gravity_g(result: HeadingResult, stats: Sequence[DwellStats]) -> list[float]:
    """RobustDwellMeans.gravity_g of the dwells the method used (its positions without a missing reason)."""
    used = {(p.lap, p.position) for p in result.positions if not p.missing_reason}
    return [d.summary.gravity_g for d in stats if (d.lap, d.position) in used]
