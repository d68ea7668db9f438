"""Our method on a carousel recording: legs taken while the yaw stage turns -> chunk statistics -> GLS.

`kalman` dispatches here (methods.py) when the recording holds carousel legs (DwellStats.carousel); still
dwells in such a recording are reported and left out (the carousel's estimate does not need them). A leg
with a sensor fault (sensor_health.py) or whose white scatter is more than DISTURBED_FACTOR^2 times the
recording's median in variance (the vehicle moved) is left out and named. The estimate carries the model
check's verdict (model_check.py), with two tests of its own:
- laps: each lap's own estimate of (u, v) against the joint one, chi^2 with 2 (laps - 1) degrees of freedom,
  through model_check's innovation test (degraded with sigma x sqrt(chi^2 / dof), rejected beyond 3x):
  a drift the chunk model does not take (a temperature-driven bias at the rotation frequency, a
  g-sensitivity the prior does not cover) makes the laps disagree;
- directions: the estimate from the clockwise legs against the counter-clockwise ones; an error that flips
  with the direction (a once-per-turn speed ripple through cross-axis coupling) cancels only when both
  are balanced, and a significant split (p < CHI2_P_LIMIT) degrades with sigma widened by half the split.
"""

import math
from dataclasses import replace

import numpy as np

from companion.domain.exceptions import MethodInputError
from companion.northfinding.carousel import (
    ChunkObservation,
    chip_correlation,
    chunk_observations,
    estimate_backlash,
    fit_chunks,
    fit_sums,
    observation_sums,
    white_variances,
)
from companion.northfinding.circular import wrap_180
from companion.northfinding.heading_result import HeadingResult, PositionReport
from companion.northfinding.model_check import (
    CHI2_P_LIMIT,
    InnovationTest,
    apply_check,
    check_estimate,
    chi2_sf,
    dwell_problems,
    earth_rate_fit_uv,
    stuck_reason,
    with_degradation,
)

METHOD_NAME = "kalman"
DISTURBED_FACTOR = 3.0
MIN_CHUNKS_PER_DIRECTION = 4
TABLE_YAW_TOLERANCE_DEG = 0.1
"""How far one lap's or one direction's yaw reference may sit from the others' by the table's geometry, which
the model does not carry and which cancels in the joint estimate: the rotor's lag behind its step count
(about 0.044 deg, opposite in the two directions) and the stage's tilt kinematics (a lap tilted 2.8 deg by
a roll stage on a base pitched 1.5 deg turns the sensor's azimuth by about 0.07 deg; the cycle of tilts is
symmetric). The lap-consistency and direction tests add it to each part's heading variance, so a noise-free
gyro is not degraded for what the back-and-forth, tilt-cycled schedule cancels; on a real gyro (a lap's
sigma of degrees) it changes nothing. Measured on the simulator (issue 24, noise-free runs)."""


