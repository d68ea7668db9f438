"""`north-finder` command line: run, simulate, replay, analyze, allan, calibrate, check-config, hw-check.

Exit status: 0 success, 2 bad input, a failed procedure or a file that cannot be read or written (one
line on stderr naming what and where), 3 hw-check found a part that failed, 1 for anything unexpected
(a bug: the traceback is printed).
"""

import argparse
import ctypes
import ctypes.util
import logging
import math
import os
import shlex
import signal
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from companion.domain.version import package_version
from companion.domain.gyro_datasheets import PART_NAMES, figures_for, supplied_gyro
from companion.app.allan_report import allan_report
from companion.app.bench import format_table, run_bench
from companion.app.cli_args import OneLineParser, heading_deg, latitude_deg, number, path_text, whole_number
from companion.app.config import MAX_LAPS, load_config
from companion.app.json_output import json_text
from companion.app.plots import NO_MATPLOTLIB_NOTE, matplotlib_installed
from companion.app.progress import ProgressBar
from companion.app.report import format_result
from companion.app.rig_factory import open_configured_rig
from companion.app.runner import build_service, open_link
from companion.domain.enums import Method
from companion.domain.exceptions import AlreadyRunning, NorthFinderError
from companion.domain.live_settings import LAPS
from companion.domain.ports import Clock
from companion.hardware.clock import MonotonicClock
from companion.hardware.gpio_stepper import request_stepper_lines
from companion.hardware.hw_check import hw_check
from companion.hardware.gyro_parts import open_gyro_bus
from companion.hardware.rig import open_accel_bus
from companion.northfinding.earth_rate import MAX_ABS_LATITUDE_DEG
from companion.northfinding.methods import METHOD_NAMES, estimate_heading
from companion.northfinding.position_pipeline import PaperPipelineParams
from companion.procedure.accel_calibration import CALIBRATION_MIN_POSITIONS, calibration_max_step, calibration_sweep
from companion.procedure.homing import find_home_edge, measure_turn_steps
from companion.procedure.carousel import DEFAULT_LEG_TURNS, DEFAULT_RATE_RPM, DEFAULT_WRAP_LIMIT_TURNS, MAX_RATE_RPM, carousel_schedule
from companion.procedure.schedule import Schedule, paper_schedule
from companion.service.autopilot_setup import setup_autopilot
from companion.service.stage_state import StageState, read_stage_state, write_stage_state
from companion.service.vehicle_state import VehicleState
from companion.storage.calibration_file import load_accel_calibration, save_accel_calibration
from companion.storage.instance_lock import recordings_lock
from companion.storage.output_files import make_directory, staged_directory
from companion.storage.recording.journal import latest_running, update_journal
from companion.storage.recording.summaries import summarise_recording
from sim.clock import VirtualClock
from sim.emulated_rig import emulated_buses
from sim.noise_profile import load_noise_profile
from sim.rig import simulate_recording
from sim.scenario import MAX_GYRO_COUNT, MAX_MISSED_STEP_PROBABILITY, MAX_SAMPLE_RATE_HZ, MAX_SEED, SimScenario, samples_per_position_problem
from sim.world import SimWorld

MAX_ANALYZE_LAPS = 200
MAX_CALIBRATION_SAMPLES = 10000
MAX_BASE_TILT_DEG = 90.0
MAX_INJECT_FOR_S = 30 * 86400.0
MAX_G_SENSITIVITY_DPS_PER_G = 10.0
"""--gyro-g-sensitivity's bound: 100 times the worst part we know (the MPU-9250's 0.1 deg/s/g)."""


EXIT_REJECTED = 3
PATH_ARGUMENTS = {"config", "out", "directory", "source", "accel_calibration", "profile"}

