"""A simulated ground station (sysid 255) for tests and the main job: it connects to the simulated
autopilot's GCS port, sends HEARTBEAT at 1 Hz, the north-finder start and cancel commands (both
COMMAND_LONG) and parameter requests, and keeps what comes back (COMMAND_ACK, STATUSTEXT,
NAMED_VALUE_FLOAT, PARAM_VALUE; NORTH_FINDER_STATUS where a router lets it through)."""

import os
from collections import deque

from companion.service import dialect
from sim.recent import append_recent


class SimGroundStation:
    def __init__(self, url: str, target_system: int = 1, target_component: int = 191, sysid: int = 255, signing_key: bytes | None = None):
        from pymavlink import mavutil

        dialect.load()
        os.environ["MAVLINK20"] = "1"
        self.conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=190, dialect=dialect.DIALECT)
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=lambda mav, msg_id: False)
        self.mav = self.conn.mav
        self.target_system, self.target_component = target_system, target_component
        self.acks, self.texts, self.status, self.params, self.heartbeats = [], [], [], {}, []
        self.named: dict[str, deque] = {}
        self._next_hb = None

    def poll(self, now: float) -> None:
        if self._next_hb is None or now >= self._next_hb:
            self._next_hb = now + 1.0
            self.mav.heartbeat_send(6, 8, 0, 0, 4)
        while True:
            m = self.conn.recv_msg()
            if m is None:
                break
            t = m.get_type()
            if t == "COMMAND_ACK":
                append_recent(self.acks, (now, m))
            elif t == "STATUSTEXT":
                append_recent(self.texts, (now, m.severity, m.text))
            elif t == "NORTH_FINDER_STATUS":
                append_recent(self.status, (now, m))
            elif t == "NAMED_VALUE_FLOAT":
                self.named.setdefault(m.name, deque(maxlen=3600)).append((now, m.value))
            elif t == "PARAM_VALUE" and m.get_srcComponent() == self.target_component:
                self.params[m.param_id] = m.param_value
            elif t == "HEARTBEAT":
                append_recent(self.heartbeats, (now, m.get_srcSystem(), m.get_srcComponent(), m.type))

    def start(self, laps=0.0, target_sigma_deg=0.0, method=0.0, time_limit_s=0.0, p5=0.0, p6=0.0, p7=0.0, target_system=None, command=None) -> None:
        d = dialect.load()
        self.mav.command_long_send(self.target_system if target_system is None else target_system, self.target_component,
                                   d.MAV_CMD_NORTH_FINDER_START if command is None else command, 0,
                                   laps, target_sigma_deg, method, time_limit_s, p5, p6, p7)

    def cancel(self) -> None:
        """MAV_CMD_NORTH_FINDER_CANCEL in a COMMAND_LONG (crosses routers)."""
        d = dialect.load()
        self.mav.command_long_send(self.target_system, self.target_component, d.MAV_CMD_NORTH_FINDER_CANCEL, 0, 0, 0, 0, 0, 0, 0, 0)

    def homed(self, at_mark: float = 1.0) -> None:
        """MAV_CMD_NORTH_FINDER_HOMED: the operator confirms the yaw stage sits at its mark."""
        d = dialect.load()
        self.mav.command_long_send(self.target_system, self.target_component, d.MAV_CMD_NORTH_FINDER_HOMED, 0, at_mark, 0, 0, 0, 0, 0, 0)

    def command_cancel(self) -> None:
        """COMMAND_CANCEL (id 80): ArduPilot's routing drops it (not in its dialect)."""
        d = dialect.load()
        self.mav.command_cancel_send(self.target_system, self.target_component, d.MAV_CMD_NORTH_FINDER_START)

    def param_set(self, name: str, value: float, kind: int = 9) -> None:
        self.mav.param_set_send(self.target_system, self.target_component, name.encode(), value, kind)

    def param_request_list(self) -> None:
        self.mav.param_request_list_send(self.target_system, self.target_component)

    def arm(self, armed: bool) -> None:
        self.mav.command_long_send(self.target_system, 1, 400, 0, 1.0 if armed else 0.0, 0, 0, 0, 0, 0, 0)

    def close(self) -> None:
        self.conn.close()