def estimate_carousel(stats, latitude_deg: float, g_sensitivity_dps_per_g: float, g_sensitivity_note: str = "",
                      bias_epochs_s: tuple[float, ...] = (), axis_alignment_sd_deg: float = 0.0, axis_alignment_note: str = "") -> HeadingResult:
    """stats: DwellStats (dwell_stats.py), those with a carousel leg are used. g_sensitivity_dps_per_g: the
    prior s.d. of the g-sensitivity nuisance (as kalman_method.estimate_kalman). bias_epochs_s needs no
    handling: every chunk has its own bias. axis_alignment_sd_deg: the s.d. of one chip's gyro x-y axes'
    rotation about z against the sensor frame (alignment_floor_sd_deg): a heading error that turning about
    z cannot see and time does not average, added to every sigma in quadrature (over the chip count: each
    chip its own)."""
    if not (np.isfinite(g_sensitivity_dps_per_g) and g_sensitivity_dps_per_g >= 0.0):
        raise MethodInputError(f"g_sensitivity_dps_per_g must be a finite number >= 0, got {g_sensitivity_dps_per_g!r}")
    stats = list(stats)
    legs = [d for d in stats if d.carousel is not None]
    if not legs:
        raise MethodInputError("no carousel leg (segment taken while the yaw stage turned) to estimate from")
    reasons: dict[tuple[int, int], str] = {}
    obs_by_leg: dict[tuple[int, int], list[ChunkObservation]] = {}
    # One gyro: a leg's faults with the rule for a gyro frozen part-way (model_check.dwell_problems: an axis
    # constant for a whole leg while it varies in others). An array: chip 0's faults leave the leg out; a
    # chip stuck in a leg is left out of it by summarise_leg (carousel.turning_stuck_problems), so one stuck
    # chip does not take the others' legs with it.
    single = not any(d.chips for d in legs)
    faults = dict(zip(((d.lap, d.position) for d in legs), dwell_problems(legs) if single else [d.health.problems() for d in legs]))
    backlash = estimate_backlash([d.carousel for d in legs if d.carousel is not None and not faults[(d.lap, d.position)]])
    for d in stats:
        key = (d.lap, d.position)
        if d.carousel is None:
            reasons[key] = "still dwell in a carousel recording: the carousel estimate does not use it"
            continue
        problems = faults[key]
        if problems:
            reasons[key] = "sensor fault: " + "; ".join(problems)
            continue
        obs = chunk_observations(d.carousel, latitude_deg, backlash.negative_offset_deg)
        if not obs:
            reasons[key] = (f"gyro chips left out: {'; '.join(d.carousel.chips_left_out)}" if d.carousel.chips_left_out else
                            f"leg of {d.carousel.turns:.2f} turns gave no chunk to demodulate (too few samples or too little yaw travel)")
            continue
        obs_by_leg[key] = obs
        reasons[key] = ""
    if not obs_by_leg:
        raise MethodInputError("no usable carousel leg: " + "; ".join(f"lap {k[0]} position {k[1]}: {r}" for k, r in reasons.items() if r)[:400])
    leg_var = {k: max(white_variances(o).values()) for k, o in obs_by_leg.items()}
    typical = float(np.median(list(leg_var.values())))
    for k, v in leg_var.items():
        if typical > 0 and v > DISTURBED_FACTOR**2 * typical:
            reasons[k] = f"disturbed: gyro scatter {math.sqrt(v):.3g} deg/s is {math.sqrt(v / typical):.1f}x the recording's median"
            del obs_by_leg[k]
    obs = [o for k in sorted(obs_by_leg, key=lambda k: obs_by_leg[k][0].t_mid_s) for o in obs_by_leg[k]]
    wv = white_variances(obs)
    n_chips = 1 + max(o.chip for o in obs)
    c0 = min(o.chip for o in obs)  # the first chip with data (chip 0 unless it was left out everywhere)
    fit = fit_chunks(obs, g_sensitivity_dps_per_g, wv)
    laps = sorted({o.lap for o in obs})
    after_h, after_s, per_lap = [], [], []
    lap_fits = []
    info, vec, qq, count = np.zeros_like(fit.cov), np.zeros_like(fit.theta), 0.0, 0
    for lap in laps:
        lap_obs = [o for o in obs if o.lap == lap]
        li, lv, lq = observation_sums(lap_obs, wv, n_chips)
        info, vec, qq, count = info + li, vec + lv, qq + lq, count + len(lap_obs)
        upto = fit_sums(info, vec, qq, count, g_sensitivity_dps_per_g, wv)
        after_h.append(upto.heading_deg)
        after_s.append(upto.sigma_deg)
        own = fit_sums(li, lv, lq, len(lap_obs), g_sensitivity_dps_per_g, wv)
        per_lap.append(own.heading_deg)
        lap_fits.append(own)
    rho = chip_correlation(obs, fit.theta, wv)
    shared = max(1.0, 1.0 + (n_chips - 1) * rho)
    if shared > 1.0:
        after_s = [v * math.sqrt(shared) for v in after_s]
        fit = replace(fit, cov=fit.cov * shared, sigma_deg=fit.sigma_deg * math.sqrt(shared))
        lap_fits = [replace(f, cov=f.cov * shared) for f in lap_fits]
    innovations = _lap_consistency(fit, lap_fits)
    if axis_alignment_sd_deg > 0.0:
        floor = axis_alignment_sd_deg / math.sqrt(n_chips)
        after_s = [math.hypot(v, floor) for v in after_s]
        fit = replace(fit, sigma_deg=math.hypot(fit.sigma_deg, floor))
    split = _direction_split(obs, g_sensitivity_dps_per_g, wv)
    used_legs = [d for d in legs if reasons.get((d.lap, d.position)) == ""]
    dt = _sample_period_s(used_legs)
    notes = (
        f"carousel: {len(obs) // 2} chunks of {sum(d.carousel.turns for d in used_legs):.1f} turns in {len(used_legs)} legs; "
        f"white noise measured gx {math.sqrt(wv[(c0, 0)]):.3g}, gy {math.sqrt(wv[(c0, 1)]):.3g} deg/s per sample"
        f" (density {math.sqrt(wv[(c0, 0)] * dt):.3g}, {math.sqrt(wv[(c0, 1)] * dt):.3g} deg/s/sqrt(Hz) at {1.0 / dt:.4g} Hz, ARW convention;"
        f" it holds the stage's vibration, mostly far from the rotation frequency; the table rate through the cross-axis coupling is regressed out on gz)"
        + (f" (chip {c0} of {n_chips} fused; their residuals correlate {rho:+.2f}, sigma x {math.sqrt(shared):.2f} for what they share)"
           if n_chips > 1 else "") + "; "
        f"noise at the rotation frequency {math.sqrt(fit.noise_factor):.2f}x white (chi-square {fit.chi2:.0f} for {fit.dof};"
        f" density there {math.sqrt(fit.noise_factor * wv[(c0, 0)] * dt):.3g} deg/s/sqrt(Hz): white, flicker and vibration at the rotation frequency, what the heading's sigma is made of)",
        "g-sensitivity (deg/s/g) fitted: " + ", ".join(f"{n} {v:+.3g}" for n, v in zip(("xx", "xy", "yx", "yy"), fit.theta[2:])),
    ) + ((g_sensitivity_note,) if g_sensitivity_note else ()) + ((axis_alignment_note,) if axis_alignment_note else ()) + ((split[2],) if split[2] else ()) + ((backlash.note,) if backlash.note else ()) + _chips_left_out_notes(legs)
    positions = tuple(PositionReport(d.lap, d.position, d.yaw_deg, float("nan") if reasons[(d.lap, d.position)] else float(d.summary.gyro_mean_dps[0]),
                                     reasons[(d.lap, d.position)]) for d in stats)
    result = HeadingResult(
        method=METHOD_NAME,
        heading_deg=fit.heading_deg,
        sigma_deg=fit.sigma_deg,
        sigma_kind="posterior of the carousel demodulation (white noise and the noise at the rotation frequency measured from this recording)",
        latitude_deg=float(latitude_deg),
        laps_total=len({d.lap for d in stats}),
        laps_used=len(laps),
        per_lap_heading_deg=tuple(per_lap),
        positions=positions,
        notes=notes,
        heading_after_lap_deg=tuple(after_h),
        sigma_after_lap_deg=tuple(after_s),
    )
    yaw_cover = _yaw_cover_deg(used_legs)
    check = check_estimate(result, latitude_deg, yaw_cover, earth_rate_fit_uv(fit.theta[:2], fit.cov[:2, :2]), innovations,
                           stuck_reason(legs) if single else "")
    if split[0] > 1.0:
        check = with_degradation(check, split[1], split[0])
    return apply_check(result, check)


