"""Our method end to end ("kalman", the default): dwells -> robust summaries -> drift Kalman filter.

Any schedule is accepted (the data's yaw_deg says where each position was). A dwell whose own gyro
scatter is more than 3 times the recording's median (the vehicle moved or was touched; scatter below
SCATTER_FLOOR_DPS, far under any gyro's noise, counts as none, so a noise-free simulation's rounding
is not a disturbance) is left out and reported; so is a dwell shorter than 1 s and one whose gyro
samples are faulty (out of range, saturated, quantised, mostly missing: sensor_health.py). The
estimate then goes through the model check (model_check.py) and carries its verdict.
per_lap_heading_deg are independent one-lap estimates (same drift rates); the result's heading and
sigma use every lap.
"""

from collections.abc import Sequence

import numpy as np

from companion.domain.exceptions import MethodInputError
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.cramer_rao import white_noise_density
from companion.northfinding.dwell_stats import DwellStats, require_stats
from companion.northfinding.heading_kalman import heading_kalman
from companion.northfinding.heading_result import HeadingResult, PositionReport
from companion.northfinding.model_check import (
    InnovationTest,
    apply_check,
    check_estimate,
    dwell_problems,
    earth_rate_fit_uv,
    stuck_dwells_note,
    stuck_reason,
)

METHOD_NAME = "kalman"
DISTURBED_FACTOR = 3.0
SCATTER_FLOOR_DPS = 1e-6
MIN_DWELL_S = 1.0


def estimate_kalman(
    dwells: Sequence[DwellStats], latitude_deg: float, accel_model: AccelTemperatureModel, g_sensitivity_dps_per_g: float,
    bias_epochs_s: tuple[float, ...] = (), g_sensitivity_note: str = "",
) -> HeadingResult:
    """dwells: the dwells' statistics (dwell_stats.py DwellStats, made with accel_model; summarised once by the caller).
    g_sensitivity_dps_per_g: the gyro's linear-acceleration sensitivity (prior s.d. of the g-sensitivity
    nuisance), from the sensor's figures (the config's, else the part's data sheet: domain/gyro_datasheets.py);
    g_sensitivity_note says where it came from when that is worth a note. bias_epochs_s: the recording's
    restarts (a resumed run), after which the gyro biases are estimated afresh."""
    if not (np.isfinite(g_sensitivity_dps_per_g) and g_sensitivity_dps_per_g >= 0.0):
        raise MethodInputError(f"g_sensitivity_dps_per_g must be a finite number >= 0, got {g_sensitivity_dps_per_g!r}")
    dwells = list(dwells)
    if not dwells:
        raise MethodInputError("no dwell to estimate from")
    dwells = require_stats(dwells, accel_model)
    summaries = [d.summary for d in dwells]
    faults = dwell_problems(dwells)
    scatter = np.array([max(s.gyro_sd_dps[0], s.gyro_sd_dps[1]) if not f else np.nan for s, f in zip(summaries, faults)])
    typical = max(float(np.nanmedian(scatter)) if np.isfinite(scatter).any() else 0.0, SCATTER_FLOOR_DPS)
    reasons = []
    for s, sc, f in zip(summaries, scatter, faults):
        if f:
            reasons.append("sensor fault: " + "; ".join(f))
        elif s.duration_s < MIN_DWELL_S:
            reasons.append(f"dwell {s.duration_s:.2f} s is shorter than {MIN_DWELL_S:g} s")
        elif sc > DISTURBED_FACTOR * typical:
            reasons.append(f"disturbed: gyro scatter {sc:.3g} deg/s is {sc / typical:.1f}x the recording's median")
        else:
            reasons.append("")
    used = [s for s, r in zip(summaries, reasons) if not r]
    if len({round(s.yaw_deg % 360.0, 6) for s in used}) < 3:
        raise MethodInputError("method 'kalman' needs usable dwells at 3 or more distinct headings" + _left_out(dwells, reasons))
    quiet = [d for d, r in zip(dwells, reasons) if not r]
    noise = (white_noise_density(quiet, 0), white_noise_density(quiet, 1))
    g_note = g_sensitivity_note
    k = heading_kalman(used, latitude_deg, noise, g_sensitivity_sd_dps_per_g=g_sensitivity_dps_per_g, bias_epochs_s=tuple(bias_epochs_s))
    per_lap = []
    for lap in sorted({s.lap for s in summaries}):
        lap_used = [s for s in used if s.lap == lap]
        if len({round(s.yaw_deg % 360.0, 6) for s in lap_used}) < 3:
            per_lap.append(float("nan"))
            continue
        per_lap.append(heading_kalman(lap_used, latitude_deg, noise, models=k.drift, g_sensitivity_sd_dps_per_g=g_sensitivity_dps_per_g,
                                      bias_epochs_s=tuple(bias_epochs_s)).heading_deg[-1])
    z = {(s.lap, s.position): m for s, m in zip(sorted(used, key=lambda s: s.t_mid_s), k.measurements_dps)}
    reports = tuple(
        PositionReport(s.lap, s.position, s.yaw_deg, float(z[(s.lap, s.position)][0]) if not r else float("nan"), r)
        for s, r in zip(summaries, reasons)
    )
    notes = (
        f"white noise measured gx {noise[0]:.3g}, gy {noise[1]:.3g} deg/sqrt(s); "
        "most likely drift: " + "; ".join(
            f"{ax} floor {d.floor_dps:.2g} deg/s, rate random walk {d.rate_random_walk_dps_rts:.2g} deg/s/sqrt(s)"
            for ax, d in zip(("gx", "gy"), k.drift)
        ),
    ) + ((g_note,) if g_note else ()) + ((stuck,) if (stuck := stuck_dwells_note(dwells, faults)) else ()) + ((f"gyro biases estimated afresh after {len(bias_epochs_s)} restart(s)",) if bias_epochs_s else ())
    result = HeadingResult(
        method=METHOD_NAME,
        heading_deg=k.heading_deg[-1],
        sigma_deg=k.sigma_deg[-1],
        sigma_kind="posterior of the drift Kalman filter (noise and drift estimated from this recording)",
        latitude_deg=float(latitude_deg),
        laps_total=len(per_lap),
        laps_used=int(np.sum(np.isfinite(per_lap))),
        per_lap_heading_deg=tuple(per_lap),
        positions=reports,
        notes=notes,
        heading_after_lap_deg=k.heading_deg,
        sigma_after_lap_deg=k.sigma_deg,
    )
    check = check_estimate(result, latitude_deg, [s.yaw_deg for s in used], earth_rate_fit_uv(k.rate_uv_dps, k.rate_uv_cov_dps2),
                           InnovationTest(k.innovation_chi2, k.innovation_count), stuck_reason(dwells))
    return apply_check(result, check)


def _left_out(dwells: Sequence[DwellStats], reasons: Sequence[str]) -> str:
    """How many dwells were left out and the first one's reason, for the refusal ("" when none was)."""
    out = [(d, r) for d, r in zip(dwells, reasons) if r]
    if not out:
        return ""
    d, r = out[0]
    return f"; {len(out)} of {len(dwells)} dwell(s) left out, first lap {d.lap} position {d.position}: {r}"
