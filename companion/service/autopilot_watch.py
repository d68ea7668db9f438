"""The autopilot as the service sees it: found (its HEARTBEAT gives our system id), lost and back, rebooted,
and whether the parameters injection needs are set (setup-autopilot sets them; a wrong one is reported).
"""

from pymavlink.dialects.v20.common import MAV_SEVERITY_WARNING

from companion.mavlink.param_wire import from_wire
from companion.service.autopilots import Autopilot


class AutopilotWatch:
    def __init__(self, settings, autopilot: Autopilot, link, vehicle, injector, say, note):
        """autopilot: its strategy (autopilots.py); say(severity, text): a STATUSTEXT; note(text): an event for the log."""
        self.settings, self.strategy, self.link, self.vehicle, self.injector, self.say, self.note = (
            settings, autopilot, link, vehicle, injector, say, note)
        self.found = False
        self.param_problems: dict[str, float] = {}
        self._last_alive = False
        self._heard_before = False
        self._reboot_handled = 0

    def on_message(self, msg) -> None:
        v = self.vehicle
        t = msg.get_type()
        if t == "HEARTBEAT" and v.sysid is not None and not self.found:
            self.found = True
            self.link.set_source_system(v.sysid)
            self.note(f"autopilot found: system {v.sysid}, component {v.compid}; we are {v.sysid}/{self.settings.component_id}")
            self.request_params()
        if t == "PARAM_VALUE" and msg.get_srcSystem() == v.sysid and msg.get_srcComponent() == v.compid:
            self._check_param(msg.param_id, from_wire(msg.param_value, msg.param_type, self.strategy.params_bytewise))

    def request_params(self) -> None:
        v = self.vehicle
        for w in self.strategy.wanted:
            self.link.send(self.link.mav.param_request_read_encode(v.sysid, v.compid, w.name.encode(), -1))

    def _check_param(self, name: str, value: float) -> None:
        for w in self.strategy.wanted:
            if w.name == name and not w.ok(value):
                self.param_problems[name] = value
                self.say(MAV_SEVERITY_WARNING, f"NF: {name}={value:g}, needs {w.value:g}")
            elif w.name == name:
                self.param_problems.pop(name, None)

    def periodic(self, now: float) -> None:
        alive = self.vehicle.link_alive(now)
        if alive and not self._last_alive:
            if self._heard_before:
                self.note("autopilot link back")
            self._heard_before = True
        if not alive and self._last_alive:
            self.note("autopilot heartbeat lost")
        if self.vehicle.reboots != self._reboot_handled:
            self._reboot_handled = self.vehicle.reboots
            self.injector.autopilot_rebooted(now)
            self.request_params()
            self.note("autopilot rebooted: parameters re-checked; injection goes on and its EKF takes our yaw again")
        self._last_alive = alive