def main(argv=None) -> int:
    try:
        args = _parser().parse_args(argv)
        _setup_logging(args.log_level)
        _fixed_mmap_threshold()
        status = args.func(args)
        sys.stdout.flush()  # here, not at exit, so a closed pipe is the BrokenPipeError below
        return status
    except NorthFinderError as exc:
        print(f"north-finder: error: {exc}", file=sys.stderr)
        if exc.__cause__ is not None:
            # a chained cause (`raise ... from exc`: a device, a link, a disk) goes to the log with its
            # traceback, which the systemd unit's journal keeps at its info level
            logging.getLogger("north-finder").info("caused by", exc_info=exc.__cause__)
        return 2
    except BrokenPipeError:
        # the reader of our output went away (`north-finder replay --json DIR | head -1`): what it read is
        # all it wanted, as for any Unix filter. Python would print an error at exit while flushing the
        # closed pipe, so stdout goes to /dev/null first; exit 141 (128 + SIGPIPE) as a shell's filter does.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except OSError as exc:
        print(f"north-finder: error: {f'{exc.filename}: ' if exc.filename else ''}{exc.strerror or exc}", file=sys.stderr)
        return 2


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="north-finder", description="True-north finding with MEMS sensors on a 3-axis turntable.")
    p.add_argument("--version", action="version", version=f"north-finder {package_version()}",
                   help="print the installed version and exit")
    p.add_argument("--log-level", default="warning", choices=("debug", "info", "warning", "error"),
                   help="log to stderr at this level (default warning; the systemd unit uses info, and journald keeps it)")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run the north-finding procedure (default config: the simulator, virtual time)")
    run.add_argument("--config", help="service config YAML (default: the shipped config/sim.yaml)")
    run.add_argument("--laps", type=whole_number(*map(int, LAPS.bounds)), help="override procedure.laps")
    run.add_argument("--profile", help="override simulation.profile (noise profile name or YAML path)")
    run.add_argument("--out", help="directory for this service's run-* recordings (default: the config's recordings_dir)")
    run.add_argument("--json", action="store_true", help="print the result as one JSON object")
    run.add_argument("--once", action="store_true",
                     help="one alignment only: no further automatic or commanded alignment; the heading is then injected until stopped (or --inject-for)")
    run.add_argument("--inject-for", type=number(min_value=0.0, max_value=MAX_INJECT_FOR_S, unit="s"), metavar="S",
                     help="after the alignment, keep carrying and injecting for S seconds of service time, then stop (saying so); at most 30 days")
    run.set_defaults(func=_cmd_run)

    sim = sub.add_parser("simulate", help="write a simulated recording (format v1; v2 for a carousel or a gyro array) with known truth")
    sim.add_argument("--profile", required=True, help="noise profile name (paper-mpu9250, datasheet-mpu9250, icm42688p, adis16470, tactical-mems, ideal) or YAML path")
    sim.add_argument("--laps", type=whole_number(1, MAX_LAPS), required=True, help=f"laps to record, 1..{MAX_LAPS}")
    sim.add_argument("--heading", type=heading_deg, required=True, help="true heading of the turntable base, deg, in [-360, 360]")
    sim.add_argument("--seed", type=whole_number(0, MAX_SEED), required=True, help=f"random seed, 0..{MAX_SEED}")
    sim.add_argument("--out", required=True, help="recording directory to create (written under a temporary name, renamed when complete)")
    sim.add_argument("--latitude", type=latitude_deg, default=35.26,
                     help=f"site latitude, deg, within +-{MAX_ABS_LATITUDE_DEG:g} (default 35.26, the paper's site; sigma grows as sec(latitude))")
    sim.add_argument("--dwell", type=number(positive=True, unit="s"), help="dwell per position of the paper's schedule, s (default 25)")
    sim.add_argument("--schedule", choices=("paper", "carousel"), default="paper",
                     help="paper: 17 still positions a lap (format v1); carousel: the yaw stage turns while sampling (format v2)")
    sim.add_argument("--rate-rpm", type=number(positive=True, max_value=MAX_RATE_RPM, unit="rpm"),
                     help=f"carousel: yaw rate, rpm, at most {MAX_RATE_RPM:g} (the 28BYJ-48's pull-out; default {DEFAULT_RATE_RPM:g})")
    sim.add_argument("--leg-turns", type=number(positive=True, max_value=100.0, unit="turns"),
                     help=f"carousel: turns per leg (default {DEFAULT_LEG_TURNS:g}); a lap is one leg forward and one back")
    sim.add_argument("--wrap-limit-turns", type=number(positive=True, max_value=100.0, unit="turns"),
                     help=f"carousel: the cable's wrap limit, turns from the mark (default {DEFAULT_WRAP_LIMIT_TURNS:g})")
    sim.add_argument("--slip-ring", action="store_true", help="carousel: no cable limit, every leg turns the same way (two legs a lap)")
    sim.add_argument("--gyro-count", type=whole_number(1, MAX_GYRO_COUNT), default=1,
                     help=f"gyro chips of the profile's part on the rig, 1..{MAX_GYRO_COUNT} (an array: format v2)")
    sim.add_argument("--yaw-backlash-steps", type=number(min_value=0.0, max_value=64.0), default=0.0,
                     help="yaw gear backlash, motor steps (default 0)")
    sim.add_argument("--yaw-speed-ripple", type=number(min_value=0.0, max_value=0.1), default=0.0,
                     help="yaw gear's once-per-turn speed ripple, a fraction (e.g. 0.001; default 0)")
    sim.add_argument("--sample-rate", type=number(positive=True, max_value=MAX_SAMPLE_RATE_HZ, unit="Hz"), default=100.0,
                     help=f"Hz, at most {MAX_SAMPLE_RATE_HZ:g} (default 100)")
    sim.add_argument("--base-tilt", type=number(min_value=-MAX_BASE_TILT_DEG, max_value=MAX_BASE_TILT_DEG, unit="deg"), nargs=2,
                     default=(0.0, 0.0), metavar=("ROLL", "PITCH"), help="base mounting tilt, deg, each within +-90")
    sim.add_argument("--missed-step-probability", type=number(min_value=0.0, max_value=MAX_MISSED_STEP_PROBABILITY), default=0.0,
                     help=f"chance that a stepper step is lost, 0..{MAX_MISSED_STEP_PROBABILITY:g} (default 0)")
    sim.add_argument("--coils-on", action="store_true", help="keep stepper coils energised while dwelling")
    sim.add_argument("--static-s", type=number(positive=True, unit="s"),
                     help="instead of laps: one still position at yaw 0 for this many seconds (Allan records)")
    sim.add_argument("--gzip", action="store_true", help="write samples.csv.gz")
    sim.set_defaults(func=_cmd_simulate)

    rep = sub.add_parser("replay", help="estimate the heading from a recording directory")
    rep.add_argument("directory")
    rep.add_argument("--method", default=Method.KALMAN, choices=METHOD_NAMES, help="kalman (ours, default) or paper")
    rep.add_argument("--accel-calibration", help="accelerometer calibration YAML (default: the shipped Table 1)")
    rep.add_argument("--json", action="store_true", help="print one JSON object")
    _gyro_flags(rep)
    rep.set_defaults(func=_cmd_replay)

    an = sub.add_parser("analyze", help="the paper's bootstrap statistics and the honest distinct-lap evaluation of a recording")
    an.add_argument("directory")
    an.add_argument("--reference-deg", type=heading_deg, help="known true heading of the lap start (real data); default: the simulation truth")
    an.add_argument("--out", help="report directory for summary.json and PNG plots (default: DIR/analysis)")
    an.add_argument("--threshold-deg", type=number(positive=True, max_value=180.0, unit="deg"), default=1.0,
                    help="RMS threshold for 'first k below' (default 1)")
    an.add_argument("--max-laps", type=whole_number(1, MAX_ANALYZE_LAPS), default=40,
                    help=f"largest k of the multi-lap trials, 1..{MAX_ANALYZE_LAPS} (default 40)")
    an.add_argument("--no-plots", action="store_true")
    an.add_argument("--accel-calibration", help="accelerometer calibration YAML (default: the shipped Table 1)")
    an.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    _gyro_flags(an)
    an.set_defaults(func=_cmd_analyze)

    al = sub.add_parser("allan", help="overlapping Allan deviation per axis and the noise figures read from it")
    al.add_argument("source", help="a recording directory, or a samples.csv[.gz] in the recording's column format")
    al.add_argument("--out", help="directory for allan.png (default: beside the source)")
    al.add_argument("--no-plots", action="store_true")
    al.add_argument("--json", action="store_true", help="print the figures per axis as one JSON object")
    al.set_defaults(func=_cmd_allan)
    cal = sub.add_parser("calibrate", help="accelerometer calibration sweep (Algorithm A1), ellipsoid fit (Eq. A1), temperature model refit")
    cal.add_argument("--config", help="service config YAML (default: the shipped config/sim.yaml)")
    cal.add_argument("--out", help="calibration file to write (default: the config's accel_calibration)")
    cal.add_argument("--step", type=whole_number(1, 1_000_000), default=40,
                     help="roll/pitch steps between points, at most a third of a stage turn, 170 on the 512-step stages (4 x 4 points) (default 40: 13 x 13 = 169 points)")
    cal.add_argument("--samples", type=whole_number(1, MAX_CALIBRATION_SAMPLES), default=30,
                     help=f"samples averaged per point, 1..{MAX_CALIBRATION_SAMPLES} (default 30)")
    cal.add_argument("--json", action="store_true", help="print the result as one JSON object")
    cal.set_defaults(func=_cmd_calibrate)

    sa = sub.add_parser("setup-autopilot", help="read the autopilot parameters heading injection needs; --apply sets them")
    sa.add_argument("--config", help="service config YAML (its service.link and service.autopilot)")
    sa.add_argument("--apply", action="store_true", help="set the parameters that are wrong (default: only read)")
    sa.add_argument("--timeout", type=number(positive=True, max_value=3600.0, unit="s"), default=10.0,
                    help="seconds to wait for the autopilot (default 10)")
    sa.set_defaults(func=_cmd_setup_autopilot)

    cc = sub.add_parser("check-config", help="load and validate a config, report every problem naming its key; touches no hardware or link; exit 2 on any")
    cc.add_argument("--config", help="service config YAML (default: the shipped config/sim.yaml)")
    cc.add_argument("--json", action="store_true", help="print one JSON object")
    cc.set_defaults(func=_cmd_check_config)

    hw = sub.add_parser("hw-check", help="probe the gyro, accelerometer and steppers; exit non-zero if any failed")
    hw.add_argument("--config", help="service config YAML with hardware: pi (or emulated)")
    hw.set_defaults(func=_cmd_hw_check)

    bench = sub.add_parser("bench", help="time the sampling loop, the per-dwell pipeline and the estimator update on this computer; peak RSS; margins")
    bench.add_argument("--config", help="service config YAML (default: the shipped config/sim.yaml; config/emulated.yaml for the real drivers)")
    bench.add_argument("--laps", type=whole_number(1, MAX_LAPS), default=8, help="laps of dwell statistics the estimator update runs on (default 8)")
    bench.add_argument("--latitude", type=latitude_deg, help="site latitude, deg, when the config takes it from the autopilot (site.latitude_deg: null)")
    bench.add_argument("--json", action="store_true", help="print the rows as one JSON object")
    bench.set_defaults(func=_cmd_bench)

    home = sub.add_parser("home", help="home the yaw stage with its switch, or --at-mark: confirm it sits at its mark (service stopped)")
    home.add_argument("--config", help="service config YAML (its recordings_dir)")
    home.add_argument("--out", help="the service's recordings directory, as `run --out` (default: the config's recordings_dir)")
    home.add_argument("--at-mark", action="store_true", help="the operator confirms the yaw stage sits at its mark")
    home.add_argument("--measure-turn", action="store_true",
                      help="after homing with the switch, count the steps of one turn: the yaw gear's actual ratio")
    home.set_defaults(func=_cmd_home)
    for command in sub.choices.values():  # every path and profile argument: an empty one is refused, not read as "."
        for action in command._actions:
            if action.dest in PATH_ARGUMENTS and action.type is None:
                action.type = path_text
    return p


