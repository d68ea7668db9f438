"""`north-finder allan`: Allan figures per gyro and accelerometer axis of a recording or a samples CSV.

The samples are read once, dwell by dwell (recording/summaries.py); the overlapping Allan deviation is
accumulated per tau over the still segments (northfinding/allan_deviation.py).

JSON keys (`--json`): `source`, `segments` (still segments pooled), `sample_rate_hz`, and `axes`, one
entry per axis gx, gy, gz (unit deg/s) and ax, ay, az (unit m/s^2), each with `white_noise`
(unit*sqrt(s), the angle or velocity random walk) and `white_noise_tau_s` (where read),
`bias_instability` (the Allan floor, unit), `bias_instability_ieee` (floor / 0.664),
`bias_instability_tau_s` (where the floor is, the paper's "drift from"), `rate_random_walk`
(unit/sqrt(s) or null: fitted with the floor and white noise taken out), its 1-sigma
`rate_random_walk_sigma` and `rate_random_walk_tau_s` (the longest tau fitted), `unit`, and the curve
`tau_s` / `adev`; `quality`
and `quality_reasons`, the gyro's health judged as `replay` judges it (model_check.py): rejected when the
gyro is stuck (its figures then describe no live sensor; `allan` exits 3 as `replay` does), degraded
when some segments have sensor faults or a gyro frozen part-way (the first named, the figures include
them), else ok.
"""

from pathlib import Path
from typing import Callable

from companion.domain.exceptions import RecordingFormatError
from companion.northfinding.allan_deviation import allan_figures
from companion.northfinding.model_check import dwell_problems, stuck_reason
from companion.storage.output_files import staged_files
from companion.storage.recording.reader import open_recording, open_samples_file
from companion.storage.recording.summaries import ALLAN_AXES, pooled_allan_sums


def allan_report(source, plot_dir: str | None, on_progress: Callable[[float], None] | None = None) -> tuple[dict, list[Path]]:
    """Figures per axis; plot_dir None for no plot, '' for beside the source."""
    src = Path(source)
    reader = open_recording(src).dwells(on_progress) if src.is_dir() else open_samples_file(src, on_progress)
    sums = pooled_allan_sums(reader)
    if not sums.segments:
        raise RecordingFormatError(f"{src}: no still samples (segments taken while the yaw stage turns are left out)")
    try:
        rate = sums.rate_hz
    except ValueError as exc:
        raise RecordingFormatError(f"{src}: {exc}") from None  # the message carries the cause
    axes, curves, figs = {}, {}, {}
    for name, (_, _, unit) in ALLAN_AXES.items():
        try:
            curve = sums.axes[name].curve(rate)
        except ValueError as exc:
            faulty = [(h, q) for h, q in zip(sums.health, dwell_problems(sums.health)) if q]
            where = f" (axis {name}; lap {faulty[0][0].lap} position {faulty[0][0].position}: {'; '.join(faulty[0][1])})" if faulty else f" (axis {name})"
            raise RecordingFormatError(f"{src}: {exc}{where}") from None  # the message carries the cause
        f = allan_figures(curve)
        curves[name], figs[name] = (curve.tau_s, curve.adev), f
        axes[name] = {**f.__dict__, "unit": unit, "tau_s": curve.tau_s.tolist(), "adev": curve.adev.tolist()}
    quality, reasons = _gyro_verdict(sums.health)
    report = {"source": str(src), "segments": sums.segments, "sample_rate_hz": rate, "quality": quality, "quality_reasons": reasons, "axes": axes}
    if plot_dir is None:
        return report, []
    from companion.app.plots import plot_allan  # lazy: plots (matplotlib) only when asked for

    with staged_files(Path(plot_dir) if plot_dir else (src if src.is_dir() else src.parent), "the Allan plots") as stage:
        plot_allan({k: curves[k] for k in ("gx", "gy")}, figs, stage.path("allan_gyro.png"))
        plot_allan({k: curves[k] for k in ("ax", "ay")}, figs, stage.path("allan_accel.png"))
    return report, list(stage.staged.values())


def _gyro_verdict(health) -> tuple[str, list[str]]:
    """(quality, reasons) of the gyro over the still segments: stuck_reason rejects, dwell_problems degrades."""
    stuck = stuck_reason(health)
    if stuck:
        return "rejected", [stuck + ": the Allan figures describe no live sensor"]
    faulty = [(h, p) for h, p in zip(health, dwell_problems(health)) if p]
    if faulty:
        h, p = faulty[0]
        return "degraded", [f"{len(faulty)} of {len(health)} segment(s) have sensor faults and are included; first: "
                            f"lap {h.lap} position {h.position}: {'; '.join(p)}"]
    return "ok", []
