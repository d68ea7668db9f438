"""Which gyro, which schedule? Time to 2 and 1 deg for our estimator on the carousel (and the ordered
schedule), per gyro profile and latitude, on the same seeds, beside the white-noise bound; and what limits
it, measured by switching one error term off in the simulator at a time.

    PYTHONPATH=. nice python3 benchmarks/carousel.py [--seeds 8] [--cap-hours 1.5] [--profiles icm42688p ...]
        [--latitudes 35 60] [--schedules carousel-10 carousel-5 ordered static4] [--limits] [--out FILE]

A profile name `part-xN` is an array of N chips of the part (simulation.gyro_count; its bound is the
part's over N: independent chips, an upper bound since co-mounted chips share temperature and the table).
A suffix `+white05` (e.g. `icm42688p+white05`) runs the part under the old vibration assumption: no stage
vibration model (sim/stage_vibration.py), the legacy white 0.05 deg/s per sample whenever a coil is
energised, so a reader sees what a row rests on.

Each run: a fresh simulated rig (seed 9000 + i: unit constants, noise, temperature), leveled, then laps of
the schedule through the real procedure in virtual time (sim/monte_carlo.simulate_dwells; the carousel's
physics are sim/turning_stage.py's) up to --cap-hours of acquisition, then our estimator once (`kalman`:
the carousel estimator on carousel legs, the drift Kalman filter on still dwells), whose estimate after
every lap gives every threshold. Per threshold (hours, moves included):
  bound     the white-noise bound's time (N / (A sigma))^2, two axes, the profile's N (benchmarks/sensors.py)
  RMS       first lap count whose RMS error over the seeds is below it, [90 % bootstrap interval]
  reported  median over seeds of the first time the reported sigma is below it, [90 % order-statistic interval]
and at the cap: RMS, sd(error / sigma), how many `ok` estimates lie beyond 4 sigma. With --limits, the
ICM-42688-P at 35 deg N on the first schedule again with each term off: white noise only; no flicker (bias
instability and rate random walk); no temperature coefficient; no g-sensitivity; no coil vibration; the stage
model's parts; no cross-axis coupling (the gyro's misalignment matrix, whose skew part about z is a heading
error no carousel sees); `--limits LABEL ...` runs only those rows.
"""

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from companion.northfinding.circular import wrap_180
from companion.northfinding.dwell_stats import summarise_dwells
from companion.northfinding.methods import estimate_heading
from companion.procedure.carousel import carousel_schedule
from companion.procedure.schedule import ordered_schedule
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from sim.bias_instability import flat_floor_sum
from sim.monte_carlo import simulate_dwells
from sim.noise_profile import load_noise_profile
from sim.stage_vibration import StageVibration

from sensors import HEADING, bound_hours, fmt, median_interval, rms_time, scenario  # noqa: E402  (benchmarks/ is the script's directory)

THRESHOLDS_DEG = (2.0, 1.0)
LIMITS = {
    "as simulated": {},
    "white noise only": {"bias_instability_dps": (0.0,) * 3, "rate_random_walk_dps_rts": (0.0,) * 3, "temp_coefficient_dps_per_c": (0.0,) * 3,
                         "g_sensitivity_max_dps_per_g": 0.0, "vibration_noise_dps": 0.0},
    "no flicker": {"bias_instability_dps": (0.0,) * 3, "rate_random_walk_dps_rts": (0.0,) * 3},
    "no temperature coefficient": {"temp_coefficient_dps_per_c": (0.0,) * 3},
    "no g-sensitivity": {"g_sensitivity_max_dps_per_g": 0.0},
    "no coil vibration": {"vibration_noise_dps": 0.0, "stage_vibration": StageVibration()},
    "no stage tones (broadband only)": {"stage_vibration": "broadband only"},
    "no stage broadband (tones only)": {"stage_vibration": "tones only"},
    "no cross-axis coupling": {"misalignment_max_rad": 0.0},
    "white noise only, no cross-axis coupling": {"bias_instability_dps": (0.0,) * 3, "rate_random_walk_dps_rts": (0.0,) * 3,
                                                 "temp_coefficient_dps_per_c": (0.0,) * 3, "g_sensitivity_max_dps_per_g": 0.0,
                                                 "vibration_noise_dps": 0.0, "misalignment_max_rad": 0.0},
}
WHITE05 = {"vibration_noise_dps": 0.05, "stage_vibration": StageVibration(), "signal_chain": None}
"""The old assumption: white 0.05 deg/s per sample whenever a coil is energised, no stage model."""


