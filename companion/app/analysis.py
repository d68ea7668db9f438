"""`north-finder analyze`: the paper's statistics and the honest evaluation of one recording.

Runs the paper's pipeline, then Algorithm 1 (5 000 bootstrap laps, PCG64 seed 9), the multi-lap trials
(10 000 per k), the t-test region of Figures 10-11, the honest distinct-lap curve and the white-noise
Cramér-Rao bound measured from the recording itself. Writes summary.json and PNG plots.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.cramer_rao import white_noise_bound_deg, white_noise_density
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.lap_subsets import distinct_lap_curve, paper_k_lap_estimates
from companion.northfinding.paper_bootstrap import (
    PAPER_BOOTSTRAP_LAPS,
    PAPER_SEED,
    PAPER_TRIALS,
    bootstrap_lap_azimuths,
    bootstrap_laps,
    first_k_below,
    t_test_region,
    trial_rms_deg,
)
from companion.domain.enums import Method
from companion.domain.gyro_datasheets import g_sensitivity_from_sensors
from companion.northfinding.carousel import chunk_observations, estimate_backlash, fit_chunks, white_variances
from companion.northfinding.circular import wrap_180
from companion.northfinding.methods import check_paper, estimate_heading
from companion.northfinding.paper_method import estimate_paper, position_matrix
from companion.northfinding.position_pipeline import PaperPipelineParams
from companion.app.json_output import json_text
from companion.storage.output_files import staged_files, write_text_synced
from companion.app.progress import ProgressBar
from companion.storage.recording.summaries import RecordingSummary

SUMMARY_FORMAT_VERSION = 1


@dataclass(frozen=True)
class AnalysisSettings:
    reference_deg: float | None = None
    threshold_deg: float = 1.0
    max_laps: int = 40
    bootstrap_laps: int = PAPER_BOOTSTRAP_LAPS
    trials: int = PAPER_TRIALS
    seed: int = PAPER_SEED
    subset_trials: int = 2000


def lap_duration_s(stats) -> float:
    """Elapsed time of one lap (dwells and moves): median spacing of lap starts, else the one lap's span."""
    starts = [d.t_first_s for d in stats if d.position == 0]
    if len(starts) >= 2:
        return float(np.median(np.diff(starts)))
    return float(stats[-1].t_last_s - stats[0].t_first_s)


def _both_axes_bound(bound_x, bound_y) -> np.ndarray:
    """The bound of both axes' information combined, 1 / sqrt(1 / bx^2 + 1 / by^2), as bx by / sqrt(bx^2 +
    by^2): a stuck gyro's axis measures a noise of 0 and so a bound of 0, which the reciprocal form would
    divide by (a RuntimeWarning); both 0 gives 0."""
    bx, by = np.asarray(bound_x, dtype=float), np.asarray(bound_y, dtype=float)
    norm = np.hypot(bx, by)
    return np.divide(bx * by, norm, out=np.zeros_like(norm), where=norm > 0)


