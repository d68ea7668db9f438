"""The north-finder companion service: one cooperative loop over the MAVLink link, the safety rules and the
alignment run.

Identity: an onboard component (compid 191 by default) of the autopilot's system, learned from the
autopilot's HEARTBEAT (never 255, the ground station's); HEARTBEAT at 1 Hz with
MAV_TYPE_ONBOARD_CONTROLLER / MAV_AUTOPILOT_INVALID, NORTH_FINDER_STATUS at 1 Hz. Nothing is sent
before the autopilot has been heard.

Status for every ground station behind any router: STATUSTEXT on every state change (pause included,
with its reason) and NAMED_VALUE_FLOAT NF_STATE, NF_PROG, NF_HDG, NF_SIG, NF_EKF_ERR at 1 Hz (standard
messages; ArduPilot and MAVProxy drop ids outside their dialect, so NORTH_FINDER_STATUS, also sent,
reaches dialect-aware clients only).

Triggers: MAV_CMD_NORTH_FINDER_START from an allowed ground station (COMMAND_ACK IN_PROGRESS with
progress repeatedly, then ACCEPTED / FAILED / DENIED / CANCELLED, and a STATUSTEXT with the reason),
MAV_CMD_NORTH_FINDER_CANCEL (a COMMAND_LONG, which crosses routers) or COMMAND_CANCEL, or automatic alignment when enabled, the vehicle has been disarmed and still for
`stationary_s` and no fresh heading exists. A second start while running is refused.

Safety: the turntable only moves when the autopilot's last HEARTBEAT is fresh and says disarmed and
the vehicle is still; arming mid-run aborts (or pauses, per `on_disturbance`) at the next stepper
chunk or dwell chunk; motion during a dwell re-measures the position; a link loss pauses motion and
aborts after `link_loss_abort_s`.

The run itself is the same procedure as everywhere (level, laps, stop rule, estimate); the service
polls the link between dwell chunks and stepper chunks (guards.py), so it stays responsive in real
time and in virtual time alike. Between runs, while a heading exists, the service reads the turntable's
gyro instead of sleeping and carries the heading with it (injector.py).
"""

import logging
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from companion.exceptions import MethodInputError, NorthFinderError, RunAborted, ServiceStopping, StageSlipped
from companion.methods import estimate_heading
from companion.northfinding.circular import wrap_180, wrap_360
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.heading_carry import vertical_rate_offset
from companion.northfinding.stage_uncertainty import sigma_parts_deg
from companion.procedure.acquisition import DwellCollector
from companion.procedure.leveling import tilt_deg
from companion.procedure.north_finding_run import run_acquisition
from companion.procedure.stop_rule import RunProgress, StopRule
from companion.procedure.turntable import Turntable
from companion.recording.journal import JournalEntry, update_journal
from companion.recording.reader import read_recording
from companion.service import commands as cmd
from companion.service import injection
from companion.service.guards import ChunkedImu, GuardedStepper
from companion.service.injector import Injector
from companion.service.safety_gate import SafetyGate
from companion.service.stage_state import StageKeeper
from companion.service.states import check_transition
from companion.service.param_server import ParamServer
from companion.service.run_journal import RunJournal
from companion.service.params import ServiceParams
from companion.service.settings import ServiceSettings
from companion.service.vehicle_state import VehicleState

log = logging.getLogger(__name__)

MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
MAV_STATE_STANDBY = 3
MAV_SEVERITY_ERROR = 3
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_NOTICE = 5
MAV_SEVERITY_INFO = 6
STEPPER_CHUNK = 16
TLOG_FILE = "telemetry.tlog"


@dataclass(frozen=True)
class AlignmentOutcome:
    """How one alignment ended: ok, heading of the vehicle x axis (deg) and sigma, the result, whether the
    autopilot took the heading (None while unknown), and why."""

    ok: bool
    heading_deg: float | None
    sigma_deg: float | None
    result: object | None
    reason: str
    recording: Path | None
    accepted: bool | None = None
    acceptance_detail: str = ""
    truth_heading_deg: float | None = None
    sigma_parts_deg: dict | None = None


@dataclass
class _Requester:
    system: int
    component: int
    command: int


