"""Commands from the network and the status page: start, cancel (as our COMMAND_LONG or COMMAND_CANCEL)
and homed, decided here and applied by the loop.

Every command is checked before anything happens: addressed to us, from an allowed system, parameters
finite and in range (commands.py), and the vehicle's and the stage's state. The handler changes nothing:
it returns a decision (`StartAccepted` with its request, `HomingAccepted`, `OperatorHomed`,
`CancelAccepted`, or `Refused` with its MAV_RESULT and reason) and the loop (service.py `_apply_decision`)
acks it to its sender, says a refusal as a STATUSTEXT and queues what it accepted; MAVLink and the web page
go through the same decisions. Starts and homing searches are only queued; the loop runs them (a move waits
for the safety gate).
"""

import math
from dataclasses import dataclass
from typing import Callable

from pymavlink.dialects.v20.common import MAV_SEVERITY_ERROR, MAV_SEVERITY_WARNING

from companion.mavlink import commands as cmd
from companion.mavlink import dialect
from companion.mavlink.enums import MAV_COMP_ID_ALL

HOMED_AT_MARK = 1
HOMED_BY_SWITCH = 2


@dataclass
class Requester:
    system: int
    component: int
    command: int


@dataclass(frozen=True)
class Busy:
    """What the loop is doing, as far as a command cares."""

    running: bool
    start_pending: bool
    homing_pending: bool
    single_alignment: bool
    carrying: bool = False
    """A heading is carried from the stage at its mark (injected or held): a switch search would turn the
    stage under it."""


@dataclass(frozen=True)
class StartAccepted:
    """Queue `request` for the loop; `who` (None: the web page) is acked IN_PROGRESS and becomes the requester."""

    who: Requester | None
    request: cmd.StartRequest


@dataclass(frozen=True)
class HomingAccepted:
    """Queue a switch homing for `who` (acked IN_PROGRESS)."""

    who: Requester


@dataclass(frozen=True)
class OperatorHomed:
    """The operator says the yaw stage sits at its mark: record it, ack ACCEPTED."""

    who: Requester
    how: str


@dataclass(frozen=True)
class CancelAccepted:
    """Cancel the run in progress (acked ACCEPTED when `who` is a MAVLink sender)."""

    who: Requester | None


@dataclass(frozen=True)
class Refused:
    """Nothing happens: `who` (if any) is acked `result`; `reason` (if any) goes as a STATUSTEXT of `severity`,
    and to the log too when `logged`."""

    who: Requester | None
    result: int
    reason: str
    severity: int = MAV_SEVERITY_ERROR
    logged: bool = False


Decision = StartAccepted | HomingAccepted | OperatorHomed | CancelAccepted | Refused


