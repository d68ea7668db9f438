"""Random sequences of ground-station commands against the whole simulated service, in every state it
passes through (idle, acquiring, turning, injecting, carrying, homing, paused), with the vehicle armed,
disarmed, turned and its link dropped at random times, through the simulated ArduPilot and PX4.

test_handlers_fuzz.py sends one random message at a time to an idle service; what it cannot see is a
command that is fine when idle and wrong in another state (a HOMED 2 while injecting crashed the service
on PX4 SITL, issue 28: "injecting -> homing is not in the transition table"). Here, for every sequence:
- the service never raises (a state change outside the table raises ServiceStateError);
- every COMMAND_LONG for us that reaches the service gets exactly one final COMMAND_ACK from it (IN_PROGRESS
  ones may come first), once the vehicle is disarmed and a last cancel is sent;
- no stage moves while the service knows the vehicle is armed, nor later than MOVE_AFTER_ARM_S after the
  autopilot armed (its HEARTBEAT is 1 Hz, a move stops at its next 16-step chunk).
NF_SEQ_FUZZ_EXAMPLES sets the sequences per autopilot and switch (default 8; each takes up to a few seconds)."""

import math
import os

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from svc_support import after, bundle, serve_until

from companion.mavlink import enums as mavlink

EXAMPLES = int(os.environ.get("NF_SEQ_FUZZ_EXAMPLES", "8"))
MOVE_AFTER_ARM_S = 2.5
"""The HEARTBEAT's period (1 s), the service's poll, one 16-step chunk and a settle: what a move may take
after the autopilot armed before the service has heard it and stopped."""
FLOATS = st.one_of(st.sampled_from([0.0, 1.0, 2.0, 3.0, -1.0, 0.5, 5000.0, 1e9, math.nan, math.inf]), st.floats(-1e3, 1e3, width=32))
GOOD_START = st.tuples(st.sampled_from([0.0, 1.0, 2.0]), st.sampled_from([0.0, 1.0, 0.05]), st.sampled_from([0.0, 1.0, 2.0]),
                       st.sampled_from([0.0, 30.0, 120.0]))
BAD_START = st.lists(st.sampled_from([0.0, 1.0, 0.05, 30.0, -1.0, 5000.0, 1.5, math.nan, math.inf]), min_size=4, max_size=4)
COMMANDS = st.one_of(
    st.tuples(st.just("start"), GOOD_START),
    st.tuples(st.just("start"), GOOD_START),
    st.tuples(st.just("start"), BAD_START),
    st.tuples(st.just("cancel"), st.just(())),
    st.tuples(st.just("homed"), st.sampled_from([(1.0,), (2.0,), (0.0,), (3.0,), (math.nan,)])),
    st.tuples(st.just("homed"), st.just((2.0,))),
    st.tuples(st.just("homed"), st.just((2.0,))),
    st.tuples(st.just("command_cancel"), st.just(())),
    st.tuples(st.just("param_set"), st.tuples(st.sampled_from(["NF_MOUNT_YAW", "NF_LAPS", "NF_INJECT", "NF_AUTO", "NF_ON_DISTURB", "NF_METHOD",
                                                               "NF_TARGET_SD", "NF_TIME_LIM", "NF_LAT", "NF_NOPE"]), FLOATS)),
    st.tuples(st.just("other"), st.tuples(st.sampled_from([mavlink.MAV_CMD_USER_1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 31000]),
                                          st.lists(FLOATS, min_size=7, max_size=7))),
)
VEHICLE = st.sampled_from(["arm", "disarm", "rotate", "link_down"])
AT_S = st.one_of(st.floats(0.5, 150.0), st.floats(100.0, 300.0))
"""When an event comes (service time): a fast run ends about 110 s after its start, so the later half of the
window finds the service injecting and carrying, or in the run a second start began."""
SEQUENCES = st.tuples(
    st.tuples(st.floats(0.5, 20.0), st.tuples(st.just("start"), GOOD_START)),      # most sequences get past idle
    st.lists(st.one_of(st.tuples(AT_S, COMMANDS), st.tuples(AT_S, COMMANDS), st.tuples(AT_S, VEHICLE)), min_size=0, max_size=10),
).map(lambda first_rest: [first_rest[0], *first_rest[1]])
LAST_EVENT_S = 302.0


def _send(gcs, what, args) -> None:
    """Send one command from the ground station."""
    if what == "start":
        gcs.start(*args)
    elif what == "cancel":
        gcs.cancel()
    elif what == "homed":
        gcs.homed(*args)
    elif what == "command_cancel":
        gcs.command_cancel()
    elif what == "param_set":
        gcs.param_set(*args)
    else:
        command, params = args
        gcs.mav.command_long_send(gcs.target_system, gcs.target_component, command, 0, *params)