def _chips_left_out_notes(legs) -> tuple[str, ...]:
    """One note per chip of an array that summarise_leg left out of some legs: how many, and the first
    leg's reason (a chip stuck for the whole recording would otherwise give a note per leg)."""
    by_chip: dict[str, list[tuple[int, int, str]]] = {}
    for d in legs:
        for p in d.carousel.chips_left_out:
            chip, _, why = p.partition(": ")
            by_chip.setdefault(chip, []).append((d.lap, d.position, why))
    return tuple(f"gyro {chip} left out of {len(v)} of {len(legs)} legs (first lap {v[0][0]} leg {v[0][1]}: {v[0][2]})"
                 for chip, v in sorted(by_chip.items()))


def _table_yaw_cov(uv: np.ndarray) -> np.ndarray:
    """The (u, v) covariance of a heading error of TABLE_YAW_TOLERANCE_DEG: along the tangent of the circle
    through (u, v), of length |(u, v)| x the angle."""
    tangent = np.array([-float(uv[1]), float(uv[0])])
    return np.outer(tangent, tangent) * math.radians(TABLE_YAW_TOLERANCE_DEG) ** 2


def _lap_consistency(fit, lap_fits) -> InnovationTest | None:
    """Each lap's (u, v) against the joint fit's, the heterogeneity statistic sum of d' C_lap^-1 d (the joint
    fit is the laps' information-weighted mean up to the shared priors), each lap's C with the table's yaw
    tolerance (TABLE_YAW_TOLERANCE_DEG): chi-square with 2 (laps - 1)."""
    if len(lap_fits) < 2:
        return None
    chi2 = 0.0
    table = _table_yaw_cov(fit.theta[:2])
    for lf in lap_fits:
        d = lf.theta[:2] - fit.theta[:2]
        chi2 += float(d @ np.linalg.solve(lf.cov[:2, :2] + table, d))
    return InnovationTest(chi2, 2 * (len(lap_fits) - 1), "lap-consistency")