def _cmd_bench(args) -> int:
    config = load_config(args.config)
    latitude = config.latitude_deg if config.latitude_deg is not None else args.latitude
    if latitude is None:
        raise NorthFinderError(f"{config.source}: site.latitude_deg is null (from the autopilot); give --latitude DEG")
    accel_model = load_accel_calibration(config.accel_calibration)
    rig = open_configured_rig(config)
    try:
        rows = run_bench(rig, accel_model, config.procedure.schedule, config.pipeline, config.procedure.method, latitude, args.laps)
    finally:
        rig.close()
    print(json_text({"hardware": rig.kind, "rows": rows}) if args.json else format_table(rows))
    return 0


def _cmd_home(args) -> int:
    """Homing with the service stopped (it holds the recordings directory's lock meanwhile; while the
    service runs, MAV_CMD_NORTH_FINDER_HOMED from the ground station does the same). --at-mark: the
    operator confirms the yaw stage sits at its mark. Without it: the yaw stage's home switch, searched
    through the service's own safety gate (the autopilot must be heard, disarmed and still)."""

    config = load_config(args.config)
    if args.out is not None:
        config = replace(config, recordings_dir=Path(args.out))
    if args.at_mark:
        return _home_at_mark(config)

    try:
        bundle = build_service(config, with_ground_station=False)
    except AlreadyRunning as exc:
        raise NorthFinderError(f"{exc}; the service is running: send MAV_CMD_NORTH_FINDER_HOMED (param1 = 2) from the ground station") from None  # the lock's holder is in the message
    try:
        s = bundle.service
        if not s.homing.has_switch:
            raise NorthFinderError("this rig has no home switch configured: turn the yaw stage to its mark by hand, then "
                                   "`north-finder home --at-mark`")
        s.resumer.offered = None
        wait_s = 60.0
        s.serve(until=lambda x: x.gate.may_move(x.clock.monotonic_s()), max_s=wait_s)
        if not s.gate.may_move(s.clock.monotonic_s()):
            raise NorthFinderError(f"the autopilot was not heard disarmed and still within {wait_s:g} s; the turntable moves only then")
        if not s.run_homing(None):
            raise NorthFinderError(f"homing failed: {s.stage.state.reason}")
        print(f"yaw stage homed ({s.stage.state.reason})")
        if args.measure_turn:
            _measure_turn(config, s)
    finally:
        bundle.close()
    return 0