def analyze(rec: RecordingSummary, accel_model: AccelTemperatureModel, settings: AnalysisSettings,
            pipeline: PaperPipelineParams = PaperPipelineParams(), show_progress: bool = True) -> dict:
    """Everything `analyze` reports, as one JSON-ready dict (arrays as lists). `rec`: the recording's
    DwellStats made with accel_model and pipeline (recording/summaries.py summarise_recording)."""
    bar = ProgressBar("analyze", 5) if show_progress else None
    dwells = rec.stats
    result = check_paper(estimate_paper(dwells, rec.meta.latitude_deg, accel_model, pipeline), dwells, rec.meta.latitude_deg)
    _tick(bar, 1)
    amplitude = horizontal_earth_rate_dps(rec.meta.latitude_deg)
    x = position_matrix(result)
    truth = settings.reference_deg if settings.reference_deg is not None else rec.meta.truth_heading_deg
    truth_source = "reference" if settings.reference_deg is not None else ("simulation truth" if truth is not None else None)
    x_star = bootstrap_laps(x, settings.bootstrap_laps, settings.seed)
    az_star = bootstrap_lap_azimuths(x_star, amplitude, pipeline.min_points_per_half)
    _tick(bar, 2)
    per_lap = np.asarray(result.per_lap_heading_deg, dtype=float)
    region = t_test_region(per_lap) if np.isfinite(per_lap).sum() >= 2 else None
    lap_s = lap_duration_s(dwells)
    dwell_per_lap_s = float(np.median([sum(d.n_samples * d.sample_interval_s for d in dwells if d.lap == lap) for lap in {d.lap for d in dwells}]))
    n_x, n_y = white_noise_density(dwells, 0), white_noise_density(dwells, 1)
    k = np.arange(1, settings.max_laps + 1)
    bound_x = white_noise_bound_deg(n_x, amplitude, k * dwell_per_lap_s)
    bound_xy = _both_axes_bound(bound_x, white_noise_bound_deg(n_y, amplitude, k * dwell_per_lap_s))
    assert result.check is not None  # check_paper (above) applied the model check
    summary = {
        "format_version": SUMMARY_FORMAT_VERSION,
        "recording": str(rec.directory),
        "method": result.method,
        "heading_deg": result.heading_deg if result.usable else None,
        "sigma_deg": result.sigma_deg if result.usable else None,
        "quality": result.quality,
        "quality_reasons": list(result.quality_reasons),
        "model_check": result.check.to_dict(),
        "positions_missing": result.to_dict()["positions_missing"],
        "reference_deg": truth,
        "reference_source": truth_source,
        "laps": x.shape[0],
        "lap_duration_s": lap_s,
        "dwell_per_lap_s": dwell_per_lap_s,
        "per_lap_heading_deg": [None if not np.isfinite(v) else float(v) for v in per_lap],
        "t_test_region_deg": None if region is None else region.__dict__,
        "bootstrap": {"laps": settings.bootstrap_laps, "seed": settings.seed, "trials": settings.trials,
                      "azimuth_deg": _list(az_star),
                      "inside_t_region_fraction": None if region is None else float(np.mean(_inside(az_star, region)))},
        "white_noise_dps_rthz": {"gx": n_x, "gy": n_y},
        "cramer_rao_deg": {"laps": k.tolist(), "one_axis_gx": bound_x.tolist(), "two_axes": bound_xy.tolist()},
        "threshold_deg": settings.threshold_deg,
    }
    if truth is not None:
        paper_rms = trial_rms_deg(az_star, truth, settings.max_laps, settings.trials, settings.seed)
        _tick(bar, 3)
        honest = distinct_lap_curve(x, truth, lambda s: paper_k_lap_estimates(s, amplitude, pipeline.min_points_per_half),
                                    settings.max_laps, lap_s, result.method, settings.subset_trials, settings.seed)
        _tick(bar, 4)
        summary["paper_bootstrap_rms_deg"] = paper_rms.tolist()
        summary["paper_bootstrap_first_k_below_threshold"] = first_k_below(paper_rms, settings.threshold_deg)
        summary["distinct_laps"] = honest.to_dict()
        summary["distinct_laps_first_k_below_threshold"] = first_k_below(np.asarray(honest.rms_deg), settings.threshold_deg)
        summary["error_deg"] = float((result.heading_deg - truth + 180.0) % 360.0 - 180.0) if result.usable else None
    _tick(bar, 5)
    return summary


def is_carousel(rec: RecordingSummary) -> bool:
    """Whether the recording holds carousel legs (segments taken while the yaw stage turned)."""
    return any(d.carousel is not None for d in rec.stats)


