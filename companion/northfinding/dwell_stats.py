"""Per-dwell sufficient statistics: everything the estimators and statistics take from one dwell's samples.

A dwell's samples are summarised once, as they are read or recorded, and then dropped, so memory grows
with the number of dwells (about 3 kB each), never with the number of samples. The record holds the
timing (first and last sample, median spacing, count), the plain gyro means (the carry's vertical rate),
the mean temperature, our estimator's robust summary (dwell_summary.py: robust gyro means and scatter,
tilt from Eq. 3), the successive 1-s block-mean differences of gyro x and y (means of the samples the
dwell means keep, dwell_summary.robust_keep) that the white-noise density pools (cramer_rao.py), the
gyro's health counts (sensor_health.py), for a carousel leg (a segment taken while the yaw stage turned)
its chunk statistics (carousel.py), and, when the paper's pipeline is asked for, its per-position
result (Eq. 3-11, position_pipeline.py). The accelerometer model and the pipeline constants it was made
with travel with it, so a summary is never used with another model.
"""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.carousel import CarouselLegStats, summarise_leg
from companion.northfinding.cramer_rao import ALLAN_TAU_S, block_mean_differences
from companion.domain.dwell import Dwell
from companion.northfinding.dwell_summary import RobustDwellMeans, summarise_dwell
from companion.northfinding.gyro_array import chip_inputs
from companion.northfinding.sensor_health import GyroHealth, gyro_health
from companion.northfinding.position_pipeline import (
    PaperPipelineParams,
    PositionMeans,
    position_means_batch,
)


@dataclass(frozen=True, eq=False)
class DwellStats:
    """One dwell's sufficient statistics (module docstring). noise_diffs_dps: (k, 2), gx and gy."""

    lap: int
    position: int
    yaw_deg: float
    n_samples: int
    t_first_s: float
    t_last_s: float
    sample_interval_s: float
    gyro_mean_dps: tuple[float, float, float]
    temp_mean_c: float
    summary: RobustDwellMeans
    noise_diffs_dps: np.ndarray
    paper: PositionMeans | None
    accel_model: AccelTemperatureModel
    pipeline: PaperPipelineParams | None
    health: GyroHealth
    carousel: CarouselLegStats | None = None
    """A carousel leg's chunk statistics (carousel.py), for a segment taken while the yaw stage turned
    (Dwell.yaw_track_deg given); None for a still dwell."""
    chips: tuple["DwellStats", ...] = ()
    """A gyro array's dwell: each chip's own statistics (chip 0's are this record's own figures), for the
    per-chip estimates that gyro_array.py fuses; empty with one gyro."""


def summarise_dwells(dwells: Iterable[Dwell], accel_model: AccelTemperatureModel, pipeline: PaperPipelineParams | None = None) -> list[DwellStats]:
    """DwellStats of each dwell, in order; with `pipeline`, the paper's per-position results too (dwells of
    equal length are filtered together, as position_means_batch does)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _summarised(list(dwells), accel_model, pipeline)


def _summarised(dwells: list[Dwell], accel_model: AccelTemperatureModel, pipeline: PaperPipelineParams | None) -> list[DwellStats]:
    """summarise_dwells without numpy's overflow warnings: a faulty sample (1e308, inf) overflows sums
    here by design; the dwell's GyroHealth reports it and the methods leave the dwell out."""
    if any(d.block.gyro_count > 1 for d in dwells):
        return [_array_stats(d, accel_model, pipeline) if d.block.gyro_count > 1 else _summarised([d], accel_model, pipeline)[0] for d in dwells]
    paper = position_means_batch(dwells, accel_model, pipeline) if pipeline is not None else [None] * len(dwells)
    return [
        DwellStats(
            lap=d.lap, position=d.position, yaw_deg=d.yaw_deg, n_samples=d.n_samples,
            t_first_s=float(d.t_s[0]), t_last_s=float(d.t_s[-1]), sample_interval_s=d.sample_interval_s,
            gyro_mean_dps=d.gyro_mean_dps, temp_mean_c=float(np.mean(d.temp_c)),
            summary=summarise_dwell(d, accel_model),
            noise_diffs_dps=np.column_stack([block_mean_differences(d.gyro_dps[:, k], d.sample_interval_s, ALLAN_TAU_S) for k in (0, 1)]),
            paper=p, accel_model=accel_model, pipeline=pipeline, health=gyro_health(d.t_s, d.gyro_dps, d.block.accel_mps2, d.temp_c),
            carousel=summarise_leg(d, accel_model) if d.moving else None,
        )
        for d, p in zip(dwells, paper)
    ]


def _array_stats(d: Dwell, accel_model: AccelTemperatureModel, pipeline: PaperPipelineParams | None) -> DwellStats:
    """A gyro array's dwell: every chip summarised as a one-gyro dwell of its own samples; the record is
    chip 0's with all of them in `chips`. A carousel leg keeps the whole array's leg statistics in
    `carousel` (carousel.py fits the chips jointly: each its own nuisances, their shared noise measured)."""
    per_chip = chip_inputs([d])
    assert per_chip is not None
    chips = tuple(_summarised([c[0]], accel_model, pipeline)[0] for c in per_chip)
    return replace(chips[0], chips=chips, carousel=summarise_leg(d, accel_model) if d.moving else None)


def require_stats(stats: Sequence[DwellStats], accel_model: AccelTemperatureModel, pipeline: PaperPipelineParams | None = None) -> list[DwellStats]:
    """The estimators' input, checked: DwellStats made with accel_model (and with the paper pipeline's
    per-position results for `pipeline`, when given). The caller summarises its dwells once
    (summarise_dwells, storage/recording/summaries.py, procedure/acquisition.py SummaryCollector); a
    Dwell, a DwellStats made with another model or without the pipeline's results is a ValueError naming it."""
    out = list(stats)
    for s in out:
        if not isinstance(s, DwellStats):
            where = f"lap {s.lap} position {s.position}: " if hasattr(s, "lap") and hasattr(s, "position") else ""
            raise ValueError(f"{where}the estimators take DwellStats, got {type(s).__name__}: summarise the dwells first "
                             "(dwell_stats.summarise_dwells)")
        if s.accel_model != accel_model:
            raise ValueError(f"lap {s.lap} position {s.position}: summarised with another accelerometer model")
        if pipeline is not None and (s.pipeline != pipeline or s.paper is None):
            raise ValueError(f"lap {s.lap} position {s.position}: summarised without the paper pipeline {pipeline}")
    return out