def _watch_commands(s):
    """Count, at the service's own link, each COMMAND_LONG for us it receives and the results of the
    COMMAND_ACKs it sends (what the autopilot's routing loses while its link is down is not the service's)."""
    received: dict[int, int] = {}
    acked: dict[int, list[int]] = {}
    link = s.link
    plain_receive, plain_send = link.receive, link.send

    def receive(*a, **k):
        out = plain_receive(*a, **k)
        for m in out:
            if m.get_type() == "COMMAND_LONG" and m.target_system == s.vehicle.sysid and m.target_component == s.settings.component_id:
                received[m.command] = received.get(m.command, 0) + 1
        return out

    def send(msg):
        if msg.get_type() == "COMMAND_ACK":
            acked.setdefault(msg.command, []).append(msg.result)
        return plain_send(msg)

    link.receive, link.send = receive, send
    return received, acked


def _vehicle_events(seq):
    events = []
    for t_s, what in seq:
        if isinstance(what, str):
            e = {"t_s": t_s, "action": what}
            if what == "rotate":
                e.update(value=20.0, duration_s=3.0)
            elif what == "link_down":
                e.update(duration_s=4.0)
            events.append(e)
    return events + [{"t_s": LAST_EVENT_S, "action": "disarm"}]


def _watch_moves(b, moves, states):
    """Record (service time, service thinks armed, autopilot armed since) at each stage move's start, and
    the service's states at each poll."""
    s, ap, world = b.service, b.autopilot, b.rig.world
    armed_since = {"t": None}

    def note(now):
        states.add(s.state)
        if ap.armed and armed_since["t"] is None:
            armed_since["t"] = now
        elif not ap.armed:
            armed_since["t"] = None

    def record():
        now = s.clock.monotonic_s()
        note(now)
        moves.append((now, s.vehicle.armed, armed_since["t"]))

    for axis in (world.roll, world.pitch, world.yaw):
        plain = axis.move

        def move(steps, plain=plain):
            record()
            return plain(steps)

        axis.move = move
    plain_turning = world.acquire_turning

    def acquire_turning(*a, **k):
        record()
        return plain_turning(*a, **k)

    world.acquire_turning = acquire_turning
    s.pollers = tuple(s.pollers) + (note,)


SWITCH = {"yaw": {"offset_steps": 40, "window_steps": 30, "repeatability_sd_steps": 0.1}}


@pytest.mark.parametrize("switch", [False, True], ids=["no-switch", "home-switch"])
@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(seq=SEQUENCES)
def test_random_command_sequences_in_every_state(tmp_path_factory, autopilot, switch, seq):
    b = bundle(tmp_path_factory.mktemp("seq"), service={"autopilot": autopilot}, simulation={"home_switches": SWITCH} if switch else None,
               autopilot={"events": _vehicle_events(seq)})
    try:
        s, gcs = b.service, b.ground_station
        received, acked = _watch_commands(s)
        for t_s, what in seq:
            if not isinstance(what, str):
                after(b, t_s, lambda now, what=what: (event(f"{what[0]} in {s.state}"), _send(gcs, *what)))
        moves: list = []
        states: set = set()
        _watch_moves(b, moves, states)
        serve_until(b, lambda s: False, max_s=LAST_EVENT_S + 1.0)
        after(b, 0.5, lambda now: _send(gcs, "cancel", ()))
        serve_until(b, lambda s: False, max_s=1.0)
        serve_until(b, lambda s: not s.running and s.pending_start is None and s.pending_homing is None, max_s=900.0)
        serve_until(b, lambda s: False, max_s=3.0)
        assert not s.running and s.pending_start is None and s.pending_homing is None
        finals = {c: sum(1 for r in results if r != mavlink.MAV_RESULT_IN_PROGRESS) for c, results in acked.items()}
        for state in states:
            event(f"state {state}")        # coverage: pytest --hypothesis-show-statistics
        for c, results in acked.items():
            for r in results:
                event(f"ack {c} {r}")
        assert finals == received, f"final acks {finals} for the commands the service received {received}"
        for t, service_armed, armed_since in moves:
            assert not service_armed, f"a stage moved at t = {t:.2f} s while the service knew the vehicle was armed"
            assert armed_since is None or t - armed_since <= MOVE_AFTER_ARM_S, \
                f"a stage moved at t = {t:.2f} s, {t - armed_since:.2f} s after the vehicle armed"
    finally:
        b.close()