def analyze_carousel(rec: RecordingSummary, accel_model: AccelTemperatureModel, settings: AnalysisSettings) -> dict:
    """`analyze` of a carousel recording: the paper's statistics need still dwells at its 17 headings, so
    they are left out (said in the summary); our estimate (carousel_method.py) with its model check, its
    heading and sigma after every lap, and with a reference the honest distinct-lap evaluation: for each
    k, the recording cut into disjoint runs of k consecutive laps, each estimated on its own (same
    white level), the RMS of their errors and how many of them lie beyond 4 sigma."""
    meta = rec.meta
    result = estimate_heading(Method.KALMAN, rec.stats, meta.latitude_deg, accel_model, sensors=meta.sensors,
                              bias_epochs_s=rec.restarts_after_s)
    truth = settings.reference_deg if settings.reference_deg is not None else meta.truth_heading_deg
    truth_source = "reference" if settings.reference_deg is not None else ("simulation truth" if truth is not None else None)
    legs = [d for d in rec.stats if d.carousel is not None]
    lap_s = lap_duration_s(rec.stats)
    summary = {
        "format_version": SUMMARY_FORMAT_VERSION,
        "recording": str(rec.directory),
        "schedule": "carousel",
        "method": result.method,
        "heading_deg": result.heading_deg if result.usable else None,
        "sigma_deg": result.sigma_deg if result.usable else None,
        "quality": result.quality,
        "quality_reasons": list(result.quality_reasons),
        "model_check": None if result.check is None else result.check.to_dict(),
        "positions_missing": result.to_dict()["positions_missing"],
        "reference_deg": truth,
        "reference_source": truth_source,
        "laps": result.laps_used,
        "lap_duration_s": lap_s,
        "per_lap_heading_deg": [None if not np.isfinite(v) else float(v) for v in result.per_lap_heading_deg],
        "heading_after_lap_deg": [float(v) for v in result.heading_after_lap_deg],
        "sigma_after_lap_deg": [float(v) for v in result.sigma_after_lap_deg],
        "notes": list(result.notes) + ["the paper's bootstrap statistics need still dwells at its 17 headings: not computed for a carousel recording"],
        "threshold_deg": settings.threshold_deg,
    }
    if truth is not None:
        g, _ = g_sensitivity_from_sensors(meta.sensors)
        used = {(p.lap, p.position) for p in result.positions if not p.missing_reason}
        offset = estimate_backlash([d.carousel for d in legs if d.carousel is not None and not d.health.problems()]).negative_offset_deg
        obs = [o for d in legs if d.carousel is not None and (d.lap, d.position) in used for o in chunk_observations(d.carousel, meta.latitude_deg, offset)]
        laps = sorted({o.lap for o in obs})
        wv = white_variances(obs)
        curve: dict[str, list] = {"laps": [], "elapsed_s": [], "runs": [], "rms_deg": [], "beyond_4_sigma": []}
        for k in range(1, min(settings.max_laps, len(laps)) + 1):
            errors, beyond = [], 0
            for start in range(0, len(laps) - k + 1, k):
                group = set(laps[start: start + k])
                fit = fit_chunks([o for o in obs if o.lap in group], g, wv)
                e = float(wrap_180(fit.heading_deg - truth))
                errors.append(e)
                beyond += int(abs(e) > 4.0 * fit.sigma_deg)
            curve["laps"].append(k)
            curve["elapsed_s"].append(k * lap_s)
            curve["runs"].append(len(errors))
            curve["rms_deg"].append(float(np.sqrt(np.mean(np.square(errors)))))
            curve["beyond_4_sigma"].append(beyond)
        summary["distinct_laps"] = curve
        summary["distinct_laps_first_k_below_threshold"] = first_k_below(np.asarray(curve["rms_deg"]), settings.threshold_deg)
        summary["error_deg"] = float(wrap_180(result.heading_deg - truth)) if result.usable else None
    return summary


