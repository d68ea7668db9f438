"""Fuzzing the service's MAVLink command and parameter handlers with random COMMAND_LONG, COMMAND_CANCEL,
PARAM_SET and PARAM_REQUEST_READ fields (wrong target ids, NaN/inf, out-of-range values, unknown commands
and names), decoded from real MAVLink bytes: never an exception, every command for us gets one
COMMAND_ACK with a defined MAV_RESULT, and nothing moves. NF_FUZZ_EXAMPLES sets the inputs per test."""

import math
import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from svc_support import bundle

from companion.mavlink import dialect
from companion.mavlink import enums as mavlink
from companion.service.params import PARAMS

EXAMPLES = int(os.environ.get("NF_FUZZ_EXAMPLES", "150"))
RESULTS = {v for k, v in vars(dialect.load()).items() if k.startswith("MAV_RESULT_") and k != "MAV_RESULT_ENUM_END"}
FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32), st.sampled_from([0.0, 1.0, 2.0, -1.0, 1e9, 1000.0, 0.5, 61.0]))
NAMES = st.one_of(st.sampled_from([p.name for p in PARAMS]), st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZ_0123456789", max_size=16))


class CapturingLink:
    def __init__(self, real):
        self.real = real
        self.sent = []
        self.mav = real.mav
        self.source_system = real.source_system
        self.unsigned_rejected = 0

    def send(self, msg):
        self.sent.append(msg)
        return True

    def receive(self, limit=500):
        return []

    def set_source_system(self, sysid):
        self.source_system = sysid
        self.real.set_source_system(sysid)

    def start_tlog(self, path):
        pass

    def flush_tlog(self):
        pass

    def stop_tlog(self):
        pass


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    b = bundle(tmp_path_factory.mktemp("fuzz"))
    s = b.service
    s.link = CapturingLink(b.link)
    s.pollers = ()
    d = dialect.load()
    ap = d.MAVLink(None, 1, d.MAV_COMP_ID_AUTOPILOT1)
    hb = ap.heartbeat_encode(d.MAV_TYPE_SUBMARINE, d.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, d.MAV_STATE_STANDBY)
    s._handle(_roundtrip(d, hb, 1, d.MAV_COMP_ID_AUTOPILOT1), s.clock.monotonic_s())
    yield s, d
    b.close()


def _roundtrip(d, msg, src_sys, src_comp):
    sender = d.MAVLink(None, src_sys, src_comp)
    buf = msg.pack(sender)
    parser = d.MAVLink(None, 0, 0)
    out = parser.parse_buffer(buf)
    assert out and len(out) == 1
    return out[0]


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(
    src=st.sampled_from([255, 250, 1, 7]),
    target_system=st.sampled_from([1, 0, 2, 255]),
    target_component=st.sampled_from([mavlink.MAV_COMP_ID_ONBOARD_COMPUTER, 0, mavlink.MAV_COMP_ID_AUTOPILOT1, mavlink.MAV_COMP_ID_MISSIONPLANNER]),
    command=st.one_of(st.sampled_from([mavlink.MAV_CMD_NORTH_FINDER_START, mavlink.MAVLINK_MSG_ID_COMMAND_CANCEL, mavlink.MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE,
                                       mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_USER_1, 0, 65535]), st.integers(0, 65535)),
    params=st.lists(FLOATS, min_size=7, max_size=7),
    kind=st.sampled_from(["command_long", "cancel", "param_set", "param_read", "param_list"]),
    name=NAMES,
    value=FLOATS,
    ptype=st.integers(0, 255),
    index=st.integers(-32768, 32767),
)
def test_random_commands_and_params(service, src, target_system, target_component, command, params, kind, name, value, ptype, index):
    s, d = service
    mav = d.MAVLink(None, src, mavlink.MAV_COMP_ID_MISSIONPLANNER)
    if kind == "command_long":
        msg = mav.command_long_encode(target_system, target_component, command, 0, *params)
    elif kind == "cancel":
        msg = mav.command_cancel_encode(target_system, target_component, command)
    elif kind == "param_set":
        msg = mav.param_set_encode(target_system, target_component, name.encode(), value, ptype)
    elif kind == "param_read":
        msg = mav.param_request_read_encode(target_system, target_component, name.encode(), index)
    else:
        msg = mav.param_request_list_encode(target_system, target_component)
    s.link.sent.clear()
    before = s.params
    s._handle(_roundtrip(d, msg, src, mavlink.MAV_COMP_ID_MISSIONPLANNER), s.clock.monotonic_s())
    acks = [m for m in s.link.sent if m.get_type() == "COMMAND_ACK"]
    for_us = target_system == 1 and target_component == mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
    if kind == "command_long" and for_us:
        assert len(acks) == 1 and acks[0].result in RESULTS and acks[0].command == command
        if src != 255:
            assert acks[0].result == mavlink.MAV_RESULT_DENIED
    else:
        assert not acks
    for p in PARAMS:
        v = getattr(s.params, p.field)
        assert math.isfinite(v) or p.field == "latitude_deg"
        assert p.low <= v <= p.high or (p.none and v == 0) or p.field == "latitude_deg"
    if not (kind == "param_set" and for_us and src == 255):
        assert s.params == before
    assert not s.running and s.rig.world.yaw.motor_steps == 0
    s.pending_start = None
    s.requester = None
