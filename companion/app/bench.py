"""`north-finder bench`: can this computer keep up with the configured procedure? One table.

Measured on the configured rig (`hardware: pi` the real devices; `emulated` the same drivers on
emulated registers in virtual time): one dwell sampled at the configured rate with the real drivers
(the sampling loop's CPU time per sample, and the jitter of the sample times against 1 / rate), the
per-dwell pipeline that turns those samples into their statistics (ours, and the paper's Figure 2
chain), the estimator update the stop rule runs after each lap (on `laps` laps of that dwell's
statistics at the schedule's headings), and the process's peak RSS. Each margin is the real time
available over the time taken (> 1: keeps up): a sample interval per sample, a dwell per dwell, one
lap's dwelling (a lower bound on the lap) per update.

With the carousel schedule (procedure.schedule: carousel) it also times the sampling loop while the yaw
stage turns (hardware/sampler.py acquire_turning: the sampler issues the steps between its samples):
one leg and the leg back to the mark, so the stage turns (on a Pi, for real: leg_turns each way at
rate_rpm), with the CPU per sample, the steps issued and how many were late by more than a step period.
"""

import resource
import statistics
import time
from dataclasses import replace

import numpy as np

from companion.domain.enums import Method
from companion.procedure.carousel import CarouselSchedule
from companion.northfinding.methods import estimate_heading
from companion.domain.dwell import Dwell
from companion.northfinding.dwell_stats import summarise_dwells

REPEATS = 5


def run_bench(rig, accel_model, schedule, pipeline, method: str, latitude_deg: float, laps: int) -> list[dict]:
    """Rows of the table: {what, measured, unit, budget, margin}."""
    rate = rig.imu.sample_rate_hz
    n = max(2, int(round(schedule.dwell_s * rate)))
    cpu0, wall0 = time.process_time(), time.perf_counter()
    block = rig.imu.acquire(n)
    cpu_per_sample_s = (time.process_time() - cpu0) / n
    wall_s = time.perf_counter() - wall0
    dev = np.diff(block.t_s) - 1.0 / rate
    dwell = Dwell(0, 0, 0.0, block)
    ours_s = _median_time(lambda: summarise_dwells([dwell], accel_model))
    paper_s = _median_time(lambda: summarise_dwells([dwell], accel_model, pipeline))
    one = summarise_dwells([dwell], accel_model, pipeline if method == Method.PAPER else None)[0]
    headings = schedule.yaw_deg
    update_what = f"estimator update after lap {laps} ({method}"
    if isinstance(schedule, CarouselSchedule):  # its legs start at 2 yaws: the static update needs 3 or more headings
        headings = tuple(45.0 * k for k in range(8))
        update_what = f"static-schedule estimator update after lap {laps}, 8 headings (the carousel's own is not timed here; {method}"
    stats = []
    for lap in range(laps):
        for position, yaw in enumerate(headings):
            k = lap * len(headings) + position
            shift = k * (schedule.dwell_s + 5.0)
            stats.append(_placed(one, lap, position, float(yaw), shift))
    update_s = _median_time(lambda: estimate_heading(method, stats, latitude_deg, accel_model, pipeline, sensors=rig.sensors), repeats=1)
    lap_dwell_s = schedule.dwell_s * len(headings)
    turning = _turning_rows(rig, schedule) if isinstance(schedule, CarouselSchedule) else []
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return [
        _row(f"sampling loop, CPU per sample ({rig.kind} rig, {rate:g} Hz, {n} samples in {wall_s:.2f} s wall)",
             cpu_per_sample_s * 1e3, "ms", 1e3 / rate),
        _row("sampling jitter: s.d. of the sample spacing from 1 / rate", float(np.std(dev)) * 1e3, "ms", 1e3 / rate, margin=False),
        _row("sampling jitter: largest deviation of the sample spacing from 1 / rate", float(np.max(np.abs(dev))) * 1e3, "ms", 1e3 / rate,
             margin=False),
        _row(f"per-dwell statistics, ours ({n} samples)", ours_s * 1e3, "ms", schedule.dwell_s * 1e3),
        _row(f"per-dwell statistics with the paper's Figure 2 chain ({n} samples)", paper_s * 1e3, "ms", schedule.dwell_s * 1e3),
        _row(f"{update_what}, {len(stats)} dwells)", update_s * 1e3, "ms", lap_dwell_s * 1e3),
        *turning,
        _row("peak RSS of this process", rss_mb, "MB"),
    ]