class NorthFinderService:
    def __init__(self, config, settings: ServiceSettings, params: ServiceParams, link, clock, rig, accel_model,
                 recordings_dir: Path, pollers: tuple[Callable[[float], None], ...] = (), on_event: Callable[[str], None] | None = None,
                 observers: tuple[Callable[[object], None], ...] = ()):
        """observers: called with every message received (the simulated rig's SITL truth)."""
        self.config, self.settings = config, settings
        self.param_server = ParamServer(params, settings.params_file, link, self.statustext, lambda: self.running)
        self.link, self.clock, self.rig, self.accel_model = link, clock, rig, accel_model
        self.recordings_dir = Path(recordings_dir)
        self.pollers = pollers
        self.observers = observers
        self.on_event = on_event
        self.vehicle = VehicleState(settings.stillness, settings.heartbeat_timeout_s)
        self.mav = link.mav
        self.started_s = clock.monotonic_s()
        self.state = "idle"
        self.progress = 0
        self.laps_done = 0
        self.tilt_deg: tuple[float, float] | None = None
        self.temp_c: float | None = None
        self.pending_start: cmd.StartRequest | None = None
        self.requester: _Requester | None = None
        self.running = False
        self.single_alignment = False
        self.outcomes: list[AlignmentOutcome] = []
        self.injector = Injector(settings, link, self.vehicle, self.statustext, self._confirmed)
        self.stage = StageKeeper(recordings_dir, rig.kind, self.statustext)
        if not self.stage.known:
            self.state = "stage_unknown"
        self._next_heartbeat_s = self.started_s
        self._next_status_s = self.started_s
        self._next_progress_s = self.started_s
        self._last_alive = False
        self._heard_before = False
        self._reboot_handled = 0
        self.resumable = None
        self.run_journal: RunJournal | None = None
        self._progress_of_run = None
        self._autopilot_found = False
        self.autopilot_param_problems: dict[str, float] = {}
        self._last_end_s = 0.0
        self._guards = tuple(GuardedStepper(m, self._permit_motion, STEPPER_CHUNK) for m in (rig.turntable.roll, rig.turntable.pitch, rig.turntable.yaw))
        self.turntable = Turntable(*self._guards, clock, rig.turntable.release_coils_when_dwelling, settle_s=rig.turntable.settle_s)
        self.gate = SafetyGate(self.vehicle, clock, settings, lambda: self.params, self.poll, lambda: self.state, self.set_state, self._event)
        self.imu = ChunkedImu(rig.imu, settings.poll_interval_s, self.poll, self.gate.disturbed_since, clock)

    # ---- events and messages -------------------------------------------------------------------
    def _event(self, text: str) -> None:
        log.info("event %s", text)
        if self.on_event is not None:
            self.on_event(text)

    def statustext(self, severity: int, text: str) -> None:
        self._event(text)
        if self.vehicle.sysid is None:
            return
        data = text.encode("utf-8")[:50]
        self.link.send(self.mav.statustext_encode(severity, data))

    def _ack(self, result: int, progress: int = 0, param2: int = 0, who: _Requester | None = None) -> None:
        who = who or self.requester
        if who is None:
            return
        self.link.send(self.mav.command_ack_encode(who.command, result, progress, param2, who.system, who.component))

    def set_state(self, state: str, why: str = "") -> None:
        """Every state change is one structured log line (journalctl -u north-finder | grep state_change)
        and one STATUSTEXT, so a ground station behind any router sees it."""
        if state != self.state:
            check_transition(self.state, state)
            log.info("state_change from=%s to=%s laps_done=%d progress=%d run=%s", self.state, state, self.laps_done, self.progress,
                     self.run_journal.directory.name if self.run_journal is not None else "-")
            self.state = state
            severity = MAV_SEVERITY_WARNING if state in ("paused", "failed") else MAV_SEVERITY_INFO
            self.statustext(severity, f"NF: {state}" + (f": {why}" if why else ""))

    @property
    def carried(self):
        return self.injector.carried

    def alignment_done(self, count: int = 1) -> bool:
        """`count` alignments have ended and the last one's acceptance check is over."""
        return len(self.outcomes) >= count and self.injector.confirm is None

    def _confirmed(self, accepted: bool, detail: str) -> None:
        if self.outcomes:
            self.outcomes[-1] = replace(self.outcomes[-1], accepted=accepted, acceptance_detail=detail)
        self._event(detail)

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
        if t == "HEARTBEAT" and self.vehicle.sysid is not None and not self._autopilot_found:
            self._autopilot_found = True
            self.link.set_source_system(self.vehicle.sysid)
            self._event(f"autopilot found: system {self.vehicle.sysid}, component {self.vehicle.compid}; we are {self.vehicle.sysid}/{self.settings.component_id}")
            self._request_autopilot_params()
        if t == "PARAM_VALUE" and msg.get_srcSystem() == self.vehicle.sysid and msg.get_srcComponent() == self.vehicle.compid:
            self._check_autopilot_param(msg.param_id, float(msg.param_value))
        if t == "COMMAND_LONG":
            self._on_command_long(msg)
        elif t == "COMMAND_CANCEL":
            self._on_cancel(msg)
        elif t in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            self._on_param(msg)
        elif t == "COMMAND_ACK" and msg.command == injection.MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE and msg.get_srcSystem() == self.vehicle.sysid:
            self.injector.px4_command_ok = msg.result == cmd.MAV_RESULT_ACCEPTED

    def _request_autopilot_params(self) -> None:
        """Ask for the parameters injection needs; a wrong one is reported (setup-autopilot sets them)."""
        from companion.service.autopilot_setup import WANTED

        v = self.vehicle
        for w in WANTED[self.settings.autopilot]:
            self.link.send(self.mav.param_request_read_encode(v.sysid, v.compid, w.name.encode(), -1))

    def _check_autopilot_param(self, name: str, value: float) -> None:
        from companion.service.autopilot_setup import WANTED

        for w in WANTED[self.settings.autopilot]:
            if w.name == name and not w.ok(value):
                self.autopilot_param_problems[name] = value
                self.statustext(MAV_SEVERITY_WARNING, f"NF: {name}={value:g}, needs {w.value:g}")
            elif w.name == name:
                self.autopilot_param_problems.pop(name, None)

    def _for_us(self, msg) -> bool:
        return msg.target_system == self.vehicle.sysid and msg.target_component == self.settings.component_id

    def _allowed(self, msg) -> bool:
        return msg.get_srcSystem() in self.settings.allowed_systems

    def _on_command_long(self, msg) -> None:
        if self.vehicle.sysid is None or not self._for_us(msg):
            return
        who = _Requester(msg.get_srcSystem(), msg.get_srcComponent(), msg.command)
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        if not self._allowed(msg):
            self._ack(cmd.MAV_RESULT_DENIED, who=who)
            self.statustext(MAV_SEVERITY_WARNING, f"NF: command from system {who.system} refused (not allowed)")
            return
        if msg.command == self.mav_cmds[1]:
            self._cancel(who)
            return
        if msg.command == self.mav_cmds[2]:
            self._on_homed(who, params)
            return
        if msg.command != self.mav_cmd_start:
            self._ack(cmd.MAV_RESULT_UNSUPPORTED, who=who)
            return
        if self.running or self.pending_start is not None:
            self._ack(cmd.MAV_RESULT_TEMPORARILY_REJECTED, who=who)
            self.statustext(MAV_SEVERITY_WARNING, "NF: a run is in progress; start refused")
            return
        if self.single_alignment:
            self._ack(cmd.MAV_RESULT_DENIED, who=who)
            self.statustext(MAV_SEVERITY_WARNING, "NF: started with --once; start refused")
            return
        parsed = cmd.parse_start(params, f"system {who.system}")
        if isinstance(parsed, cmd.Rejection):
            self._ack(parsed.result, who=who)
            self.statustext(MAV_SEVERITY_ERROR, f"NF: {parsed.reason}"[:50])
            self._event(parsed.reason)
            return
        refusal = self._start_refusal()
        if refusal:
            self._ack(cmd.MAV_RESULT_DENIED, who=who)
            self.statustext(MAV_SEVERITY_ERROR, f"NF: {refusal}")
            return
        self.requester = who
        self.pending_start = parsed
        self._ack(cmd.MAV_RESULT_IN_PROGRESS, 0)

    @property
    def mav_cmds(self) -> tuple[int, int, int]:
        """(MAV_CMD_NORTH_FINDER_START, _CANCEL, _HOMED) from the generated dialect."""
        from companion.service import dialect

        d = dialect.load()
        return d.MAV_CMD_NORTH_FINDER_START, d.MAV_CMD_NORTH_FINDER_CANCEL, d.MAV_CMD_NORTH_FINDER_HOMED

    @property
    def mav_cmd_start(self) -> int:
        return self.mav_cmds[0]

    def _cancel(self, who: _Requester | None) -> None:
        """MAV_CMD_NORTH_FINDER_CANCEL (acked) or COMMAND_CANCEL (who None: no ack of its own)."""
        if self.running:
            self.gate.cancel_requested = True
            if who is not None:
                self._ack(cmd.MAV_RESULT_ACCEPTED, who=who)
            self.statustext(MAV_SEVERITY_NOTICE, "NF: cancel requested")
        else:
            if who is not None:
                self._ack(cmd.MAV_RESULT_FAILED, who=who)
            self.statustext(MAV_SEVERITY_WARNING, "NF: cancel: no run in progress")

    def _stage_lost(self, why: str) -> None:
        """Nothing is injected or aligned until the stage is homed (stage_state.py)."""
        self.stage.lost(why)
        self.injector.drop("yaw stage position unknown")
        self.set_state("stage_unknown", "home the yaw stage")

    def _on_homed(self, who: _Requester, params) -> None:
        """The operator confirms the yaw stage sits at its mark (param1 = 1, the rest 0)."""
        if not all(math.isfinite(p) for p in params) or params[0] != 1 or any(params[1:]):
            self._ack(cmd.MAV_RESULT_DENIED, who=who)
            self.statustext(MAV_SEVERITY_ERROR, "NF: homed: param1 must be 1 (at the mark), rest 0")
            return
        if self.running:
            self._ack(cmd.MAV_RESULT_TEMPORARILY_REJECTED, who=who)
            self.statustext(MAV_SEVERITY_WARNING, "NF: a run is in progress; homing refused")
            return
        tt = self.turntable
        tt.yaw_index, tt.yaw_approached = 0, False
        self._guards[2].position_steps = 0
        self.rig.operator_homes()
        self.stage.homed(f"operator confirmation from system {who.system}")
        self._ack(cmd.MAV_RESULT_ACCEPTED, who=who)
        if self.state == "stage_unknown":
            self.set_state("idle")

    def _on_cancel(self, msg) -> None:
        if self.vehicle.sysid is None or not self._for_us(msg) or msg.command != self.mav_cmd_start:
            return
        if not self._allowed(msg):
            self.statustext(MAV_SEVERITY_WARNING, f"NF: cancel from system {msg.get_srcSystem()} refused")
            return
        self._cancel(None)

    def _start_refusal(self) -> str:
        now = self.clock.monotonic_s()
        if not self.vehicle.link_alive(now):
            return "no autopilot heartbeat"
        if self.vehicle.armed:
            return "vehicle armed: turntable must not move"
        if self._latitude() is None:
            return "no latitude (config or autopilot origin)"
        return self.stage.refusal()

    def _latitude(self) -> float | None:
        lat = self.params.latitude_deg
        if math.isfinite(lat):
            return lat
        return self.vehicle.origin_latitude_deg

    # ---- parameters (param_server.py) ----------------------------------------------------------
    @property
    def params(self) -> ServiceParams:
        return self.param_server.params

    @params.setter
    def params(self, value: ServiceParams) -> None:
        self.param_server.params = value

    def _on_param(self, msg) -> None:
        if self.vehicle.sysid is not None and self._for_us(msg):
            self.param_server.handle(msg, self._allowed(msg))

    # ---- periodic output -----------------------------------------------------------------------
    def _periodic(self, now: float) -> None:
        alive = self.vehicle.link_alive(now)
        if alive and not self._last_alive:
            if self._heard_before:
                self._event("autopilot link back")
            self._heard_before = True
        if not alive and self._last_alive:
            self._event("autopilot heartbeat lost")
        if self.vehicle.reboots != self._reboot_handled:
            self._reboot_handled = self.vehicle.reboots
            self.injector.autopilot_rebooted(now)
            self._request_autopilot_params()
            self._event("autopilot rebooted: parameters re-checked; injection goes on and its EKF takes our yaw again")
        self._last_alive = alive
        if self.vehicle.sysid is None:
            return
        if now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + 1.0
            status = MAV_STATE_ACTIVE if self.running else MAV_STATE_STANDBY
            self.link.send(self.mav.heartbeat_encode(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, status))
        if now >= self._next_status_s:
            self._next_status_s = now + 1.0
            self._send_status(now)
        if self.running and now >= self._next_progress_s:
            self._next_progress_s = now + 1.0
            self._update_progress()
            if self.requester is not None:
                self._ack(cmd.MAV_RESULT_IN_PROGRESS, min(99, self.progress))
        self.injector.periodic(now, bool(self.params.inject))

    def _state_code(self) -> int:
        """The NORTH_FINDER_STATE value of the generated dialect for the current state."""
        from companion.service import dialect

        return getattr(dialect.load(), f"NORTH_FINDER_STATE_{self.state.upper()}")

    def _send_status(self, now: float) -> None:
        nan = float("nan")
        heading = sigma = nan
        if self.carried is not None:
            heading, sigma = self.carried.heading_deg(), self.injector.sigma_deg(now)
        roll, pitch = self.tilt_deg if self.tilt_deg is not None else (nan, nan)
        uptime_ms = int((now - self.started_s) * 1000) & 0xFFFFFFFF
        self.link.send(self.mav.north_finder_status_encode(
            uptime_ms, self._state_code(), min(100, self.progress), self.laps_done,
            heading, sigma, roll, pitch, self.temp_c if self.temp_c is not None else nan))
        ekf_err = self.injector.ekf_error_deg()
        for name, value in (("NF_STATE", self._state_code()), ("NF_PROG", min(100, self.progress)), ("NF_HDG", heading),
                            ("NF_SIG", sigma), ("NF_EKF_ERR", nan if ekf_err is None else ekf_err)):
            self.link.send(self.mav.named_value_float_encode(uptime_ms, name.encode(), float(value)))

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
        self._before_move()

    # ---- the alignment run ---------------------------------------------------------------------
    def auto_start_due(self) -> bool:
        if not self.params.auto_align or self.running or self.pending_start is not None or self.single_alignment or not self.stage.known:
            return False
        now = self.clock.monotonic_s()
        if self.carried is not None and now - self.carried.aligned_at_s < self.params.fresh_heading_s:
            return False
        if self.outcomes and not self.outcomes[-1].ok and now - self._last_end_s < self.params.stationary_s:
            return False
        return self.vehicle.still_for_s(now) >= self.params.stationary_s and self._latitude() is not None

    def run_alignment(self, request: cmd.StartRequest, resume=None) -> AlignmentOutcome:
        self.running, self.gate.cancel_requested, self.progress, self.laps_done = True, False, 0, 0
        if resume is None:
            self.pending_start = None
        self.injector.hold(self.clock.monotonic_s())
        try:
            outcome = self._align(request, resume)
        finally:
            self.running = False
            self._progress_of_run = None
            self._last_end_s = self.clock.monotonic_s()
            self.injector.release_hold(self._last_end_s)
        self.outcomes.append(outcome)
        return outcome

    def _align(self, request: cmd.StartRequest, resume=None) -> AlignmentOutcome:
        p = self.params
        pr = self.config.procedure
        latitude = self._latitude()
        laps = request.laps or p.laps
        target = request.target_sigma_deg if request.target_sigma_deg is not None else (p.target_sigma_deg or None)
        limit = request.time_limit_s if request.time_limit_s is not None else (p.time_limit_s or None)
        method = request.method or ("kalman" if p.method == 1 else "paper")
        schedule = pr.schedule
        if method == "paper" and schedule.name != "paper":
            return self._failed(f"method paper needs the paper schedule, config has {schedule.name}", None, cmd.MAV_RESULT_DENIED)
        collector = DwellCollector()
        if resume is not None:
            out, point, earlier, resumed_entry = resume
            self.link.start_tlog(out / TLOG_FILE)
            collector.dwells.extend(earlier.dwells())
            self.statustext(MAV_SEVERITY_NOTICE, f"NF: run resumed at lap {point.lap} position {point.position}")
        else:
            out = _new_run_dir(self.recordings_dir)
            out.mkdir(parents=True, exist_ok=True)
            self.link.start_tlog(out / TLOG_FILE)
            point = None
            self.statustext(MAV_SEVERITY_NOTICE, f"NF: alignment started ({method}, {request.source})")
        run_start_s = self.clock.monotonic_s()

        def new_journal():
            tt = self.turntable
            return JournalEntry(
                state="running", laps=laps, method=method, target_sigma_deg=target, time_limit_s=limit, source=request.source,
                schedule_name=schedule.name, yaw_deg=schedule.yaw_deg, dwell_s=schedule.dwell_s, next_lap=0, next_position=0,
                positions_done=0, yaw_index=tt.yaw_index, roll_index=tt.roll_index, pitch_index=tt.pitch_index,
                level_roll_index=tt.roll_index, level_pitch_index=tt.pitch_index, last_tilt_deg=None, autopilot_yaw_deg=None,
                last_t_s=0.0, acquisition_s=0.0, updated_wall_s=time.time())

        self.run_journal = RunJournal(out, new_journal, resumed_entry if resume is not None else None)
        base_acquisition_s = self.run_journal.acquisition_s

        def after_position(lap, position, block):
            tt = self.turntable
            off = schedule.tilt_steps_for_lap(lap)
            nxt = (lap, position + 1) if position + 1 < schedule.positions_per_lap else (lap + 1, 0)
            roll, pitch, _ = tilt_deg(block.accel_mps2, block.temp_c, self.accel_model)
            ap_yaw = None if self.vehicle.attitude_yaw_rad is None else math.degrees(self.vehicle.attitude_yaw_rad) % 360.0
            self.run_journal.write(next_lap=nxt[0], next_position=nxt[1], positions_done=len(collector.dwells), yaw_index=tt.yaw_index,
                                roll_index=tt.roll_index, pitch_index=tt.pitch_index, level_roll_index=tt.roll_index - off[0],
                                level_pitch_index=tt.pitch_index - off[1], last_tilt_deg=(roll, pitch), autopilot_yaw_deg=ap_yaw,
                                last_t_s=float(collector.dwells[-1].t_s[-1]),
                                acquisition_s=base_acquisition_s + self.clock.monotonic_s() - run_start_s, moving=False,
                                tilt_indices=(tt.roll_index, tt.pitch_index, tt.yaw_index))


        sensors = self.rig.sensors
        progress = RunProgress(target, limit, self.settings.carry.white_noise_deg_rts, horizontal_earth_rate_dps(latitude),
                               laps * schedule.positions_per_lap)

        def on_position(prog):
            self._update_progress()
            if collector.dwells:
                self.temp_c = float(collector.dwells[-1].temp_c.mean())

        def decided(d):
            self.laps_done = d.laps_done
            self._update_progress()
            if d.sigma_deg is not None:
                self.statustext(MAV_SEVERITY_INFO, f"NF: lap {d.laps_done}: {d.heading_deg:.1f} +- {d.sigma_deg:.2f} deg")

        epochs = earlier.restarts_after_s + (point.last_t_s,) if point is not None else ()
        stop = StopRule(method, latitude, self.accel_model, collector, self.clock, laps, target, limit, decided, sensors=sensors,
                        bias_epochs_s=epochs)
        stop.started_s -= base_acquisition_s
        self._progress_of_run = (progress, stop, collector, schedule.dwell_s)
        self.set_state("acquiring" if point is not None else "leveling")
        try:
            if point is None:
                self._home()
            run = run_acquisition(
                self.turntable, _StateImu(self.imu, self, int(round(schedule.dwell_s * self.imu.sample_rate_hz))), self.clock,
                self.accel_model, schedule, laps, out,
                latitude_deg=latitude, sensors=sensors, notes=f"north-finder service, {request.source}",
                truth_heading_deg=self.rig.truth_heading_deg, on_position=on_position, stop_after_lap=stop, collector=collector,
                resume=point, after_position=after_position, fail_on_slip=True,
            )
        except ServiceStopping as exc:
            self._note_actual_position()
            self.turntable.release_all()
            tt = self.turntable
            self._close_journal("stopped", str(exc), moving=False, yaw_index=tt.yaw_index, roll_index=tt.roll_index,
                                pitch_index=tt.pitch_index)
            self.statustext(MAV_SEVERITY_WARNING, "NF: service stopped during a run; it resumes")
            return self._failed(str(exc), out, cmd.MAV_RESULT_FAILED)
        except RunAborted as exc:
            self._note_actual_position()
            self.turntable.release_all()
            self._close_journal("failed", str(exc))
            result = cmd.MAV_RESULT_CANCELLED if self.gate.cancel_requested else cmd.MAV_RESULT_FAILED
            return self._failed(f"aborted: {exc}", out, result)
        except NorthFinderError as exc:
            self._note_actual_position()
            self.turntable.release_all()
            self._close_journal("failed", str(exc))
            if isinstance(exc, StageSlipped):
                self._stage_lost(f"a stage slipped: {exc}")
            return self._failed(str(exc), out, cmd.MAV_RESULT_FAILED)
        self._close_journal("done", stop.last.reason if stop.last else "", moving=False)
        self.tilt_deg = (run.leveling.roll_deg, run.leveling.pitch_deg)
        try:
            recorded = read_recording(out)
            dwells = recorded.dwells()
            result = estimate_heading(method, dwells, latitude, self.accel_model, self.config.pipeline, sensors=recorded.meta.sensors,
                                      bias_epochs_s=recorded.restarts_after_s)
        except MethodInputError as exc:
            return self._failed(f"no estimate: {exc}", out, cmd.MAV_RESULT_FAILED)
        if result.sigma_deg is None or not math.isfinite(result.heading_deg):
            return self._failed("the method gave no heading with a sigma", out, cmd.MAV_RESULT_FAILED)
        vehicle_heading = wrap_360(result.heading_deg - p.mount_yaw_deg)
        level_laps = {d.lap for d in dwells if schedule.tilt_steps_for_lap(d.lap) == (0, 0)}
        parts = sigma_parts_deg(result.sigma_deg, self.turntable.yaw.steps_per_rev, self.settings.stage_uncertainty)
        sigma = parts["total"]
        self.injector.new_heading(vehicle_heading, sigma, vertical_rate_offset(dwells, level_laps), self.clock.monotonic_s())
        self.set_state("injecting" if p.inject else "idle")
        self.progress = 100
        self._ack(cmd.MAV_RESULT_ACCEPTED, 100, int(round(vehicle_heading * 100)))
        self.statustext(MAV_SEVERITY_NOTICE, f"NF: heading {vehicle_heading:.2f} +- {sigma:.2f} deg")
        self._event(f"stopped: {stop.last.reason if stop.last else ''}")
        t = recorded.meta.truth_heading_deg
        truth = None if t is None else wrap_360(t - p.mount_yaw_deg)
        return AlignmentOutcome(True, vehicle_heading, sigma, result, stop.last.reason if stop.last else "", out, truth_heading_deg=truth,
                                sigma_parts_deg=parts)

    def _close_journal(self, state: str, reason: str, **changes) -> None:
        self.run_journal.close(state, reason, **changes)
        self.run_journal = None

    def _update_progress(self) -> None:
        """The run's progress from the stop rule's expected time (procedure/stop_rule.py RunProgress)."""
        if self._progress_of_run is None:
            return
        progress, stop, collector, dwell_s = self._progress_of_run
        elapsed = self.clock.monotonic_s() - stop.started_s
        sigma = stop.last.sigma_deg if stop.last is not None else None
        self.progress = progress.update(elapsed, len(collector.dwells) * dwell_s, len(collector.dwells), sigma)

    def _at_dwell_start(self) -> None:
        if self.run_journal is not None:
            self.run_journal.at_dwell_start(self.turntable)

    def _before_move(self) -> None:
        if self.run_journal is not None:
            self.run_journal.before_move()

    # ---- resuming a run cut short --------------------------------------------------------------
    def offer_resume(self, directory: Path, entry: JournalEntry) -> None:
        """A run cut short by a crash or a power cut: resumed once the vehicle is heard, disarmed and
        still, if the gap and the vehicle's attitude allow; else abandoned (its recording kept)."""
        self.resumable = (Path(directory), entry)
        self._event(f"run cut short found: {directory} (next lap {entry.next_lap} position {entry.next_position})")
        if entry.moving:
            self._stage_lost(f"run {Path(directory).name} was cut short while the turntable moved")

    def _try_resume(self) -> None:
        directory, e = self.resumable
        self.resumable = None
        gap = time.time() - e.updated_wall_s
        why = ""
        if not 0.0 <= gap <= self.settings.resume_max_gap_s:
            why = f"{gap:.0f} s since its last position (limit {self.settings.resume_max_gap_s:g} s)"
        elif e.schedule_name != self.config.procedure.schedule.name or tuple(e.yaw_deg) != self.config.procedure.schedule.yaw_deg \
                or abs(e.dwell_s - self.config.procedure.schedule.dwell_s) > 1e-9:
            why = "the configured schedule changed"
        elif e.moving:
            why = "it was cut short while the turntable moved, so the stages' open-loop position is unknown"
        elif e.autopilot_yaw_deg is not None and self.vehicle.attitude_yaw_rad is not None and \
                abs(wrap_180(math.degrees(self.vehicle.attitude_yaw_rad) - e.autopilot_yaw_deg)) > self.settings.resume_yaw_tolerance_deg:
            why = f"the autopilot's yaw changed by more than {self.settings.resume_yaw_tolerance_deg:g} deg"
        if not why and not self.stage.known:
            why = self.stage.refusal()
        if not why:
            tt = self.turntable
            tt.yaw_index, tt.roll_index, tt.pitch_index = e.yaw_index, e.roll_index, e.pitch_index
            roll_g, pitch_g, yaw_g = self._guards
            roll_g.position_steps, pitch_g.position_steps, yaw_g.position_steps = e.roll_index, e.pitch_index, e.yaw_index
            if e.tilt_indices is not None:
                tr, tp, ty = e.tilt_indices
                tt.step_roll(tr - tt.roll_index)
                tt.step_pitch(tp - tt.pitch_index)
                tt.move_yaw_to(360.0 * ty / tt.yaw.steps_per_rev)
            block = self.rig.imu.acquire(max(1, int(round(self.rig.imu.sample_rate_hz))))
            roll, pitch, _ = tilt_deg(block.accel_mps2, block.temp_c, self.accel_model)
            if e.last_tilt_deg is None or math.hypot(roll - e.last_tilt_deg[0], pitch - e.last_tilt_deg[1]) > self.settings.resume_tilt_tolerance_deg:
                why = f"tilt now ({roll:.2f}, {pitch:.2f}) deg, at the last position {e.last_tilt_deg}: the vehicle or a stage moved"
        if why:
            update_journal(directory, e, state="abandoned", reason=why)
            self._event(f"not resuming {directory.name}: {why}; its recording is kept")
            self.statustext(MAV_SEVERITY_WARNING, "NF: cut-short run not resumed")
            return
        from companion.procedure.leveling import LevelingResult
        from companion.procedure.north_finding_run import ResumePoint

        rec = read_recording(directory)
        dwells = rec.dwells()
        if dwells:
            last = dwells[-1]
            n = len(self.config.procedure.schedule.yaw_deg)
            nxt = (last.lap, last.position + 1) if last.position + 1 < n else (last.lap + 1, 0)
            last_t = float(last.t_s[-1])
        else:
            nxt, last_t = (0, 0), 0.0
        resumed_entry = replace(e, next_lap=nxt[0], next_position=nxt[1], last_t_s=last_t)
        point = ResumePoint(nxt[0], nxt[1], (e.level_roll_index, e.level_pitch_index), last_t, gap,
                            LevelingResult(e.last_tilt_deg[0], e.last_tilt_deg[1], 0, 0, 0))
        self._event(f"resuming {directory.name} after {gap:.1f} s at lap {nxt[0]} position {nxt[1]}")
        self.requester = None
        self.run_alignment(cmd.StartRequest(e.laps, e.target_sigma_deg, e.method, e.time_limit_s, f"{e.source} (resumed)"), (directory, point, rec, resumed_entry))

    def _failed(self, reason: str, out, result: int) -> AlignmentOutcome:
        if self.stage.known:
            self.set_state("failed")
        self._ack(result, self.progress)
        self.statustext(MAV_SEVERITY_ERROR, f"NF: {reason}"[:50])
        self.link.stop_tlog()
        self._event(f"alignment failed: {reason}")
        return AlignmentOutcome(False, None, None, None, reason, out)

    def _note_actual_position(self) -> None:
        """After an interrupted move the turntable's indices are where it was sent, not where it is."""
        roll, pitch, yaw = self._guards
        tt = self.turntable
        tt.roll_index, tt.pitch_index, tt.yaw_index = roll.position_steps, pitch.position_steps, yaw.position_steps
        tt.yaw_approached = False

    def _home(self) -> None:
        """Bring the stages back to where the last run started (a run aborted mid-move left them elsewhere)."""
        tt = self.turntable
        yaw = self._guards[2]
        turns = round(yaw.position_steps / tt.yaw.steps_per_rev)
        tt.yaw_index = yaw.position_steps - turns * tt.yaw.steps_per_rev
        if tt.yaw_index:
            tt.move_yaw_to(0.0)
        yaw.position_steps = 0

    # ---- service main loop ---------------------------------------------------------------------
    def serve(self, until: Callable[["NorthFinderService"], bool] | None = None, max_s: float | None = None) -> None:
        """Run until `until(self)` is true or max_s of clock time has passed (forever when both are None)."""
        t0 = self.clock.monotonic_s()
        while True:
            self.poll()
            if self.resumable is not None and self.gate.may_move(self.clock.monotonic_s()):
                self._try_resume()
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
            self.statustext(MAV_SEVERITY_WARNING, "NF: stopped; autopilot yaw now unaided")
            self._event(f"service stopping ({why}): injection ends; the autopilot's EKF has no yaw aiding from now on "
                        f"(ArduSub EKF3 with EK3_SRC1_YAW=6 then holds its last yaw and drifts with its own gyro)")
        self.link.stop_tlog()


class _StateImu:
    """Waits for stillness before each block, and marks the service acquiring at the first dwell."""

    def __init__(self, imu, service: NorthFinderService, dwell_samples: int):
        self._imu = imu
        self._service = service
        self._dwell_samples = dwell_samples
        self.sample_rate_hz = imu.sample_rate_hz

    def acquire(self, n_samples: int):
        self._service.gate.wait_still()
        if n_samples == self._dwell_samples:
            if self._service.state == "leveling":
                self._service.set_state("acquiring")
            self._service._at_dwell_start()
        return self._imu.acquire(n_samples)


def _new_run_dir(root: Path) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    for k in range(1000):
        candidate = root / (f"run-{stamp}" if k == 0 else f"run-{stamp}-{k}")
        if not candidate.exists():
            return candidate
    raise NorthFinderError(f"{root}: cannot find a free run directory name")
