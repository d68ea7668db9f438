"""The stop rule: after each lap, estimate; stop when the reported sigma is below the target, when the
acquisition has lasted the time limit, or at the lap limit, and say which ended it. Only a usable
estimate (the model check did not reject it: model_check.py) can reach the target; a degraded one does
so with its inflated sigma."""

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Callable, Protocol

from companion.domain.exceptions import MethodInputError
from companion.northfinding.methods import estimate_heading
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.dwell_stats import DwellStats
from companion.northfinding.heading_result import HeadingResult
from companion.northfinding.position_pipeline import PaperPipelineParams
from companion.domain.ports import Clock


@dataclass(frozen=True)
class StopDecision:
    laps_done: int
    stop: bool
    reason: str
    heading_deg: float | None
    sigma_deg: float | None
    elapsed_s: float
    quality: str = "none"
    quality_reasons: tuple[str, ...] = ()


class StatsCollector(Protocol):
    """What the stop rule estimates from: the statistics of the dwells written so far, each summarised once
    as it was written (procedure/acquisition.py SummaryCollector, made with the run's accelerometer model
    and, for the paper's method, its pipeline)."""

    @property
    def dwells(self) -> Sequence[DwellStats]: ...


class StopRule:
    """Called after each lap with the laps done; estimates from `collector.dwells` (DwellStats: a
    SummaryCollector) with `pipeline` for the paper's method.

    `compute(work)` runs the estimate (a pure call) and returns its result; None calls it here. The service
    passes one that keeps its link answered meanwhile (service/responsive.py); the decision and its
    callback stay on the caller's thread."""

    def __init__(self, method: str, latitude_deg: float, accel_model: AccelTemperatureModel, collector: StatsCollector, clock: Clock,
                 max_laps: int, target_sigma_deg: float | None = None, time_limit_s: float | None = None, on_decision=None,
                 sensors: dict | None = None, bias_epochs_s: tuple[float, ...] = (), pipeline: PaperPipelineParams = PaperPipelineParams(),
                 compute: Callable[[Callable[[], HeadingResult]], HeadingResult] | None = None, estimate_each_lap: bool = False):
        """estimate_each_lap: estimate after every lap even without a target sigma (the service's anytime
        injection reads each lap's estimate from the decision)."""
        self.estimate_each_lap = estimate_each_lap
        self.compute = compute if compute is not None else (lambda work: work())
        self.sensors = sensors
        self.pipeline = pipeline
        self.bias_epochs_s = tuple(bias_epochs_s)
        self.method, self.latitude_deg, self.accel_model = method, latitude_deg, accel_model
        self.collector, self.clock = collector, clock
        self.max_laps, self.target_sigma_deg, self.time_limit_s = max_laps, target_sigma_deg, time_limit_s
        self.on_decision = on_decision
        self.started_s = clock.monotonic_s()
        self.last: StopDecision | None = None

    def __call__(self, laps_done: int) -> bool:
        elapsed = self.clock.monotonic_s() - self.started_s
        heading: float | None = None
        sigma: float | None = None
        quality = "none"
        reasons: tuple[str, ...] = ()
        if self.target_sigma_deg is not None or self.estimate_each_lap:
            try:
                dwells = tuple(self.collector.dwells)
                r = self.compute(lambda: estimate_heading(self.method, dwells, self.latitude_deg, self.accel_model, self.pipeline,
                                                          sensors=self.sensors, bias_epochs_s=self.bias_epochs_s))
                quality, reasons = r.quality, r.quality_reasons
                if r.usable:
                    heading, sigma = r.heading_deg, r.sigma_deg
            except MethodInputError as exc:
                reasons = (str(exc),)
        if self.target_sigma_deg is not None and sigma is not None and sigma <= self.target_sigma_deg:
            reason = f"target sigma {self.target_sigma_deg:g} deg reached ({sigma:.2f} deg)"
        elif self.time_limit_s is not None and elapsed >= self.time_limit_s:
            reason = f"time limit {self.time_limit_s:g} s reached"
        elif laps_done >= self.max_laps:
            reason = f"lap limit {self.max_laps} reached"
        else:
            reason = ""
        self.last = StopDecision(laps_done, bool(reason), reason, heading, sigma, elapsed, quality, reasons)
        if self.on_decision is not None:
            self.on_decision(self.last)
        return bool(reason)


PRIOR_TIME_FACTOR = 2.0


@dataclass
class RunProgress:
    """Progress of a run (0-99 %, 100 only when it ends): the fraction of the time the stop rule is
    expected to need, monotone (an estimate that grows makes the figure wait, never go back).

    Expected time: with a sigma after a lap, elapsed * (sigma / target)^2 (sigma falls as 1/sqrt(T));
    before the first lap, the white-noise bound sigma = N / (A sqrt(T_dwell)) (docs/evaluation.md) with
    the gyro's white noise N, times PRIOR_TIME_FACTOR (our estimator's nuisance parameters: its error
    variance is about twice that bound's on the MEMS profiles, docs/benchmarks.md), scaled by the share of
    time spent dwelling so far; never more than the time limit. With no target: elapsed over the time
    limit, else over the lap limit's positions."""

    target_sigma_deg: float | None
    time_limit_s: float | None
    white_noise_deg_rts: float
    horizontal_earth_rate_dps: float
    total_positions: int
    percent: int = 0
    expected_s: float | None = None
    """The time (s of acquisition) the stop rule is now expected to need, as the percent uses it (None with
    no target and no time limit); expected_basis says what it rests on."""
    expected_basis: str = ""

    def update(self, elapsed_s: float, dwell_s_done: float, positions_done: int, sigma_deg: float | None = None) -> int:
        expected, basis = None, ""
        if self.target_sigma_deg is not None:
            if sigma_deg is not None and sigma_deg > 0:
                expected = elapsed_s * (sigma_deg / self.target_sigma_deg) ** 2
                basis = f"sigma {sigma_deg:.2f} deg falling as 1/sqrt(t) to the target {self.target_sigma_deg:g} deg"
            elif self.white_noise_deg_rts > 0:
                bound_dwell_s = (self.white_noise_deg_rts / (self.horizontal_earth_rate_dps * math.radians(self.target_sigma_deg))) ** 2
                share = dwell_s_done / elapsed_s if dwell_s_done > 0 and elapsed_s > 0 else 1.0
                expected = PRIOR_TIME_FACTOR * bound_dwell_s / share
                basis = f"no sigma yet: {PRIOR_TIME_FACTOR:g} x the gyro's white-noise bound for {self.target_sigma_deg:g} deg"
        if self.time_limit_s is not None and (expected is None or self.time_limit_s < expected):
            expected, basis = self.time_limit_s, f"the time limit {self.time_limit_s:g} s"
        self.expected_s, self.expected_basis = expected, basis
        if expected is not None and expected > 0:
            fraction = elapsed_s / expected
        else:
            fraction = positions_done / max(1, self.total_positions)
        self.percent = max(self.percent, min(99, int(100 * fraction)))
        return self.percent