def carousel_summary_table(summary: dict) -> str:
    if summary["heading_deg"] is not None:
        lines = [f"heading {summary['heading_deg']:.2f} deg +- {summary['sigma_deg']:.2f} (carousel, {summary['laps']} laps), quality {summary['quality']}"]
    else:
        lines = [f"heading: none - the carousel estimate over {summary['laps']} laps is {summary['quality']}"]
    lines.extend(f"  because {r}" for r in summary["quality_reasons"])
    lines.extend(f"note: {n}" for n in summary["notes"])
    if summary.get("reference_deg") is not None:
        err = "no heading to compare" if summary["error_deg"] is None else f"error {summary['error_deg']:+.2f} deg"
        lines.append(f"reference {summary['reference_deg']:.2f} deg ({summary['reference_source']}), {err}")
        c = summary["distinct_laps"]
        lines.append(f"{'laps':>5} {'hours':>6} {'runs':>5} {'distinct-run RMS':>17} {'beyond 4 sigma':>15}")
        for i, k in enumerate(c["laps"]):
            lines.append(f"{k:>5} {c['elapsed_s'][i] / 3600:>6.2f} {c['runs'][i]:>5} {c['rms_deg'][i]:>17.2f} {c['beyond_4_sigma'][i]:>15}")
    return "\n".join(lines)


def write_report(summary: dict, out_dir, plots: bool = True) -> list[Path]:
    """summary.json (valid JSON: null plus null_reasons for a value that is not finite) and the plots,
    all renamed into out_dir together once complete (a failure leaves none of them half-written)."""
    with staged_files(out_dir, "the analysis report") as stage:
        write_text_synced(stage.path("summary.json"), json_text(summary, indent=1) + "\n")
        if plots:
            from companion.app.plots import plot_analysis  # lazy: plots (matplotlib) only when asked for

            plot_analysis(summary, stage.path)
    return list(stage.staged.values())


def summary_table(summary: dict) -> str:
    if summary["heading_deg"] is not None:
        lines = [f"heading {summary['heading_deg']:.2f} deg (paper method, {summary['laps']} laps), quality {summary['quality']}"]
    else:
        lines = [f"heading: none - the paper method's estimate over {summary['laps']} laps is {summary['quality']}"]
    lines.extend(f"  because {r}" for r in summary["quality_reasons"])
    if summary.get("reference_deg") is not None:
        err = "no heading to compare" if summary["error_deg"] is None else f"error {summary['error_deg']:+.2f} deg"
        lines.append(f"reference {summary['reference_deg']:.2f} deg ({summary['reference_source']}), {err}")
        lines.append(f"{'laps':>5} {'hours':>6} {'paper bootstrap RMS':>20} {'distinct-lap RMS [95% CI]':>28} {'CRB 1 axis':>11}")
        honest = summary["distinct_laps"]
        for i, k in enumerate(honest["laps"]):
            if k in (1, 2, 5, 10, 17, 20, 30, 40) or k == honest["laps"][-1]:
                lines.append(
                    f"{k:>5} {honest['elapsed_s'][i] / 3600:>6.2f} {summary['paper_bootstrap_rms_deg'][k - 1]:>20.2f} "
                    f"{honest['rms_deg'][i]:>9.2f} [{honest['ci_low_deg'][i]:6.2f}, {honest['ci_high_deg'][i]:6.2f}]      "
                    f"{summary['cramer_rao_deg']['one_axis_gx'][k - 1]:>11.2f}"
                )
        thr = summary["threshold_deg"]
        lines.append(f"first k with RMS < {thr:g} deg: paper bootstrap {summary['paper_bootstrap_first_k_below_threshold']}, "
                     f"distinct laps {summary['distinct_laps_first_k_below_threshold']}")
    else:
        lines.append("no reference heading (give --reference-deg): RMS figures need one")
    lines.append(f"white noise measured: gx {summary['white_noise_dps_rthz']['gx']:.2e}, gy {summary['white_noise_dps_rthz']['gy']:.2e} deg/sqrt(s)")
    return "\n".join(lines)


def _inside(az, region) -> np.ndarray:
    a = np.asarray(az, dtype=float)
    a = a[np.isfinite(a)]
    dev = (a - region.centre_deg + 180.0) % 360.0 - 180.0 + region.centre_deg
    return (dev >= region.lower_deg) & (dev <= region.upper_deg)


def _list(a) -> list:
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(a, dtype=float)]


def _tick(bar, n) -> None:
    if bar is not None:
        bar.update(n)