def _direction_split(obs, g_sd: float, wv) -> tuple[float, str, str]:
    """(sigma factor, degradation reason, note) from the clockwise against the counter-clockwise fit."""
    cw = [o for o in obs if o.direction > 0]
    ccw = [o for o in obs if o.direction < 0]
    if len(cw) < 2 * MIN_CHUNKS_PER_DIRECTION or len(ccw) < 2 * MIN_CHUNKS_PER_DIRECTION:
        return 1.0, "", ("carousel turned one way only: an error that flips with the direction cannot be checked"
                         if obs else "")
    a, b = fit_chunks(cw, g_sd, wv), fit_chunks(ccw, g_sd, wv)
    d = a.theta[:2] - b.theta[:2]
    c = a.cov[:2, :2] + b.cov[:2, :2] + 2.0 * _table_yaw_cov(0.5 * (a.theta[:2] + b.theta[:2]))
    chi2 = float(d @ np.linalg.solve(c, d))
    p = chi2_sf(chi2, 2)
    split_deg = abs(wrap_180(a.heading_deg - b.heading_deg))
    note = f"clockwise legs {a.heading_deg:.2f} deg, counter-clockwise {b.heading_deg:.2f} deg (split {split_deg:.2f} deg, p = {p:.2g})"
    if p >= CHI2_P_LIMIT:
        return 1.0, "", note
    joint = fit_chunks(obs, g_sd, wv)
    widened = math.hypot(joint.sigma_deg, 0.5 * split_deg)
    return widened / joint.sigma_deg, (f"the clockwise and counter-clockwise legs disagree ({note}): sigma widened by half the split "
                                       f"({widened / joint.sigma_deg:.2f}x)"), ""


def _sample_period_s(legs) -> float:
    """The recording's sample period (s) from its chunks' spans and sample counts (median over chunks)."""
    periods = [(c.t_last_s - c.t_first_s) / (c.n_samples - 1) for d in legs for c in d.carousel.chunks if c.n_samples > 1 and c.t_last_s > c.t_first_s]
    return float(np.median(periods)) if periods else float("nan")


def _yaw_cover_deg(legs) -> list[float]:
    """Yaw angles standing for the used legs' coverage of the circle (observability, model_check test 3):
    a leg of whole turns covers it evenly; a partial leg by its start and travel."""
    out: list[float] = []
    for d in legs:
        for ch in d.carousel.chunks:
            n = max(2, int(round(8 * ch.turns)))
            out.extend(np.linspace(d.carousel.yaw_start_deg, d.carousel.yaw_start_deg + 360.0 * ch.turns * np.sign(ch.yaw_rate_dps or 1.0),
                                   n, endpoint=False).tolist())
    return out
