"""A recording read once, dwell by dwell, into per-dwell sufficient statistics (and, optionally, pooled
Allan sums): what `replay`, `analyze`, `allan` and the service's final estimate consume. Memory holds
one batch of dwells' samples at a time, never the recording."""

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.allan_deviation import AllanSums
from companion.northfinding.dwell_stats import DwellStats, summarise_dwells
from companion.northfinding.position_pipeline import PaperPipelineParams
from companion.northfinding.sensor_health import GyroHealth, gyro_health
from companion.storage.recording.reader import DwellReader, open_recording
from companion.storage.recording.schema import RecordingMeta

BATCH_DWELLS = 48
"""Dwells summarised together: the paper's filters run vectorised over equal-length dwells, one Python
step per sample for the whole batch, so a larger batch is faster and holds about 0.75 MB more per
25-s dwell. 48 keeps `analyze` of a 77-lap recording under 150 MB at about the speed of filtering the
whole recording at once (docs/benchmarks.md)."""
_BATCH_KEEP = 8
"""Dwells held back after each batch, so the last batch is never smaller than this: the paper's filters
take the vectorised path from 8 dwells (position_pipeline._BATCH_FROM), as when the whole recording was
filtered at once, and give the same numbers to the last bit."""

ALLAN_AXES = {"gx": ("gyro_dps", 0, "deg/s"), "gy": ("gyro_dps", 1, "deg/s"), "gz": ("gyro_dps", 2, "deg/s"),
              "ax": ("accel_mps2", 0, "m/s^2"), "ay": ("accel_mps2", 1, "m/s^2"), "az": ("accel_mps2", 2, "m/s^2")}


@dataclass(frozen=True, eq=False)
class RecordingSummary:
    """A recording's metadata, its dwells' statistics in recorded order and the reader's warnings."""

    directory: Path
    meta: RecordingMeta
    stats: tuple[DwellStats, ...]
    warnings: tuple[str, ...]
    restarts_after_s: tuple[float, ...]
    n_samples: int


def summarise_recording(directory, accel_model: AccelTemperatureModel, pipeline: PaperPipelineParams | None = None,
                        on_progress: Callable[[float], None] | None = None) -> RecordingSummary:
    """Read a recording once into DwellStats (with the paper's per-position results when `pipeline`).
    Without the pipeline every dwell is summarised on its own as it is read (one dwell's samples in
    memory); the paper's filters take BATCH_DWELLS at a time."""
    src = open_recording(directory)
    reader = src.dwells(on_progress)
    stats: list[DwellStats] = []
    batch = []
    for d in reader:
        if pipeline is None:
            stats.extend(summarise_dwells([d], accel_model))
            continue
        batch.append(d)
        if len(batch) >= BATCH_DWELLS + _BATCH_KEEP:
            stats.extend(summarise_dwells(batch[:BATCH_DWELLS], accel_model, pipeline))
            batch = batch[BATCH_DWELLS:]
    stats.extend(summarise_dwells(batch, accel_model, pipeline))
    return RecordingSummary(src.directory, src.meta, tuple(stats), tuple(reader.warnings), src.restarts_after_s, reader.n_samples)


@dataclass(frozen=True)
class SegmentHealth:
    """One still segment's gyro health (sensor_health.py) with what model_check.stuck_reason and
    dwell_problems read beside it, so `allan` judges the gyro as `replay` does."""

    lap: int
    position: int
    health: GyroHealth
    gyro_mean_dps: tuple[float, float, float]


@dataclass(frozen=True)
class PooledAllanSums:
    """Allan sums per axis (ALLAN_AXES) over the still segments, each segment's median spacing and health."""

    axes: dict
    sample_intervals_s: tuple[float, ...]
    health: tuple[SegmentHealth, ...] = ()

    @property
    def segments(self) -> int:
        return len(self.sample_intervals_s)

    @property
    def rate_hz(self) -> float:
        """1 / the median of the segments' median spacings (of those with two samples or more)."""
        dt = [t for t in self.sample_intervals_s if np.isfinite(t)]
        if not dt:
            raise ValueError("no segment has two samples")
        return 1.0 / float(np.median(dt))


def pooled_allan_sums(reader: DwellReader) -> PooledAllanSums:
    """Every axis' Allan sums, dwell by dwell, from one pass of the reader: still dwells only (a segment
    taken while the yaw stage turned, format v2, holds the table's rate and is left out)."""
    sums = {name: AllanSums() for name in ALLAN_AXES}
    intervals = []
    health = []
    for d in reader:
        if d.moving:
            continue
        dt = d.sample_interval_s
        intervals.append(dt)
        with np.errstate(over="ignore", invalid="ignore"):  # a 1e308 cell: its health says so, the Allan sums refuse it
            health.append(SegmentHealth(d.lap, d.position, gyro_health(d.t_s, d.gyro_dps, d.accel_mps2, d.temp_c), d.gyro_mean_dps))
        rate_m = max(1, round(1.0 / dt)) if np.isfinite(dt) else 1
        for name, (field, col, _) in ALLAN_AXES.items():
            sums[name] = sums[name].plus(getattr(d, field)[:, col], rate_m)
    return PooledAllanSums(sums, tuple(intervals), tuple(health))
