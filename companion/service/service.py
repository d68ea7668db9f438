"""The north-finder companion service: one cooperative loop over the MAVLink link, the safety rules and the
alignment run.

Identity: an onboard component (compid 191 by default) of the autopilot's system, learned from the
autopilot's HEARTBEAT (never 255, the ground station's). Nothing is sent before the autopilot has been
heard; then HEARTBEAT and status at 1 Hz (status_reporter.py) and a STATUSTEXT on every state change.

The parts, one job each: commands from the network (command_handler.py), when the turntable may move
and a run must stop (safety_gate.py), the yaw stage's position (stage_state.py) and its homing
(stage_homing.py), one object per alignment run (alignment_run.py), resuming a run cut short
(resume.py), the heading carried and injected between runs (injector.py), our parameters
(param_server.py). The states and their transitions are one table (states.py).

Boundaries (docs/architecture.md "The service's boundaries"): this loop is the one writer of the service's
state, one frozen ServiceStatus (service_status.py) that it replaces in `_apply` when a run, a resume, a
homing or the safety gate reports an event. Runs get a RunContext (run_context.py), the status code a
read-only StatusView (status_view.py), the command handler a `Busy` value: no other object receives the
service. Commands come back as decisions that `_apply_decision` carries out, for MAVLink and the web page
alike. The procedure re-enters the loop only through its checkpoint (`_LoopCheckpoint`, ports.Checkpoint).

Triggers: MAV_CMD_NORTH_FINDER_START from an allowed ground station, or automatic alignment when enabled,
the vehicle has been disarmed and still for `stationary_s` and no fresh heading exists. The service polls
the link between dwell chunks and stepper chunks (guards.py), so it stays responsive in real time and in
virtual time alike. Between runs, while a heading exists, it reads the turntable's gyro instead of
sleeping and carries the heading with it.
"""

import logging
import math
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

from pymavlink.dialects.v20.common import MAV_SEVERITY_ERROR, MAV_SEVERITY_INFO, MAV_SEVERITY_NOTICE, MAV_SEVERITY_WARNING

from companion.domain.exceptions import NorthFinderError
from companion.northfinding.earth_rate import latitude_problem
from companion.storage.recording.journal import JournalEntry
from companion.mavlink import commands as cmd
from companion.mavlink import injection
from companion.service.alignment_run import AlignmentOutcome, AlignmentRun
from companion.service.autopilot_watch import AutopilotWatch
from companion.service.autopilots import autopilot_for
from companion.service.command_handler import (Busy, CancelAccepted, CommandHandler, Decision, HomingAccepted, OperatorHomed, Refused,
                                               Requester, StartAccepted)
from companion.service.guards import ChunkedImu, PollingClock
from companion.service.injector import Injector
from companion.service.nmea_out import HeadingState, NmeaHeadingOutput
from companion.service.param_server import ParamServer
from companion.service.params import ServiceParams
from companion.service.resume import Resumer
from companion.service.run_context import RunContext
from companion.service.safety_gate import SafetyGate
from companion.service.service_status import (DwellMeasured, EstimateJudged, HeadingReady, LapDecided, Leveled, ProgressChanged,
                                              ProvisionalHeading, RunEvent, RunFailed, ServiceStatus, StageLost, StateChanged)
from companion.service.service_turntable import ServiceTurntable
from companion.service.settings import ServiceSettings
from companion.service.stage_homing import StageHoming
from companion.service.stage_state import StageKeeper
from companion.service.states import ServiceState, check_transition
from companion.service.status_reporter import StatusReporter
from companion.service.vehicle_state import VehicleState

STATUSTEXT_MAX_CHUNKS = 4
log = logging.getLogger(__name__)

__all__ = ["AlignmentOutcome", "NorthFinderService"]


class _LoopCheckpoint:
    """The loop's checkpoint (ports.Checkpoint): the one way back into the loop from inside a run."""

    def __init__(self, poll: Callable[[], None]):
        self._poll = poll

    def checkpoint(self) -> None:
        self._poll()


