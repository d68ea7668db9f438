"""What the service is doing now, as one frozen value, and the events a run reports to change it.

`ServiceStatus` has one writer: the loop (service.py `NorthFinderService._apply`) replaces it whole when a
run, a resume, a homing or the safety gate reports an event. Everything that shows the service's state (the
1 Hz MAVLink status, status_reporter.py; the status page's snapshot, status_snapshot.py; the CLI's progress
bar; the parameter server's "a run is in progress") reads it and never writes it.

The events are facts a run reports, not orders: `StateChanged`, `ProgressChanged`, `LapDecided`,
`DwellMeasured`, `Leveled`, `HeadingReady`, `RunFailed`, `StageLost`. The loop applies each at once, on the
same thread (the run calls `RunContext.report`), so every STATUSTEXT and COMMAND_ACK goes out in the
order it did when the runs wrote the service's fields themselves.
"""

from dataclasses import dataclass

from companion.service.states import ServiceState


@dataclass(frozen=True)
class ServiceStatus:
    """The service now. progress: percent of the run's expected time (0 between runs until the next one
    starts, 100 after a heading); laps_done: laps the stop rule has decided on; quality: the model check's
    verdict on the run's latest estimate ("none" before one); tilt_deg: (roll, pitch) after leveling;
    temp_c: the last dwell's mean temperature; run_id: the run's recording directory name (None outside a
    run); running: a run or a homing search is under way; heading_kind: what the injector holds, "final" (a
    run's end), "provisional" (a run's estimate after a lap while it refines, service.inject_below_sigma_deg)
    or "none"."""

    state: ServiceState = ServiceState.IDLE
    running: bool = False
    progress: int = 0
    laps_done: int = 0
    quality: str = "none"
    tilt_deg: tuple[float, float] | None = None
    temp_c: float | None = None
    run_id: str | None = None
    heading_kind: str = "none"


@dataclass(frozen=True)
class StateChanged:
    """The run (or the safety gate, or a homing) moved the service to `state`; `why` goes in its STATUSTEXT."""

    state: ServiceState
    why: str = ""


@dataclass(frozen=True)
class ProgressChanged:
    percent: int


@dataclass(frozen=True)
class LapDecided:
    """The stop rule decided on a lap (procedure/stop_rule.py): laps so far and the estimate's verdict."""

    laps_done: int
    quality: str


@dataclass(frozen=True)
class DwellMeasured:
    """A dwell was recorded: its mean temperature (deg C)."""

    temp_c: float | None


@dataclass(frozen=True)
class Leveled:
    """The run's leveling: the tilt (roll, pitch) in degrees it left."""

    tilt_deg: tuple[float, float]


@dataclass(frozen=True)
class EstimateJudged:
    """The run's final estimate has a verdict (before the service decides whether it injects it)."""

    quality: str


@dataclass(frozen=True)
class HeadingReady:
    """The run ends with a vehicle heading (deg, the mount offset taken off) handed to the injector: the
    loop moves to injecting (or idle with NF_INJECT = 0), acks the start ACCEPTED and says the heading."""

    heading_deg: float
    sigma_deg: float
    quality: str
    reasons: tuple[str, ...]


@dataclass(frozen=True)
class ProvisionalHeading:
    """Anytime injection (service.inject_below_sigma_deg): after lap `laps_done` the run's `ok` estimate, a
    vehicle heading (deg) with its sigma, went to the injector as provisional; the run goes on refining.
    The loop says so (STATUSTEXT "NF: provisional heading ...")."""

    heading_deg: float
    sigma_deg: float
    laps_done: int


@dataclass(frozen=True)
class RunFailed:
    """The run ends without a heading: the loop moves to failed (stage_unknown when the stage is lost),
    acks the start with `result` (a MAV_RESULT), says `reason`, sends the status and ends the run's tlog."""

    reason: str
    result: int


@dataclass(frozen=True)
class StageLost:
    """The yaw stage's position is no longer known (a slip, a move cut short, a failed homing)."""

    why: str


RunEvent = (StateChanged | ProgressChanged | LapDecided | DwellMeasured | Leveled | EstimateJudged | HeadingReady | ProvisionalHeading | RunFailed
            | StageLost)