def apply_changes(gyro, changes: dict):
    """The profile's gyro with `changes` (GyroNoise fields; stage_vibration 'broadband only' / 'tones only'
    keeps one part of the profile's own stage model)."""
    changes = dict(changes)
    sv = changes.get("stage_vibration")
    if sv == "broadband only":
        changes["stage_vibration"] = StageVibration((), gyro.stage_vibration.broadband_dps_rthz)
    elif sv == "tones only":
        changes["stage_vibration"] = StageVibration(gyro.stage_vibration.electrical_harmonics_dps, 0.0)
    return replace(gyro, **changes)


def rotation_bound_hours(profile_label: str, latitude: float, sigma_deg: float, rate_rpm: float) -> float:
    """The bound at the rotation frequency (hours of turning data): (N_f / (A sigma))^2 with N_f^2 the
    two-sided density there of what no estimator can tell from the signal, a chip's white N^2 plus its
    simulated flicker (the Gauss-Markov sum, 2 s^2 tau / (1 + (2 pi f tau)^2) each) and random walk
    (K^2 / (2 pi f)^2), over the chip count, plus the stage's broadband vibration (common to the chips).
    The white-noise bound leaves the flicker out; at 10 rpm on the ICM-42688-P it is as large as the white."""
    name, chips = part_and_count(profile_label)
    g = load_noise_profile(name).gyro
    if profile_label.endswith("+white05"):
        g = apply_changes(g, WHITE05)
    f = rate_rpm / 60.0
    n2 = float(np.mean(g.white_noise_dps_rthz[:2])) ** 2
    spec = flat_floor_sum(float(np.mean(g.bias_instability_dps[:2])), float(np.mean(g.rate_random_walk_dps_rts[:2])))
    tau, sig = np.asarray(spec.tau_c_s, dtype=float), np.asarray(spec.sigma, dtype=float)
    flicker = float(np.sum(2.0 * sig**2 * tau / (1.0 + (2.0 * np.pi * f * tau) ** 2)))
    rw = float(np.mean(g.rate_random_walk_dps_rts[:2])) ** 2 / (2.0 * np.pi * f) ** 2
    shared = g.stage_vibration.broadband_dps_rthz ** 2 + g.vibration_noise_dps ** 2 * 0.01  # legacy term per sample at 100 Hz
    nf = math.sqrt((n2 + flicker + rw) / chips + shared)
    return (nf / (horizontal_earth_rate_dps(latitude) * math.radians(sigma_deg))) ** 2 / 3600.0


def schedule_for(name: str, profile):
    if name == "ordered":
        g = profile.gyro
        return ordered_schedule(float(np.mean(g.white_noise_dps_rthz[:2])), float(np.mean(g.bias_instability_dps[:2])))
    if name == "static4":
        # 4-position static laps (0/180/90/270) with the ordered dwell and tilt cycle: the case whose drift the
        # static method cannot tell from the heading (docs/estimator.md "the static method's sigma with 4 positions").
        o = schedule_for("ordered", profile)
        return replace(o, yaw_deg=(0.0, 180.0, 90.0, 270.0), name="static4")
    if name.startswith("carousel-"):
        return carousel_schedule(rate_rpm=float(name.split("-", 1)[1]))
    raise SystemExit(f"unknown schedule {name!r}: ordered, static4 or carousel-<rpm>")


def part_and_count(name: str) -> tuple[str, int]:
    """'icm42688p-x4' -> ('icm42688p', 4): an array of that many chips of the part (simulation.gyro_count)."""
    name = name.split("+", 1)[0]
    if "-x" in name:
        part, count = name.rsplit("-x", 1)
        return part, int(count)
    return name, 1


