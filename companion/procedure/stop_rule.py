"""The stop rule: after each lap, estimate; stop when the reported sigma is below the target, when the
acquisition has lasted the time limit, or at the lap limit, and say which ended it."""

from dataclasses import dataclass

from companion.exceptions import MethodInputError
from companion.methods import estimate_heading
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.procedure.ports import Clock


@dataclass(frozen=True)
class StopDecision:
    laps_done: int
    stop: bool
    reason: str
    heading_deg: float | None
    sigma_deg: float | None
    elapsed_s: float


class StopRule:
    def __init__(self, method: str, latitude_deg: float, accel_model: AccelTemperatureModel, collector, clock: Clock,
                 max_laps: int, target_sigma_deg: float | None = None, time_limit_s: float | None = None, on_decision=None,
                 sensors: dict | None = None, bias_epochs_s: tuple[float, ...] = ()):
        self.sensors = sensors
        self.bias_epochs_s = tuple(bias_epochs_s)
        self.method, self.latitude_deg, self.accel_model = method, latitude_deg, accel_model
        self.collector, self.clock = collector, clock
        self.max_laps, self.target_sigma_deg, self.time_limit_s = max_laps, target_sigma_deg, time_limit_s
        self.on_decision = on_decision
        self.started_s = clock.monotonic_s()
        self.last: StopDecision | None = None

    def __call__(self, laps_done: int) -> bool:
        elapsed = self.clock.monotonic_s() - self.started_s
        heading = sigma = None
        if self.target_sigma_deg is not None:
            try:
                r = estimate_heading(self.method, self.collector.dwells, self.latitude_deg, self.accel_model, sensors=self.sensors,
                                     bias_epochs_s=self.bias_epochs_s)
                heading, sigma = r.heading_deg, r.sigma_deg
            except MethodInputError:
                pass
        if self.target_sigma_deg is not None and sigma is not None and sigma <= self.target_sigma_deg:
            reason = f"target sigma {self.target_sigma_deg:g} deg reached ({sigma:.2f} deg)"
        elif self.time_limit_s is not None and elapsed >= self.time_limit_s:
            reason = f"time limit {self.time_limit_s:g} s reached"
        elif laps_done >= self.max_laps:
            reason = f"lap limit {self.max_laps} reached"
        else:
            reason = ""
        self.last = StopDecision(laps_done, bool(reason), reason, heading, sigma, elapsed)
        if self.on_decision is not None:
            self.on_decision(self.last)
        return bool(reason)