def _measure_turn(config, s) -> None:
    """One turn from the switch's edge and back (the service's safety gate guards every step). The stage
    counts as unknown meanwhile, and is homed again at the end."""

    switch, spec = s.rig.home_switches["yaw"]
    nominal = config.rig.yaw.steps_per_rev if config.hardware != "sim" else config.simulation.yaw_steps_per_rev
    believed = s.turntable.yaw.steps_per_rev
    s.stage_lost("measuring one turn of the yaw stage")
    s.running = True
    try:
        find_home_edge(s.yaw_guard, switch, spec)
        turn = measure_turn_steps(s.yaw_guard, switch, believed)
    finally:
        s.running = False
    if not s.run_homing(None):
        raise NorthFinderError(f"homing after the measurement failed: {s.stage.state.reason}")
    ratio = 64.0 * turn / nominal
    print(f"one turn of the yaw stage: {turn} steps (configured {believed:.1f}): gear ratio {ratio:.3f}:1 "
          f"(+- {64.0 / nominal:.3f}); set pi.steppers.yaw.gear_ratio: {ratio:.3f}")


def _home_at_mark(config) -> int:
    try:
        lock = recordings_lock(config.recordings_dir)
    except AlreadyRunning as exc:
        raise NorthFinderError(f"{exc}; the service is running: send MAV_CMD_NORTH_FINDER_HOMED (param1 = 1) from the ground station") from None  # the lock's holder is in the message
    try:
        try:
            before = read_stage_state(config.recordings_dir, StageState.unknown("never homed"))
        except NorthFinderError as exc:
            before = StageState.unknown(str(exc))
        cut_short = latest_running(config.recordings_dir)
        if cut_short is not None and cut_short[1].moving:
            update_journal(cut_short[0], cut_short[1], state="abandoned", reason="cut short while the turntable moved; the stage was homed by the operator")
        write_stage_state(config.recordings_dir, StageState.known("operator confirmation (north-finder home --at-mark)", "operator"))
    finally:
        lock.release()
    print(f"yaw stage homed (was {'known' if before.yaw_known else 'unknown: ' + before.reason})")
    return 0