def one_run(profile_label: str, latitude: float, seed: int, schedule_name: str, cap_h: float, changes: dict):
    profile_name, chips = part_and_count(profile_label)
    profile = load_noise_profile(profile_name)
    if profile_label.endswith("+white05"):
        changes = {**WHITE05, **changes}
    profile = replace(profile, gyro=apply_changes(profile.gyro, changes))
    sched = schedule_for(schedule_name, profile)
    sc = replace(scenario(profile_name, latitude, seed), gyro_count=chips)
    lap_s = simulate_dwells(sc, 1, sched, profile=profile).lap_s
    laps = max(1, int(cap_h * 3600.0 // lap_s))
    run = simulate_dwells(sc, laps, sched, profile=profile)
    # The first lap (no tilt move before it) is shorter than the mean: laps from it overshoot the cap (a 1 h
    # cap gave 1.09 h of carousel-10 before). Keep the laps that fit in the cap at the run's mean lap.
    laps = max(1, min(laps, int(cap_h * 3600.0 / run.lap_s + 1e-9)))
    run = run._replace(dwells=[d for d in run.dwells if d.lap < laps])
    sensors = {"gyro_g_sensitivity_dps_per_g": profile.gyro.g_sensitivity_sd_dps_per_g, "gyro_cross_axis_max": profile.gyro.misalignment_max_rad}
    err, sig = np.full(laps, np.nan), np.full(laps, np.nan)
    quality, final = "error", (np.nan, np.nan)
    try:
        r = estimate_heading("kalman", summarise_dwells(run.dwells, run.accel_model), latitude, run.accel_model, sensors=sensors)
        f = r.check.sigma_factor if r.quality == "degraded" else 1.0
        n = min(laps, len(r.heading_after_lap_deg))
        err[:n] = wrap_180(np.asarray(r.heading_after_lap_deg[:n]) - run.truth_deg)
        sig[:n] = np.asarray(r.sigma_after_lap_deg[:n]) / f
        quality = r.quality
        final = (float(wrap_180(r.heading_deg - run.truth_deg)) if r.usable else np.nan, r.sigma_deg if r.usable else np.nan)
    except Exception as exc:  # noqa: BLE001  (a benchmark row reports a refusal, it does not stop the table)
        quality = f"error: {exc}"
    return err, sig, run.lap_s, quality, final


def evaluate(profile: str, latitude: float, schedule: str, seeds: int, cap_h: float, changes: dict) -> dict:
    runs = [one_run(profile, latitude, 9000 + i, schedule, cap_h, changes) for i in range(seeds)]
    n = min(r[0].size for r in runs)
    errors = np.stack([r[0][:n] for r in runs])
    lap_s = float(np.mean([r[2] for r in runs]))
    res: dict = {"profile": profile, "latitude": latitude, "schedule": schedule, "lap_s": lap_s, "n_laps": n}
    for thr in THRESHOLDS_DEG:
        res[("rms", thr)] = rms_time(errors, lap_s, thr)
        times = []
        for r in runs:
            idx = np.flatnonzero(np.asarray(r[1]) < thr)
            times.append(np.inf if idx.size == 0 else (idx[0] + 1) * r[2] / 3600.0)
        res[("reported", thr)] = median_interval(times)
        res[("bound", thr)] = bound_hours(part_and_count(profile)[0], latitude, thr) / part_and_count(profile)[1]
    fe = np.array([r[4][0] for r in runs])
    fs = np.array([r[4][1] for r in runs])
    ok = np.array([r[3] == "ok" for r in runs])
    z = fe / fs
    res["final_rms"] = float(np.sqrt(np.nanmean(fe**2)))
    res["sd_z"] = float(np.nanstd(z))
    res["ok_beyond_4"] = int(np.sum(ok & (np.abs(z) > 4.0)))
    res["qualities"] = [r[3] if not r[3].startswith("error") else "error" for r in runs]
    res["per_seed"] = "; ".join(f"{e:+.2f}/{s:.2f} {q[:3]}" for e, s, q in zip(fe, fs, res["qualities"]))
    return res


def row(r: dict, cap_h: float, label: str = "") -> str:
    cells = [r["profile"], f"{r['latitude']:g}", r["schedule"] + (f" ({label})" if label else ""),
             f"{r[('bound', 2.0)]:.2f}", f"{r[('bound', 1.0)]:.2f}"]
    for kind in ("rms", "reported"):
        for thr in THRESHOLDS_DEG:
            v, lo, hi = r[(kind, thr)]
            cells.append(f"{fmt(v, cap_h)} [{fmt(lo, cap_h)}, {fmt(hi, cap_h)}]")
    q = r["qualities"]
    cells += [f"{r['final_rms']:.2f}", f"{r['sd_z']:.2f}", str(r["ok_beyond_4"]),
              f"{q.count('ok')}/{q.count('degraded')}/{q.count('rejected') + q.count('error')}", f"{r['lap_s']:.0f}"]
    return "| " + " | ".join(cells) + " |"


HEADER = ["| part | lat | schedule | bound 2 deg | bound 1 deg | RMS 2 deg | RMS 1 deg | reported 2 deg | reported 1 deg | RMS at cap | sd(err/sigma) | ok > 4 sigma | ok/degraded/rejected | lap s |",
          "|---|---:|---|---:|---:|---|---|---|---|---:|---:|---:|---|---:|"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--cap-hours", type=float, default=1.5)
    ap.add_argument("--profiles", nargs="+", default=["icm42688p"])
    ap.add_argument("--latitudes", nargs="+", type=float, default=[35.0, 60.0])
    ap.add_argument("--schedules", nargs="+", default=["carousel-10"])
    ap.add_argument("--limits", nargs="*", default=None, metavar="LABEL",
                    help="also the rows with one term off (all, or only the LIMITS labels given): " + "; ".join(LIMITS))
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--bounds", action="store_true", help="print the bound at the rotation frequency (1 and 2 deg, hours of data) per row and stop")
    args = ap.parse_args()
    if args.bounds:
        for lat in args.latitudes:
            for profile in args.profiles:
                for schedule in args.schedules:
                    if schedule.startswith("carousel-"):
                        rpm = float(schedule.split("-", 1)[1])
                        print(f"{profile} {lat:g} {schedule}: bound at the rotation frequency 2 deg {rotation_bound_hours(profile, lat, 2.0, rpm):.2f} h, "
                              f"1 deg {rotation_bound_hours(profile, lat, 1.0, rpm):.2f} h")
        return
    cpu0, wall0 = time.process_time(), time.perf_counter()
    lines = list(HEADER)
    seeds_lines: list[str] = []

    def emit(line: str) -> None:
        lines.append(line)
        print(line + f"  (CPU so far {time.process_time() - cpu0:.0f} s)", flush=True)
        if args.out:
            args.out.write_text("\n".join(lines) + "\n(partial)\n")

    for lat in args.latitudes:
        for profile in args.profiles:
            for schedule in args.schedules:
                r = evaluate(profile, lat, schedule, args.seeds, args.cap_hours, {})
                emit(row(r, args.cap_hours))
                seeds_lines.append(f"{profile} {lat:g} {schedule}: error/sigma at the cap per seed: {r['per_seed']}")
    if args.limits is not None:
        unknown = [x for x in args.limits if x not in LIMITS]
        if unknown:
            raise SystemExit(f"unknown --limits label(s) {unknown}: {'; '.join(LIMITS)}")
        for label, changes in LIMITS.items():
            if label == "as simulated" or (args.limits and label not in args.limits):
                continue
            r = evaluate("icm42688p", 35.0, args.schedules[0], args.seeds, args.cap_hours, changes)
            emit(row(r, args.cap_hours, label))
            seeds_lines.append(f"icm42688p 35 {args.schedules[0]} ({label}): error/sigma at the cap per seed: {r['per_seed']}")
    lines += [""] + seeds_lines + ["", f"Hours of acquisition (moves included; the bound is sampling time only), {args.seeds} seeds per row (seed 9000 + i, "
              f"heading {HEADING}), capped at {args.cap_hours:g} h; [90 % interval]; 'RMS at cap', sd(err/sigma) and the verdicts are "
              "of the final estimate.", f"CPU {time.process_time() - cpu0:.0f} s, wall {time.perf_counter() - wall0:.0f} s, one process."]
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