class _LoopView:
    """The read-only view of the loop that the status code gets (status_view.StatusView)."""

    def __init__(self, loop: "NorthFinderService"):
        self._loop = loop

    @property
    def status(self) -> ServiceStatus:
        return self._loop.status

    @property
    def current_run(self) -> AlignmentRun | None:
        return self._loop.current_run

    @property
    def outcomes(self) -> Sequence[AlignmentOutcome]:
        return self._loop.outcomes

    @property
    def start_pending(self) -> bool:
        return self._loop.pending_start is not None

    @property
    def busy(self) -> bool:
        loop = self._loop
        return loop.running or loop.pending_start is not None or loop.pending_homing is not None

    @property
    def vehicle(self) -> VehicleState:
        return self._loop.vehicle

    @property
    def injector(self) -> Injector:
        return self._loop.injector

    @property
    def stage(self) -> StageKeeper:
        return self._loop.stage

    @property
    def has_switch(self) -> bool:
        return self._loop.homing.has_switch

    @property
    def params(self) -> ServiceParams:
        return self._loop.params

    @property
    def recordings_dir(self) -> Path:
        return self._loop.recordings_dir

    @property
    def started_s(self) -> float:
        return self._loop.started_s

    def latitude(self) -> float | None:
        return self._loop.latitude()

    def latitude_refusal(self) -> str:
        return self._loop.latitude_refusal()

    def start_refusal(self) -> str:
        return self._loop.commands.start_refusal()