class CommandHandler:
    def __init__(self, settings, vehicle, clock, latitude_refusal: Callable[[], str], has_switch: Callable[[], bool], stage):
        """settings: ServiceSettings; vehicle: VehicleState (read); stage: StageKeeper (read)."""
        self.settings, self.vehicle, self.clock, self.stage = settings, vehicle, clock, stage
        self._latitude_refusal, self._has_switch = latitude_refusal, has_switch
        d = dialect.load()
        self.start_id, self.cancel_id, self.homed_id = d.MAV_CMD_NORTH_FINDER_START, d.MAV_CMD_NORTH_FINDER_CANCEL, d.MAV_CMD_NORTH_FINDER_HOMED

    def for_us(self, msg) -> bool:
        return msg.target_system == self.vehicle.sysid and msg.target_component == self.settings.component_id

    def for_all(self, msg) -> bool:
        """Addressed to every component of our system (or of every system): QGroundControl asks for the
        parameters of all components with one PARAM_REQUEST_LIST to component 0 (MAV_COMP_ID_ALL)."""
        return msg.target_system in (0, self.vehicle.sysid) and msg.target_component == MAV_COMP_ID_ALL

    def allowed(self, msg) -> bool:
        return msg.get_srcSystem() in self.settings.allowed_systems

    def on_command_long(self, msg, busy: Busy) -> Decision | None:
        """The decision on one COMMAND_LONG (None: not ours, nothing to answer)."""
        if self.vehicle.sysid is None or not self.for_us(msg):
            return None
        who = Requester(msg.get_srcSystem(), msg.get_srcComponent(), msg.command)
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        if not self.allowed(msg):
            return Refused(who, cmd.MAV_RESULT_DENIED, f"command from system {who.system} refused (not allowed)", MAV_SEVERITY_WARNING)
        if msg.command == self.cancel_id:
            return self.cancel(who, busy)
        if msg.command == self.homed_id:
            return self.on_homed(who, params, busy)
        if msg.command == self.start_id:
            return self.start(who, params, f"system {who.system}", busy)
        return Refused(who, cmd.MAV_RESULT_UNSUPPORTED, "")

    def start(self, who: Requester | None, params, source: str, busy: Busy) -> Decision:
        """A start request from `who` (None: the web page, companion/service/web/, which has no MAVLink
        address to ack), checked here for every caller. A refusal is also a STATUSTEXT, so a ground station
        sees a start refused to the web page too."""
        if busy.running or busy.start_pending or busy.homing_pending:
            return Refused(who, cmd.MAV_RESULT_TEMPORARILY_REJECTED, "a run is in progress; start refused", MAV_SEVERITY_WARNING)
        if busy.single_alignment:
            return Refused(who, cmd.MAV_RESULT_DENIED, "started with --once; start refused", MAV_SEVERITY_WARNING)
        parsed = cmd.parse_start(params, source)
        if isinstance(parsed, cmd.Rejection):
            return Refused(who, parsed.result, parsed.reason, logged=True)
        refusal = self.start_refusal()
        if refusal:
            return Refused(who, cmd.MAV_RESULT_DENIED, refusal)
        return StartAccepted(who, parsed)

    def cancel(self, who: Requester | None, busy: Busy) -> Decision:
        """MAV_CMD_NORTH_FINDER_CANCEL (acked), COMMAND_CANCEL or the web page's cancel (who None: no ack of
        its own)."""
        if busy.running:
            return CancelAccepted(who)
        return Refused(who, cmd.MAV_RESULT_FAILED, "cancel: no run in progress", MAV_SEVERITY_WARNING)

    def on_homed(self, who: Requester, params, busy: Busy) -> Decision:
        """param1 = 1: the operator confirms the yaw stage sits at its mark; 2: home it with its switch
        (a search move, run by the loop once the vehicle is disarmed and still); the rest 0."""
        if not all(math.isfinite(p) for p in params) or params[0] not in (HOMED_AT_MARK, HOMED_BY_SWITCH) or any(params[1:]):
            return Refused(who, cmd.MAV_RESULT_DENIED, "homed: param1 1 (at mark) or 2 (switch), rest 0")
        if busy.running or busy.homing_pending:
            return Refused(who, cmd.MAV_RESULT_TEMPORARILY_REJECTED, "a run is in progress; homing refused", MAV_SEVERITY_WARNING)
        if params[0] == HOMED_AT_MARK:
            return OperatorHomed(who, f"operator confirmation from system {who.system}")
        if busy.carrying:
            # the carry reads the turntable's z gyro at the mark: the search's turn would read as the vehicle's
            return Refused(who, cmd.MAV_RESULT_TEMPORARILY_REJECTED,
                           "homing refused: a heading is carried from the stage at its mark and the search would turn the stage "
                           "under it; start a new alignment instead", MAV_SEVERITY_WARNING)
        if not self._has_switch():
            return Refused(who, cmd.MAV_RESULT_DENIED, "no yaw home switch configured; param1 = 1")
        refusal = self.motion_refusal()
        if refusal:
            return Refused(who, cmd.MAV_RESULT_DENIED, refusal)
        return HomingAccepted(who)

    def on_cancel(self, msg, busy: Busy) -> Decision | None:
        """COMMAND_CANCEL of our start (None: not ours)."""
        if self.vehicle.sysid is None or not self.for_us(msg) or msg.command != self.start_id:
            return None
        if not self.allowed(msg):
            return Refused(None, cmd.MAV_RESULT_DENIED, f"cancel from system {msg.get_srcSystem()} refused", MAV_SEVERITY_WARNING)
        return self.cancel(None, busy)

    def motion_refusal(self) -> str:
        if not self.vehicle.link_alive(self.clock.monotonic_s()):
            return "no autopilot heartbeat"
        if self.vehicle.armed:
            return "vehicle armed: turntable must not move"
        return ""

    def start_refusal(self) -> str:
        """Why a start cannot begin now ("" when it can). An unknown stage is no reason when its switch
        can home it at the start of the run."""
        refusal = self.motion_refusal()
        if refusal:
            return refusal
        refusal = self._latitude_refusal()
        if refusal:
            return refusal
        return "" if self._has_switch() else self.stage.refusal()