def _cmd_calibrate(args) -> int:
    from companion.storage.calibration_history import append_to_history, history_path_for, load_history  # lazy: with the fits below, scipy (~38 MB) for calibrate only
    from companion.northfinding.accel_temperature_fit import accel_temperature_fit  # lazy: scipy.stats, ~60 MB
    from companion.northfinding.ellipsoid_fit import ellipsoid_fit  # lazy: scipy.optimize, ~37 MB

    config = load_config(args.config)
    out = Path(args.out) if args.out else config.accel_calibration
    if out is None:
        raise NorthFinderError(f"{config.source}: accel_calibration is null (the shipped Table 1); pass --out or set accel_calibration to the file to write")
    history_path = history_path_for(out)

    load_history(history_path)
    make_directory(out.parent, "create the calibration directory")
    rig = open_configured_rig(config)
    try:
        stage_steps = int(rig.turntable.roll.steps_per_rev)
        max_step = calibration_max_step(stage_steps)
        if args.step > max_step:
            per_stage = math.ceil(stage_steps / args.step)
            raise NorthFinderError(f"--step {args.step}: gives {per_stage} x {per_stage} = {per_stage * per_stage} sweep points on "
                                   f"{stage_steps}-step roll/pitch stages; the ellipsoid fit (Eq. A1) needs a step of at most a third of a "
                                   f"turn, {CALIBRATION_MIN_POSITIONS} positions per stage: use 1..{max_step}")

        def point(i, n):
            if not args.json and (i % 13 == 0 or i == n):
                print(f"point {i}/{n}", flush=True)
        sweep = calibration_sweep(rig.turntable, rig.imu, args.step, args.samples, on_point=point)
    finally:
        rig.close()
    try:
        fit = ellipsoid_fit(sweep.accel_g)
    except ValueError as exc:
        raise NorthFinderError(f"calibrate: the sweep's {len(sweep.accel_g)} points cannot be fitted: {exc}") from None
    temp_c = float(np.mean(sweep.temp_c))
    history = append_to_history(history_path, fit, temp_c, time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
    tfit = accel_temperature_fit([c.temp_c for c in history], [c.centre_g for c in history], [c.radii_g for c in history])
    n_used = sum(tfit.used)
    source = (f"north-finder calibrate: {n_used} of {len(history)} calibrations ({history_path.name}), "
              f"{tfit.temperature_span_c[0]:.1f}..{tfit.temperature_span_c[1]:.1f} degC"
              + ("" if tfit.slope_measured else "; temperature slopes not measurable yet (need calibrations >= 1 degC apart): set to 0"))
    save_accel_calibration(out, tfit.model, source)
    result = {"calibration_file": str(out), "history_file": str(history_path), "points": fit.n_points, "temp_c": temp_c,
              "centre_g": fit.centre_g, "radii_g": fit.radii_g, "rms_residual": fit.rms_residual,
              "calibrations_used": n_used, "calibrations_total": len(history), "slope_measured": tfit.slope_measured}
    if args.json:
        print(json_text(result))
    else:
        print(f"ellipsoid fit of {fit.n_points} points at {temp_c:.2f} degC: centre {np.round(fit.centre_g, 5).tolist()} g, "
              f"radii {np.round(fit.radii_g, 5).tolist()}, rms residual {fit.rms_residual:.2e}")
        print(f"wrote {out} ({source})")
    return 0


def _cmd_setup_autopilot(args) -> int:
    config = load_config(args.config)
    clock: Clock
    if config.simulation is not None and config.service.link == "sim":
        clock = VirtualClock()
    else:
        clock = MonotonicClock()
    link, autopilot, gcs, pollers = open_link(config, clock, with_ground_station=False)
    vehicle = VehicleState(config.service.stillness, config.service.heartbeat_timeout_s)

    def poll():
        now = clock.monotonic_s()
        for p in pollers:
            p(now)
        for msg in link.receive():
            vehicle.update(msg, now)
            if msg.get_type() == "HEARTBEAT" and vehicle.sysid is not None and link.source_system != vehicle.sysid:
                link.set_source_system(vehicle.sysid)

    try:
        checks = setup_autopilot(link, vehicle, poll, clock, config.service.autopilot, args.apply, args.timeout)
    except TimeoutError as exc:
        raise NorthFinderError(str(exc)) from None  # the timeout's message is the whole cause
    finally:
        link.close()
        if autopilot is not None:
            autopilot.close()
    reboot: list[str] = []
    for c in checks:
        wanted = f"<= {c.wanted.value:g}" if c.wanted.at_most else f"{c.wanted.value:g}"
        now = "missing" if c.current is None else f"{c.current:g}"
        done = f" (set to {c.set_to:g})" if c.set_to is not None else ""
        print(f"{'ok   ' if c.ok else 'WRONG'} {c.name:<16} {now:>8}  wanted {wanted}{done}")
        if c.set_to is not None and c.wanted.needs_reboot:
            reboot.append(c.name)
    if reboot:
        print(f"reboot the autopilot for {', '.join(reboot)} to take effect")
    bad = [c.name for c in checks if not c.ok]
    if bad and not args.apply:
        print("run again with --apply to set them")
    return 0 if not bad else 3


def _cmd_check_config(args) -> int:
    from companion.app.check_config import check_config, format_check
    from companion.app.config import default_config_path

    report = check_config(args.config if args.config else default_config_path())
    if args.json:
        print(json_text({**report.to_dict(), "north_finder_version": package_version()}))
    else:
        print(format_check(report), file=sys.stdout if report.ok else sys.stderr)
    return 0 if report.ok else 2


def _cmd_hw_check(args) -> int:
    config = load_config(args.config)
    settings = config.rig
    if settings is None:
        raise NorthFinderError(f"{config.source}: hw-check checks device drivers; hardware: {config.hardware} has none (use pi or emulated)")
    if config.hardware == "pi":
        lines = hw_check(settings, MonotonicClock(), lambda k: open_gyro_bus(settings.chips[k]), lambda: open_accel_bus(settings),
                         request_stepper_lines)
    else:
        assert config.simulation is not None  # hardware emulated: load_config gives it its simulation
        world = SimWorld(config.simulation, stepper_time=False)
        _, _, requests, buses = emulated_buses(world, settings)
        by_name = {w.name: r for w, r in zip((settings.roll, settings.pitch, settings.yaw), requests)}
        lines = hw_check(settings, world.clock, lambda k: buses.chip_buses[k], lambda: buses.accel, lambda w: by_name[w.name])
    for line in lines:
        print(f"{'ok  ' if line.ok else 'FAIL'} {line.part}: {line.detail}")
    failed = [line.part for line in lines if not line.ok]
    print("all parts answered" if not failed else f"failed: {', '.join(failed)}")
    return 0 if not failed else 3


def _gyro_flags(p) -> None:
    """--gyro-part / --gyro-g-sensitivity: the gyro of a recording whose `sensors` block names neither
    (or a different one to try); gyro_datasheets.supplied_gyro."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--gyro-part", type=_gyro_part, metavar="NAME",
                   help=f"the recording's gyro part, for its data-sheet g-sensitivity ({', '.join(PART_NAMES)}); replaces sensors.gyro")
    g.add_argument("--gyro-g-sensitivity", type=number(min_value=0.0, max_value=MAX_G_SENSITIVITY_DPS_PER_G, unit="deg/s/g"), metavar="X",
                   help="the gyro's g-sensitivity (deg/s/g, the kalman and carousel prior); replaces sensors.gyro_g_sensitivity_dps_per_g")


def _gyro_part(text: str) -> str:
    try:
        return figures_for(text).part
    except KeyError as exc:
        raise argparse.ArgumentTypeError(exc.args[0]) from None


def _with_gyro_flags(rec, args):
    """The recording with the gyro the flags name (its note on stderr unless --json), and the note."""
    sensors, note = supplied_gyro(rec.meta.sensors, args.gyro_part, args.gyro_g_sensitivity)
    if not note:
        return rec, ""
    if not args.json:
        print(f"north-finder: note: {note}", file=sys.stderr)
    return replace(rec, meta=replace(rec.meta, sensors=sensors)), note


def _cmd_replay(args) -> int:
    accel_model = load_accel_calibration(args.accel_calibration)
    pipeline = PaperPipelineParams()
    rec = summarise_recording(args.directory, accel_model, pipeline if args.method == Method.PAPER else None,
                              _reading_progress("replay: reading", args.json))
    for w in rec.warnings:
        print(f"north-finder: warning: {w}", file=sys.stderr)
    rec, gyro_note = _with_gyro_flags(rec, args)
    result = estimate_heading(args.method, rec.stats, rec.meta.latitude_deg, accel_model, pipeline,
                              sensors=rec.meta.sensors, bias_epochs_s=rec.restarts_after_s)
    extra = {"recording": str(rec.directory), "warnings": list(rec.warnings)}
    if gyro_note:
        extra["gyro_prior"] = gyro_note
    _print_result(result, rec.meta.truth_heading_deg, args.json, extra)
    return 0 if result.usable else EXIT_REJECTED


def _simulated_schedule(args) -> tuple[Schedule, str]:
    """The schedule `simulate` records and the flag that set its segment length; flags of another
    schedule are refused, naming them."""
    carousel_flags = [f for f, v in (("--rate-rpm", args.rate_rpm), ("--leg-turns", args.leg_turns),
                                     ("--wrap-limit-turns", args.wrap_limit_turns), ("--slip-ring", args.slip_ring or None)) if v is not None]
    if args.schedule != "carousel" and carousel_flags:
        raise NorthFinderError(f"{', '.join(carousel_flags)} apply to --schedule carousel")
    if args.static_s is not None:
        if args.schedule == "carousel":
            raise NorthFinderError("--static-s records one still position; it does not go with --schedule carousel")
        return Schedule((0.0,), args.static_s, "static"), "--static-s"
    if args.schedule == "carousel":
        if args.dwell is not None:
            raise NorthFinderError("--dwell applies to the paper's schedule; a carousel leg lasts --leg-turns at --rate-rpm")
        if args.slip_ring and args.wrap_limit_turns is not None:
            raise NorthFinderError("--slip-ring has no wrap limit; remove --wrap-limit-turns")
        try:
            return carousel_schedule(args.rate_rpm or DEFAULT_RATE_RPM, args.leg_turns or DEFAULT_LEG_TURNS,
                                     None if args.slip_ring else (args.wrap_limit_turns or DEFAULT_WRAP_LIMIT_TURNS)), "--rate-rpm and --leg-turns"
        except ValueError as exc:
            raise NorthFinderError(f"--schedule carousel: {exc}") from None
    return paper_schedule(args.dwell if args.dwell is not None else 25.0), "--dwell"


def _cmd_simulate(args) -> int:
    load_noise_profile(args.profile)
    scenario = SimScenario(
        latitude_deg=args.latitude, true_heading_deg=args.heading, profile=args.profile, seed=args.seed,
        sample_rate_hz=args.sample_rate, base_tilt_deg=tuple(args.base_tilt), missed_step_probability=args.missed_step_probability,
        gyro_count=args.gyro_count, yaw_backlash_steps=args.yaw_backlash_steps, yaw_speed_ripple_fraction=args.yaw_speed_ripple,
        yaw_wrap_limit_turns=None if args.slip_ring else (args.wrap_limit_turns or DEFAULT_WRAP_LIMIT_TURNS),
    )
    t0 = time.perf_counter()
    schedule, flag = _simulated_schedule(args)
    problem = samples_per_position_problem(schedule.dwell_s, args.sample_rate)
    if problem is not None:
        raise NorthFinderError(f"{flag} with --sample-rate: {problem}")
    bar = ProgressBar("simulate", 1000)
    with staged_directory(args.out, "the recording") as partial:
        run = simulate_recording(scenario, args.laps, partial, schedule, compress=args.gzip,
                                 release_coils_when_dwelling=not args.coils_on, on_position=lambda p: bar.update(int(1000 * p.fraction)))
    wall = time.perf_counter() - t0
    sim_s = run.ended_s - run.started_s
    print(f"wrote {args.out}: {args.laps} laps, {run.positions_written} positions, {sim_s / 3600:.2f} h simulated "
          f"in {wall:.1f} s wall ({sim_s / max(wall, 1e-9):.0f}x real time)")
    return 0


def _cmd_run(args) -> int:
    """The service: align when triggered (ground station or automatic), inject, confirm. With
    `service.link: sim` it ends after the first alignment; with a real link it serves until stopped.
    --once: one alignment, then the carried heading is injected until stopped (or for --inject-for s)."""


    config = load_config(args.config)
    if args.profile and config.simulation is None:
        raise NorthFinderError(f"--profile applies to a simulated rig; {config.source} has hardware: {config.hardware}")
    if args.out:
        config = replace(config, recordings_dir=Path(args.out))
    events: list[str] | None = [] if args.json else None
    bar = None if args.json else ProgressBar("run", 100)

    def show(text: str) -> None:
        if events is not None:
            events.append(text)
            return
        if bar is not None:
            bar.clear()
        print(text, flush=True)

    bundle = build_service(config, args.profile, args.laps, on_event=show, with_web=True)
    service = bundle.service
    if bar is not None:
        service.on_progress = lambda percent, label: bar.update(min(percent, 99), f"run: {label}")

    def stop(signum, frame):
        """First SIGTERM / Ctrl-C: stop at the next safe point (journal `stopped`, resumable); second: now."""
        if service.stop_requested:
            sys.exit(128 + signum)
        service.request_stop(signal.Signals(signum).name)

    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, stop)
    t0 = time.perf_counter()
    once = args.once or args.inject_for is not None or config.service.exit_after_alignment
    limit_s = (config.procedure.time_limit_s or 86400.0) + 3600.0 if once else None
    def stopped() -> int:
        show(f"stopped by {service.stop_requested}")
        return 128 + int(getattr(signal, service.stop_requested, signal.SIGTERM))

    try:
        service.serve(until=(lambda s: s.alignment_done() or (config.service.link == "sim" and s.waits_for_homing)) if once else None,
                      max_s=limit_s)
        if bar is not None:
            bar.clear()
        if service.stop_requested:
            return stopped()
        if not service.outcomes and not service.stage.known:
            why = (f"no alignment: the {service.stage.refusal()} (`{_home_command(args)}` with the service "
                   "stopped, or MAV_CMD_NORTH_FINDER_HOMED from the ground station)")
            if args.json:
                print(json_text({"ok": False, "reason": why, "heading_deg": None, "stage": _stage_json(service), "events": events}))
            raise NorthFinderError(why)
        if not service.outcomes:
            raise NorthFinderError(f"no alignment within {limit_s:g} s of service time: the vehicle was never disarmed and still, and no start command came")
        code = _report_run(args, bundle, events, time.perf_counter() - t0)
        if code == 0 and (args.once or args.inject_for):
            service.single_alignment = True
            until = None if args.inject_for is None else args.inject_for
            show("injecting the carried heading " + ("until stopped (Ctrl-C or SIGTERM)" if until is None else f"for {until:g} s")
                 + "; no further alignment")
            service.serve(max_s=until)
            if service.stop_requested:
                return stopped()
        return code
    finally:
        service.shutdown(service.stop_requested or "done")
        bundle.close()


def _home_command(args) -> str:
    """The `home --at-mark` command for the recordings directory this `run` used (its --out and --config)."""
    flags = "".join(f" {flag} {shlex.quote(str(v))}" for flag, v in (("--out", args.out), ("--config", args.config)) if v)
    return f"north-finder home --at-mark{flags}"


def _stage_json(service) -> dict:
    st = service.stage.state
    return {"yaw_known": st.yaw_known, "reason": st.reason, "homed_by": st.homed_by or None}


def _report_run(args, bundle, events, wall_s: float) -> int:
    service = bundle.service
    outcome = service.outcomes[-1]
    virtual_h = (service.clock.monotonic_s() - service.started_s) / 3600.0
    if not outcome.ok:
        if args.json:
            d = {"ok": False, "reason": outcome.reason, "recording": str(outcome.recording), "stage": _stage_json(service), "events": events}
            if outcome.result is not None:
                d["estimate"] = outcome.result.to_dict()
                d["quality"], d["quality_reasons"] = outcome.result.quality, list(outcome.result.quality_reasons)
            print(json_text(d))
        else:
            print(f"alignment failed: {outcome.reason}")
            if outcome.result is not None:
                print(format_result(outcome.result, outcome.truth_heading_deg))
        return 2
    extra = {"recording": str(outcome.recording), "hardware": bundle.rig.kind, "stop_reason": outcome.reason,
             "vehicle_heading_deg": outcome.heading_deg, "vehicle_sigma_deg": outcome.sigma_deg, "sigma_parts_deg": outcome.sigma_parts_deg,
             "mount_yaw_offset_deg": service.params.mount_yaw_deg, "autopilot_accepted": outcome.accepted,
             "autopilot_detail": outcome.acceptance_detail, "service_time_h": virtual_h, "stage": _stage_json(service)}
    if bundle.rig.world is not None:
        extra["profile"] = bundle.rig.sensors.get("profile")
    if args.json:
        extra["events"] = events
        _print_result(outcome.result, outcome.truth_heading_deg if service.params.mount_yaw_deg == 0 else None, True, extra)
        return 0
    print(f"{virtual_h:.2f} h of service time in {wall_s:.1f} s; recording {outcome.recording}; stopped: {outcome.reason}")
    print(format_result(outcome.result, outcome.truth_heading_deg if service.params.mount_yaw_deg == 0 else None))
    print(f"vehicle heading {outcome.heading_deg:.2f} +- {outcome.sigma_deg:.2f} deg (mount offset {service.params.mount_yaw_deg:g} deg; "
          f"sigma mostly {outcome.sigma_parts_deg['dominant'].replace('_', ' ')})")
    verdict = {True: "accepted", False: "NOT accepted", None: "unknown"}[outcome.accepted]
    print(f"autopilot: {verdict} - {outcome.acceptance_detail}")
    return 0


def _cmd_analyze(args) -> int:
    from companion.app.analysis import (  # lazy: the paper's pipeline and scipy, ~38 MB, for analyze only
        AnalysisSettings,
        analyze,
        analyze_carousel,
        carousel_summary_table,
        is_carousel,
        summary_table,
        write_report,
    )

    plots = _plots_wanted(args.no_plots)
    accel_model = load_accel_calibration(args.accel_calibration)
    pipeline = PaperPipelineParams()
    rec = summarise_recording(args.directory, accel_model, pipeline, _reading_progress("analyze: reading", args.json))
    for w in rec.warnings:
        print(f"north-finder: warning: {w}", file=sys.stderr)
    rec, _ = _with_gyro_flags(rec, args)
    settings = AnalysisSettings(reference_deg=args.reference_deg,
                                threshold_deg=args.threshold_deg, max_laps=args.max_laps)
    carousel = is_carousel(rec)
    summary = analyze_carousel(rec, accel_model, settings) if carousel else analyze(rec, accel_model, settings, pipeline, show_progress=not args.json)
    out = Path(args.out) if args.out else rec.directory / "analysis"
    files = write_report(summary, out, plots=plots and not carousel)
    if args.json:
        print(json_text(summary))
    else:
        print(carousel_summary_table(summary) if carousel else summary_table(summary))
        print("wrote " + ", ".join(str(f) for f in files))
    return EXIT_REJECTED if summary["quality"] == "rejected" else 0  # as replay's: the report is written either way


def _cmd_allan(args) -> int:
    plots = _plots_wanted(args.no_plots)
    report, files = allan_report(args.source, (args.out or "") if plots else None, _reading_progress("allan: reading", args.json))
    for reason in report["quality_reasons"]:
        print(f"north-finder: warning: {reason}", file=sys.stderr)
    if args.json:
        print(json_text(report))
    else:
        print(f"{'axis':<5} {'white noise (N)':>22} {'bias instability (floor)':>28} {'rate random walk (K)':>28}")
        for axis, f in report["axes"].items():
            unit = f["unit"]
            rrw = "--" if f["rate_random_walk"] is None else f"{f['rate_random_walk']:.3e} @ {f['rate_random_walk_tau_s']:g} s"
            print(f"{axis:<5} {f['white_noise']:>11.3e} {unit}*sqrt(s) {f['bias_instability']:>11.3e} {unit} @ {f['bias_instability_tau_s']:g} s {rrw:>26}")
        print(f"quality {report['quality']}" + "".join(f"\n  because {r}" for r in report["quality_reasons"]))
        for fpath in files:
            print(f"wrote {fpath}")
    return EXIT_REJECTED if report["quality"] == "rejected" else 0


def _plots_wanted(no_plots: bool) -> bool:
    """Whether `analyze` / `allan` draw their plots: not with --no-plots, and not without matplotlib (a plain
    install), which gives one note on stderr and the rest of the report as usual (exit status unchanged)."""
    if no_plots:
        return False
    if not matplotlib_installed():
        print(f"north-finder: note: {NO_MATPLOTLIB_NOTE}", file=sys.stderr)
        return False
    return True


def _reading_progress(label: str, quiet: bool):
    """A progress callback (fraction of the file read) drawing on a terminal; None when quiet (--json)."""
    if quiet:
        return None
    bar = ProgressBar(label, 1000)
    return lambda fraction: bar.update(int(round(1000 * fraction)))


def _print_result(result, truth, as_json: bool, extra: dict) -> None:
    if as_json:
        d = result.to_dict()
        d.update(extra)
        if truth is not None:
            d["truth_heading_deg"] = truth
        print(json_text(d))
    else:
        print(format_result(result, truth))


_GLIBC_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD_BYTES = 256 * 1024


def _fixed_mmap_threshold() -> None:
    """Every allocation of 256 KiB or more (read blocks, a dwell's arrays) gets its own mapping, returned
    to the system when freed. glibc otherwise raises its mmap threshold to the largest block freed so far,
    and from then on such blocks come from the heap, which small long-lived objects (the dwell summaries)
    fragment: peak RSS then grew with the length of a recording (96 MB instead of 70 MB for a 77-lap
    replay). Not glibc (no mallopt): nothing to do."""

    name = ctypes.util.find_library("c")
    libc = ctypes.CDLL(name) if name else None
    if libc is not None and hasattr(libc, "mallopt"):
        libc.mallopt(_GLIBC_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES)


def _setup_logging(level: str) -> None:
    """One line per record on stderr, key=value style messages; no timestamp under systemd (journald adds it)."""

    stamp = "" if os.environ.get("JOURNAL_STREAM") or os.environ.get("INVOCATION_ID") else "%(asctime)s "
    logging.basicConfig(level=getattr(logging, level.upper()), format=stamp + "%(levelname)s %(name)s: %(message)s", force=True)