class NorthFinderService:
    def __init__(self, config, settings: ServiceSettings, params: ServiceParams, link, clock, rig, accel_model,
                 recordings_dir: Path, pollers: tuple[Callable[[float], None], ...] = (), on_event: Callable[[str], None] | None = None,
                 observers: tuple[Callable[[object], None], ...] = ()):
        """observers: called with every message received (the simulated rig's SITL truth)."""
        self.config, self.settings = config, settings
        self.link, self.clock, self.rig, self.accel_model = link, clock, rig, accel_model
        self.recordings_dir = Path(recordings_dir)
        self.pollers, self.observers, self.on_event = pollers, observers, on_event
        self.on_progress: Callable[[int, str], None] | None = None
        """Called with the run's progress (percent) and a label about once a second of service time."""
        self.mav = link.mav
        self.vehicle = VehicleState(settings.stillness, settings.heartbeat_timeout_s)
        self.started_s = clock.monotonic_s()
        self._status = ServiceStatus()
        self._statustext_id = 0
        self.pending_start: cmd.StartRequest | None = None
        self.pending_homing: Requester | None = None
        self.requester: Requester | None = None
        self.single_alignment = False
        self.outcomes: list[AlignmentOutcome] = []
        self.current_run: AlignmentRun | None = None
        self._last_end_s = 0.0
        self.autopilot_strategy = autopilot_for(settings.autopilot)
        if self.autopilot_strategy.send_spacing_s > 0.0 and settings.link != "sim" and hasattr(link, "set_pacing"):
            # wall-time pacing for a real autopilot's router (autopilots.py); a simulated link runs in virtual
            # time, where it would hold messages back by many simulated seconds
            link.set_pacing(self.autopilot_strategy.send_spacing_s)
        self.param_server = ParamServer(params, settings.params_file, link, self.statustext, lambda: self._status.running,
                                        clock.monotonic_s, bytewise=self.autopilot_strategy.params_bytewise)
        self.injector = Injector(settings, link, self.vehicle, self.statustext, self._confirmed, self.autopilot_strategy)
        self.stage = StageKeeper(recordings_dir, rig.kind, self.statustext)
        self.checkpoint = _LoopCheckpoint(self.poll)
        self.stages = ServiceTurntable(rig.turntable, PollingClock(clock, self.checkpoint, settings.poll_interval_s), self._permit_motion, self.stage)
        self.turntable, self.guards, self.yaw_guard = self.stages.turntable, self.stages.guards, self.stages.yaw_guard
        if not self.stage.known:
            self._status = replace(self._status, state=ServiceState.STAGE_UNKNOWN)
        self.gate = SafetyGate(self.vehicle, clock, settings, lambda: self.params, self.checkpoint, lambda: self._status.state, self._apply,
                               self.event)
        self.imu = ChunkedImu(rig.imu, settings.poll_interval_s, self.checkpoint, self.gate.disturbed_since, clock)
        self.run_context = RunContext(
            config=config, settings=settings, params=lambda: self.params, clock=clock, rig=rig, accel_model=accel_model,
            recordings_dir=self.recordings_dir, vehicle=self.vehicle, stage=self.stage, stages=self.stages, imu=self.imu, gate=self.gate,
            injector=self.injector, checkpoint=self.checkpoint, status=lambda: self._status, latitude=self.latitude, report=self._apply,
            say=self.statustext, note=self.event, ack=self._ack, start_tlog=link.start_tlog)
        self.homing = StageHoming(self.run_context)
        self.commands = CommandHandler(settings, self.vehicle, clock, self.latitude_refusal, lambda: self.homing.has_switch, self.stage)
        self.resumer = Resumer(self.run_context)
        self.reporter = StatusReporter(lambda: self._status, link, self.vehicle, self.injector, self.started_s, self._progress_tick)
        self.autopilot = AutopilotWatch(settings, self.autopilot_strategy, link, self.vehicle, self.injector, self.statustext, self.event)
        self.view = _LoopView(self)
        if self.autopilot_strategy.firmware_caveat is not None:
            self.event(self.autopilot_strategy.firmware_caveat)
        self.nmea = None if settings.nmea is None else NmeaHeadingOutput(
            settings.nmea, self.heading_state, lambda text: self.statustext(MAV_SEVERITY_WARNING, f"NF: {text}"))

    @property
    def autopilot_param_problems(self) -> dict[str, float]:
        return self.autopilot.param_problems

    # ---- the service's state: one value, written here only ---------------------------------------
    @property
    def status(self) -> ServiceStatus:
        """The service now (service_status.py); replaced whole by `_apply`, read by everything else. Its
        heading_kind is the injector's, now (a dropped heading is "none" at once)."""
        if self._status.heading_kind != self.injector.kind:
            self._status = replace(self._status, heading_kind=self.injector.kind)
        return self._status

    @property
    def state(self) -> ServiceState:
        return self._status.state

    @property
    def progress(self) -> int:
        return self._status.progress

    @property
    def laps_done(self) -> int:
        return self._status.laps_done

    @property
    def quality(self) -> str:
        return self._status.quality

    @property
    def tilt_deg(self) -> tuple[float, float] | None:
        return self._status.tilt_deg

    @property
    def temp_c(self) -> float | None:
        return self._status.temp_c

    @property
    def running(self) -> bool:
        return self._status.running

    @running.setter
    def running(self, value: bool) -> None:
        """The app marks the service busy for a move of its own (cli.py `home --measure-turn`); the loop
        replaces its status for it."""
        self._status = replace(self._status, running=bool(value))

    def _apply(self, e: RunEvent) -> None:
        """Apply one event a run, a resume, a homing or the safety gate reported (service_status.py): the one
        place the service's status changes during a run, and where what the event means is said."""
        if isinstance(e, StateChanged):
            self.set_state(e.state, e.why)
        elif isinstance(e, ProgressChanged):
            self._status = replace(self._status, progress=e.percent)
        elif isinstance(e, LapDecided):
            self._status = replace(self._status, laps_done=e.laps_done, quality=e.quality)
        elif isinstance(e, DwellMeasured):
            self._status = replace(self._status, temp_c=e.temp_c)
        elif isinstance(e, Leveled):
            self._status = replace(self._status, tilt_deg=e.tilt_deg)
        elif isinstance(e, EstimateJudged):
            self._status = replace(self._status, quality=e.quality)
        elif isinstance(e, StageLost):
            self.stage_lost(e.why)
        elif isinstance(e, HeadingReady):
            self.set_state(ServiceState.INJECTING if self.params.inject else ServiceState.IDLE)
            self._status = replace(self._status, progress=100)
            self._ack(cmd.MAV_RESULT_ACCEPTED, 100, int(round(e.heading_deg * 100)))
            final = ", final" if self.settings.inject_below_sigma_deg is not None else ""  # anytime: say which it is
            self.statustext(MAV_SEVERITY_NOTICE, f"NF: heading {e.heading_deg:.2f} +- {e.sigma_deg:.2f} deg ({e.quality}){final}")
            if e.quality == "degraded":
                self.statustext(MAV_SEVERITY_WARNING, f"NF: degraded: {e.reasons[0]}")
        elif isinstance(e, ProvisionalHeading):
            self.statustext(MAV_SEVERITY_NOTICE, f"NF: provisional heading {e.heading_deg:.2f} +- {e.sigma_deg:.2f} deg after lap {e.laps_done} "
                                                 f"(ok; refining)")
        elif isinstance(e, RunFailed):
            self.set_state(ServiceState.FAILED if self.stage.known else ServiceState.STAGE_UNKNOWN)
            self._ack(e.result, self._status.progress)
            self.statustext(MAV_SEVERITY_NOTICE if e.result == cmd.MAV_RESULT_CANCELLED else MAV_SEVERITY_ERROR, f"NF: {e.reason}")
            self.reporter.send_status(self.clock.monotonic_s())
            self.link.stop_tlog()
            self.event(f"alignment failed: {e.reason}")
        else:
            raise TypeError(f"not a run event: {e!r}")

    # ---- events and messages -------------------------------------------------------------------
    def event(self, text: str) -> None:
        log.info("event %s", text)
        if self.on_event is not None:
            self.on_event(text)

    def statustext(self, severity: int, text: str) -> None:
        """One STATUSTEXT, on one line (newlines and runs of white space become one space). A text longer
        than its 50 bytes goes as up to STATUSTEXT_MAX_CHUNKS chunks with one
        nonzero id and chunk_seq 0, 1, ..., the last shorter than 50 bytes (its NUL ends the text; an empty
        chunk follows a text of whole chunks): MAVLink 2's long-statustext convention (common.xml), so a
        ground station that reassembles shows the whole reason and one that does not shows its start. The
        run's tlog is flushed with it: what a STATUSTEXT announces is on disk when it is read."""
        text = " ".join(text.split())
        self.event(text)
        if self.vehicle.sysid is None:
            return
        data = text.encode("utf-8")[: 50 * STATUSTEXT_MAX_CHUNKS - 1].decode("utf-8", "ignore").encode("utf-8")
        if len(data) <= 50:
            self.link.send(self.mav.statustext_encode(severity, data))
        else:
            self._statustext_id = self._statustext_id % 0xFFFF + 1
            chunks = [data[i: i + 50] for i in range(0, len(data), 50)] + ([b""] if len(data) % 50 == 0 else [])
            for seq, chunk in enumerate(chunks):
                self.link.send(self.mav.statustext_encode(severity, chunk, self._statustext_id, seq))
        self.link.flush_tlog()

    def set_state(self, state: ServiceState, why: str = "") -> None:
        """Every state change is one structured log line (journalctl -u north-finder | grep state_change)
        and one STATUSTEXT, so a ground station behind any router sees it."""
        st = self._status
        if state != st.state:
            check_transition(st.state, state)
            state = ServiceState(state)
            run = self.current_run.out.name if self.current_run is not None and self.current_run.out is not None else None
            log.info("state_change from=%s to=%s laps_done=%d progress=%d run=%s", st.state, state, st.laps_done, st.progress, run or "-")
            self._status = replace(st, state=state, run_id=run)
            severity = MAV_SEVERITY_WARNING if state.warns else MAV_SEVERITY_INFO
            self.statustext(severity, f"NF: {state}" + (f": {why}" if why else ""))

    @property
    def carried(self):
        return self.injector.carried

    def alignment_done(self, count: int = 1) -> bool:
        """`count` alignments have ended and the last one's acceptance check is over."""
        return len(self.outcomes) >= count and self.injector.confirm is None

    def _confirmed(self, accepted: bool, detail: str) -> None:
        """The acceptance check of the injected heading ended: a final heading's belongs to the run that made
        it (the last outcome); a provisional one's to a run still going, which has no outcome yet."""
        if self.injector.kind == "provisional":
            self.event(f"provisional heading: {detail}")
            return
        if self.outcomes:
            self.outcomes[-1] = replace(self.outcomes[-1], accepted=accepted, acceptance_detail=detail)
        self.event(detail)

    def stage_lost(self, why: str) -> None:
        """Nothing is injected or aligned until the stage is homed (stage_state.py)."""
        self.stage.lost(why)
        self.injector.drop("yaw stage position unknown")
        self.set_state(ServiceState.STAGE_UNKNOWN, "home the yaw stage")

    # ---- commands: decided by the handler, carried out here ------------------------------------
    def _busy(self) -> Busy:
        return Busy(self._status.running, self.pending_start is not None, self.pending_homing is not None, self.single_alignment,
                    carrying=self.injector.carried is not None)

    def _ack(self, result: int, progress: int = 0, param2: int = 0, who: Requester | None = None) -> None:
        """A COMMAND_ACK to `who`, else to the running start's requester (nobody: nothing sent)."""
        who = who or self.requester
        if who is None:
            return
        self.link.send(self.mav.command_ack_encode(who.command, result, progress, param2, who.system, who.component))

    def _apply_decision(self, d: Decision) -> tuple[int, str]:
        """Carry out a command's decision (command_handler.py): (the MAV_RESULT, the refusal's reason or "")."""
        if isinstance(d, Refused):
            if d.who is not None:
                self._ack(d.result, who=d.who)
            if d.reason:
                self.statustext(d.severity, f"NF: {d.reason}")
            if d.logged:
                self.event(d.reason)
            return d.result, d.reason
        if isinstance(d, StartAccepted):
            self.requester = d.who
            self.pending_start = d.request
            if d.who is not None:
                self._ack(cmd.MAV_RESULT_IN_PROGRESS, 0)
            return cmd.MAV_RESULT_IN_PROGRESS, ""
        if isinstance(d, CancelAccepted):
            self.gate.cancel_requested = True
            if d.who is not None:
                self._ack(cmd.MAV_RESULT_ACCEPTED, who=d.who)
            self.statustext(MAV_SEVERITY_NOTICE, "NF: cancel requested")
            return cmd.MAV_RESULT_ACCEPTED, ""
        if isinstance(d, OperatorHomed):
            self.homing.operator_confirms(d.how)
            self._ack(cmd.MAV_RESULT_ACCEPTED, who=d.who)
            return cmd.MAV_RESULT_ACCEPTED, ""
        if isinstance(d, HomingAccepted):
            self.pending_homing = d.who
            self._ack(cmd.MAV_RESULT_IN_PROGRESS, 0, who=d.who)
            return cmd.MAV_RESULT_IN_PROGRESS, ""
        raise TypeError(f"not a command decision: {d!r}")

    def web_command(self, kind: str, params: tuple[float, ...], source: str) -> tuple[int, str]:
        """A start or cancel from the status page (web/bridge.py), decided and carried out as one from
        MAVLink, without an ack of its own: (the MAV_RESULT, the refusal's reason or "")."""
        if kind == "start":
            return self._apply_decision(self.commands.start(None, params, source, self._busy()))
        if kind == "cancel":
            return self._apply_decision(self.commands.cancel(None, self._busy()))
        raise ValueError(f"unknown web command {kind!r} (start or cancel)")

    def add_poller(self, poller: Callable[[float], None]) -> None:
        """Call poller(now) at every poll of the loop (the status page's bridge)."""
        self.pollers = tuple(self.pollers) + (poller,)

    # ---- the loop ------------------------------------------------------------------------------
    def poll(self) -> None:
        now = self.clock.monotonic_s()
        for poller in self.pollers:
            poller(now)
        for msg in self.link.receive():
            self._handle(msg, now)
        self._periodic(now)

    def _handle(self, msg, now: float) -> None:
        t = msg.get_type()
        self.vehicle.update(msg, now)
        for observe in self.observers:
            observe(msg)
        self.autopilot.on_message(msg)
        if t == "COMMAND_LONG":
            decision = self.commands.on_command_long(msg, self._busy())
            if decision is not None:
                self._apply_decision(decision)
        elif t == "COMMAND_CANCEL":
            decision = self.commands.on_cancel(msg, self._busy())
            if decision is not None:
                self._apply_decision(decision)
        elif t in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            if self.vehicle.sysid is not None and (self.commands.for_us(msg) or t == "PARAM_REQUEST_LIST" and self.commands.for_all(msg)):
                self.param_server.handle(msg, self.commands.allowed(msg))
        elif t == "COMMAND_ACK" and msg.command == injection.MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE and msg.get_srcSystem() == self.vehicle.sysid:
            self.injector.px4_command_ok = msg.result == cmd.MAV_RESULT_ACCEPTED

    @property
    def mav_cmds(self) -> tuple[int, int, int]:
        """(MAV_CMD_NORTH_FINDER_START, _CANCEL, _HOMED) from the generated dialect."""
        c = self.commands
        return c.start_id, c.cancel_id, c.homed_id

    @property
    def mav_cmd_start(self) -> int:
        return self.commands.start_id

    def latitude_refusal(self) -> str:
        """Why no run can start for want of a latitude ("" when there is one the method can use)."""
        latitude = self.latitude()
        if latitude is None:
            return "no latitude (config or autopilot origin)"
        problem = latitude_problem(latitude)
        return f"latitude {problem}" if problem else ""

    def latitude(self) -> float | None:
        lat = self.params.latitude_deg
        if math.isfinite(lat):
            return lat
        return self.vehicle.origin_latitude_deg

    @property
    def params(self) -> ServiceParams:
        return self.param_server.params

    @params.setter
    def params(self, value: ServiceParams) -> None:
        self.param_server.params = value

    def heading_state(self, now: float) -> HeadingState:
        """The vehicle heading we hold now, for the NMEA output (nmea_out.py)."""
        c, target = self.carried, self.params.target_sigma_deg or None
        if c is None:
            return HeadingState(None, None, None, "none", False, target)
        return HeadingState(c.heading_deg(), self.injector.sigma_deg(now), c.sigma0_deg, self.injector.quality,
                            self.injector.held_since_s is not None, target)

    def close_outputs(self) -> None:
        """Close what the service opened besides the MAVLink link (the NMEA sinks)."""
        if self.nmea is not None:
            self.nmea.close()

    def _periodic(self, now: float) -> None:
        if self.nmea is not None:
            self.nmea.periodic(now)
        self.autopilot.periodic(now)
        self.reporter.periodic(now)
        if self.vehicle.sysid is not None:
            self.injector.periodic(now, bool(self.params.inject))

    # ---- safety (safety_gate.py) ---------------------------------------------------------------
    def request_stop(self, why: str) -> None:
        """From a signal handler: stop at the next safe point (never inside a stepper chunk)."""
        self.gate.stop_requested = why

    @property
    def stop_requested(self) -> str:
        return self.gate.stop_requested

    @property
    def remeasured(self) -> int:
        return self.gate.remeasured

    def _permit_motion(self) -> None:
        self.gate.permit_motion()
        if self.current_run is not None:
            self.current_run.before_move()

    # ---- runs ----------------------------------------------------------------------------------
    def auto_start_due(self) -> bool:
        """Whether an automatic alignment starts now. Not after a run whose estimate the model check refused
        (rejected, or degraded and not injected): its cause (a wrong latitude, a faulty gyro) would refuse
        the next one too, so the turntable waits for a start from the ground station."""
        if not self.params.auto_align or self.running or self.pending_start is not None or self.single_alignment:
            return False
        if not self.stage.known and (not self.homing.has_switch or self.homing.failed):
            return False
        now = self.clock.monotonic_s()
        if self.carried is not None and now - self.carried.aligned_at_s < self.params.fresh_heading_s:
            return False
        if self.outcomes and not self.outcomes[-1].ok and now - self._last_end_s < self.params.stationary_s:
            return False
        if self.outcomes and self.outcomes[-1].result is not None and not self.outcomes[-1].ok:
            return False
        return self.vehicle.still_for_s(now) >= self.params.stationary_s and not self.latitude_refusal()

    def run_alignment(self, request: cmd.StartRequest, resume=None) -> AlignmentOutcome:
        self.gate.cancel_requested = False
        self._status = replace(self._status, running=True, progress=0, laps_done=0, quality="none")
        if resume is None:
            self.pending_start = None
        self.injector.hold(self.clock.monotonic_s())
        self.current_run = AlignmentRun(self.run_context, self.homing, request, resume)
        try:
            outcome = self.current_run.run()
        finally:
            self._status = replace(self._status, running=False, run_id=None)
            self.current_run = None
            self._last_end_s = self.clock.monotonic_s()
            self.injector.release_hold(self._last_end_s)
        self.outcomes.append(outcome)
        return outcome

    def run_homing(self, who: Requester | None) -> bool:
        """The switch's search on its own (MAV_CMD_NORTH_FINDER_HOMED param1 = 2, `north-finder home`)."""
        self.pending_homing = None
        self.gate.cancel_requested = False
        self._status = replace(self._status, running=True)
        try:
            return self.homing.run_alone(who)
        finally:
            self._status = replace(self._status, running=False)

    @property
    def waits_for_homing(self) -> bool:
        """The yaw stage is unknown and only the operator can home it: nothing happens until they do."""
        return (not self.stage.known and not self.homing.has_switch and not self.running and self.resumer.offered is None
                and self.pending_homing is None)

    def update_progress(self) -> None:
        run = self.current_run
        if run is not None:
            run.update_progress()
            if self.on_progress is not None:
                self.on_progress(self.progress, f"{self.state}, {len(run.collector.dwells)} dwells")

    def _progress_tick(self) -> None:
        """At 2 Hz while running (status_reporter.py): the run's progress now, acked IN_PROGRESS to its requester."""
        self.update_progress()
        if self.requester is not None:
            self._ack(cmd.MAV_RESULT_IN_PROGRESS, min(99, self.progress))

    def offer_resume(self, directory: Path, entry: JournalEntry) -> None:
        """A run cut short by a crash or a power cut (resume.py)."""
        self.resumer.offer(directory, entry)

    # ---- service main loop ---------------------------------------------------------------------
    def serve(self, until: Callable[["NorthFinderService"], bool] | None = None, max_s: float | None = None) -> None:
        """Run until `until(self)` is true or max_s of clock time has passed (forever when both are None)."""
        t0 = self.clock.monotonic_s()
        while True:
            self.poll()
            if self.resumer.offered is not None and self.gate.may_move(self.clock.monotonic_s()):
                resumption = self.resumer.try_resume()
                if resumption is not None:
                    self.requester = None
                    self.run_alignment(*resumption)
            elif self.pending_homing is not None and self.gate.may_move(self.clock.monotonic_s()):
                self.run_homing(self.pending_homing)
            elif self.pending_start is not None:
                self.run_alignment(self.pending_start)
            elif self.auto_start_due():
                self.requester = None
                self.run_alignment(cmd.StartRequest(None, None, None, None, "automatic before a dive"))
            if self.stop_requested or (until is not None and until(self)):
                return
            if max_s is not None and self.clock.monotonic_s() - t0 >= max_s:
                return
            self._idle(self.settings.poll_interval_s)

    def _idle(self, duration_s: float) -> None:
        """Between polls: read the turntable's gyro for the carried heading while one exists (the stages
        are level at home after a run), else sleep."""
        if self.carried is None:
            self.clock.sleep_s(duration_s)
            return
        try:
            block = self.rig.imu.acquire(max(1, int(round(duration_s * self.rig.imu.sample_rate_hz))))
        except NorthFinderError as exc:
            self.injector.drop(f"the turntable's gyro failed ({exc})")
            return
        self.injector.carry(block)

    def shutdown(self, why: str) -> None:
        """The service is stopping (SIGTERM, Ctrl-C, --once): say what happens to the autopilot's yaw."""
        if self.carried is not None and self.params.inject:
            self.statustext(MAV_SEVERITY_ERROR, "NF: stopped; autopilot yaw now unaided")
            self.event(f"service stopping ({why}): injection ends; the autopilot's EKF has no yaw aiding from now on "
                       f"({self.autopilot_strategy.unaided_yaw})")
        self.link.stop_tlog()