def _placed(one, lap: int, position: int, yaw_deg: float, shift_s: float):
    """A dwell's statistics as if taken at (lap, position, yaw) shift_s later (a gyro array's chips alike)."""
    summary = replace(one.summary, lap=lap, position=position, yaw_deg=yaw_deg, t_mid_s=one.summary.t_mid_s + shift_s)
    chips = tuple(_placed(c, lap, position, yaw_deg, shift_s) for c in one.chips)
    return replace(one, lap=lap, position=position, yaw_deg=yaw_deg, t_first_s=one.t_first_s + shift_s,
                   t_last_s=one.t_last_s + shift_s, summary=summary, chips=chips)


def _turning_rows(rig, schedule: CarouselSchedule) -> list[dict]:
    """The sampling loop while the yaw stage turns: a leg out and the leg back (the stage ends at its mark)."""
    if not hasattr(rig.imu, "acquire_turning"):
        return [_row("sampling while the yaw stage turns", None, "", note="cannot (the IMU has no acquire_turning)")]
    yaw = rig.turntable.yaw
    plan = schedule.plan(yaw.steps_per_rev, rig.imu.sample_rate_hz)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    late = issued = 0
    counted = True
    for direction in (1, -1):
        rig.imu.acquire_turning(plan.n_samples, yaw, direction * plan.steps, plan.step_period_s)
        st = getattr(rig.imu, "last_stats", None)
        if st is None:
            counted = False  # the simulator's IMU turns its own stage: no sampler, nothing late
        else:
            late, issued = late + st.late_steps, issued + st.steps
    n = 2 * plan.n_samples
    cpu_per_sample_s = (time.process_time() - cpu0) / n
    wall_s = time.perf_counter() - wall0
    yaw.release()
    rate = rig.imu.sample_rate_hz
    return [
        _row(f"sampling loop while turning, CPU per sample ({schedule.rate_rpm:g} rpm, a step every {plan.step_period_s * 1e3:.2f} ms, "
             f"{n} samples in {wall_s:.2f} s wall)", cpu_per_sample_s * 1e3, "ms", 1e3 / rate),
        _row("yaw steps issued while sampling", float(issued) if counted else None, "steps", note="" if counted else "not counted (simulated IMU)"),
        _row("yaw steps late by more than a step period", float(late) if counted else None, "steps", note="" if counted else "not counted (simulated IMU)"),
    ]


def format_table(rows: list[dict]) -> str:
    """The rows as a Markdown table: figures to 3 significant digits, margins as 'Nx'."""
    lines = ["| what | measured | unit | real-time budget | margin |", "|---|---:|---|---:|---:|"]
    for r in rows:
        measured = r["note"] if r["measured"] is None else f"{r['measured']:.3g}"
        budget = "" if r["budget"] is None else f"{r['budget']:.3g}"
        margin = "" if r["margin"] is None else f"{r['margin']:.0f}x"
        lines.append(f"| {r['what']} | {measured} | {r['unit']} | {budget} | {margin} |")
    return "\n".join(lines)


def _row(what: str, measured: float | None, unit: str, budget: float | None = None, *, margin: bool = True, note: str = "") -> dict:
    """One figure as JSON numbers (`bench --json`): measured and budget in `unit` (null when not measured or
    no budget applies), margin = budget / measured (null when none applies), note: why nothing was measured."""
    factor = budget / measured if margin and budget is not None and measured is not None and measured > 0 else None
    return {"what": what, "measured": measured, "unit": unit, "budget": budget, "margin": factor if margin else None, "note": note}


def _median_time(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)
