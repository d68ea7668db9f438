"""NMEA 0183 heading out (companion/service/nmea_out.py): what we send parses with pynmea2 (checksums
included), over real UDP on loopback and through a pty and pyserial's loop:// URL; the config is checked
key by key; THS's mode indicator goes V -> A -> E in virtual time on the simulated service; a failing
serial port is reported once and retried, never raised into the service."""

import os
import select
import socket

import pynmea2
import pytest
from svc_support import after, bundle, serve_until

from companion.domain.exceptions import ConfigError
from companion.domain.yaml_fields import Fields
from companion.service import nmea_out
from companion.service.nmea_out import HeadingState, NmeaHeadingOutput, NmeaSettings, hdt, mode_indicator, nmea_settings_from_fields, ths


class THS(pynmea2.TalkerSentence):
    """pynmea2 1.19 knows HDT but not THS: the sentence's two fields (IEC 61162-1), so that pynmea2's own
    parser (checksum, talker, fields) reads ours."""

    fields = (("True heading", "heading", float), ("Mode indicator", "mode"))


def parse(line: str):
    assert line.endswith("\r\n") and len(line) <= 82, line
    return pynmea2.parse(line.strip(), check=True)


@pytest.mark.parametrize("heading", [0.0, 0.004, 101.254, 359.994, 359.996, 720.5, -0.5])
def test_sentences_parse_with_pynmea2_and_carry_the_heading(heading):
    expected = round(heading % 360.0, 2) % 360.0
    m = parse(hdt("HE", heading))
    assert isinstance(m, pynmea2.HDT) and m.talker == "HE" and m.hdg_true == "T"
    assert abs(float(m.heading) - expected) < 1e-9 and 0.0 <= float(m.heading) < 360.0
    for mode in "AE":
        t = parse(ths("GP", heading, mode))
        assert isinstance(t, THS) and t.talker == "GP" and t.mode == mode and abs(t.heading - expected) < 1e-9
    v = parse(ths("HE", None, "V"))
    assert v.heading is None and v.mode == "V"


def test_a_wrong_checksum_is_what_pynmea2_refuses():
    good = hdt("HE", 123.45).strip()
    bad = good[:-2] + ("00" if good[-2:] != "00" else "01")
    with pytest.raises(pynmea2.ChecksumError):
        pynmea2.parse(bad, check=True)


def settings(**kw) -> NmeaSettings:
    return nmea_settings_from_fields(Fields(kw, "cfg.yaml", "service.nmea"))


@pytest.mark.parametrize("section, key", [
    ({"talker": "he", "udp": "127.0.0.1:10110"}, "service.nmea.talker"),
    ({"talker": "HEX", "udp": "127.0.0.1:10110"}, "service.nmea.talker"),
    ({"rate_hz": 11, "udp": "127.0.0.1:10110"}, "service.nmea.rate_hz"),
    ({"rate_hz": 0.5, "udp": "127.0.0.1:10110"}, "service.nmea.rate_hz"),
    ({"sentences": ["GGA"], "udp": "127.0.0.1:10110"}, "service.nmea.sentences"),
    ({"sentences": [], "udp": "127.0.0.1:10110"}, "service.nmea.sentences"),
    ({"udp": "10110"}, "service.nmea.udp"),
    ({"udp": "host:99999"}, "service.nmea.udp"),
    ({}, "service.nmea.serial"),
    ({"serial": {"baud": 4800}}, "service.nmea.serial.port"),
    ({"serial": {"port": "/dev/ttyUSB0", "baud": 2400}, "rate_hz": 10}, "service.nmea.rate_hz"),
    ({"serial": {"port": "/dev/ttyUSB0", "speed": 4800}}, "service.nmea.serial.speed"),
    ({"udp": "127.0.0.1:10110", "autonomous_sigma_deg": -1}, "service.nmea.autonomous_sigma_deg"),
    ({"udp": "127.0.0.1:10110", "rate": 2}, "service.nmea.rate"),
    ({"udp": "127.0.0.1:10110", "send_estimated": "yes"}, "service.nmea.send_estimated"),
])
def test_bad_settings_name_their_key(section, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        settings(**section)


def test_good_settings_and_the_serial_budget():
    s = settings(serial={"port": "/dev/ttyUSB0", "baud": 4800}, udp="192.168.2.255:10110", rate_hz=5, talker="HC")
    assert s.serial_port == "/dev/ttyUSB0" and s.udp == ("192.168.2.255", 10110) and s.sentences == ("HDT", "THS") and s.talker == "HC"
    assert settings(serial={"port": "loop://", "baud": 9600}, rate_hz=10).rate_hz == 10.0


def state(heading=101.0, sigma=0.5, aligned=0.4, quality="ok", held=False, target=1.0) -> HeadingState:
    return HeadingState(heading, sigma, aligned, quality, held, target)


def test_the_mode_indicator_rules():
    assert mode_indicator(state(), None) == "A"
    assert mode_indicator(state(sigma=1.2), None) == "E"                 # carried past the target sigma
    assert mode_indicator(state(sigma=1.2), 2.0) == "A"                  # ... within the configured one
    assert mode_indicator(state(held=True), None) == "E"                 # held while a new alignment turns
    assert mode_indicator(state(quality="degraded"), None) == "E"        # injected although degraded
    assert mode_indicator(state(target=None, sigma=0.4), None) == "A"    # no target: the aligned sigma
    assert mode_indicator(state(target=None, sigma=0.41), None) == "E"
    assert mode_indicator(state(heading=None, sigma=None), None) == "V"


def ardupilot_yaw(line: str) -> float | None:
    """What ArduPilot's NMEA reader takes from one sentence (AP_GPS_NMEA.cpp, master of 2026-03-21): HDT's
    or THS's first field as yaw unless it is empty; THS's mode field is never read."""
    body = line.strip()[1:].split("*")[0].split(",")
    if body[0][2:] in ("HDT", "THS") and body[1]:
        return float(body[1])
    return None


@pytest.mark.parametrize("send_estimated", [False, True])
def test_a_heading_goes_out_only_where_a_consumer_ignoring_the_mode_may_use_it(send_estimated):
    s = settings(udp="127.0.0.1:9", send_estimated=send_estimated)
    assert nmea_out.sentences_for(s, 101.25, "A") == [hdt("HE", 101.25), ths("HE", 101.25, "A")]
    assert nmea_out.sentences_for(s, None, "V") == [ths("HE", None, "V")]
    estimated = nmea_out.sentences_for(s, 101.25, "E")
    assert estimated == [ths("HE", 101.25 if send_estimated else None, "E")]      # never an HDT without A
    for h in (state(), state(sigma=1.2), state(held=True), state(quality="degraded"), state(heading=None, sigma=None)):
        mode = mode_indicator(h, None)
        yaws = [ardupilot_yaw(x) for x in nmea_out.sentences_for(settings(udp="127.0.0.1:9"), h.heading_deg, mode)]
        assert (yaws == [101.0, 101.0]) if mode == "A" else (yaws == [None]), (h, mode, yaws)


def test_the_default_rate_holds_ardupilots_yaw():
    """ArduPilot drops the NMEA yaw 300 ms after the last yaw sentence: by default (5 Hz) every gap between
    two headings on the service clock is the 0.2 s period, or one 50 ms poll more (a send lands on the next
    poll), never the 0.3 s."""
    s = settings(udp="127.0.0.1:9")
    assert s.rate_hz == nmea_out.DEFAULT_RATE_HZ == 5.0 and not s.send_estimated
    sink = Recorder()
    out = NmeaHeadingOutput(s, lambda now: state(), lambda text: None, sinks=[sink])
    times = []
    for i in range(200):
        n = len(sink.lines)
        out.periodic(i * 0.05)
        if len(sink.lines) > n:
            times.append(i * 0.05)
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert len(times) == 50 and min(gaps) > 0.2 - 0.05 - 1e-9 and max(gaps) < 0.2 + 0.05 + 1e-9 < nmea_out.ARDUPILOT_YAW_TIMEOUT_S


class Recorder:
    """A sink that keeps what it is given (and can be made to fail)."""

    name = "recorder"

    def __init__(self, fail_writes=0):
        self.lines, self.fail_writes, self.opened = [], fail_writes, 0
        self.is_open = False

    def open(self):
        self.opened += 1
        self.is_open = True

    def write(self, data):
        if self.fail_writes:
            self.fail_writes -= 1
            raise OSError("device unplugged")
        self.lines.append(data.decode())

    def close(self):
        self.is_open = False


def drive(out, t0, t1, dt=0.05):
    n = int(round((t1 - t0) / dt))
    for i in range(n):
        out.periodic(t0 + i * dt)


def test_rate_on_the_service_clock_and_no_burst_after_a_stall():
    sink = Recorder()
    out = NmeaHeadingOutput(settings(udp="127.0.0.1:9", rate_hz=4), lambda now: state(), lambda text: None, sinks=[sink])
    drive(out, 0.0, 10.0)
    assert len([x for x in sink.lines if "THS" in x]) == 40
    out.periodic(100.0)                       # a 90 s stall: one send, then the schedule goes on from there
    drive(out, 100.05, 101.0)
    assert len([x for x in sink.lines if "THS" in x]) == 40 + 4


def test_a_failing_sink_is_said_once_dropped_and_retried_never_raised():
    sink, said = Recorder(fail_writes=3), []
    out = NmeaHeadingOutput(settings(udp="127.0.0.1:9", rate_hz=10), lambda now: state(), said.append, sinks=[sink])
    drive(out, 0.0, 4.9)
    assert said == ["NMEA recorder: device unplugged; retrying"] and sink.lines == []
    drive(out, 4.9, 20.0)                    # retried at 5 s (fails), 10 s (fails), 15 s: writes again
    assert said[-1] == "NMEA recorder: writing again" and len(said) == 2
    assert out.outputs[0].errors == 3 and sink.lines and sink.lines[0].startswith("$HEHDT")
    assert len(sink.lines) == 2 * 50         # 15.0 .. 19.9 s at 10 Hz, both sentences


def _read_available(fd, timeout_s=1.0) -> str:
    out = b""
    while select.select([fd], [], [], timeout_s)[0]:
        chunk = os.read(fd, 4096)
        if not chunk:
            break
        out += chunk
        timeout_s = 0.2
    return out.decode("ascii")


def test_through_a_pty_the_serial_port_carries_sentences_pynmea2_reads():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    out = NmeaHeadingOutput(settings(serial={"port": path, "baud": 38400}, rate_hz=5), lambda now: state(heading=271.5), lambda text: None)
    try:
        drive(out, 0.0, 2.0)
        lines = [x + "\r\n" for x in _read_available(master).split("\r\n") if x]
        msgs = [parse(x) for x in lines]
        assert [type(m).__name__ for m in msgs] == ["HDT", "THS"] * 10
        assert all(abs(float(m.heading) - 271.5) < 1e-9 for m in msgs) and all(m.mode == "A" for m in msgs if isinstance(m, THS))
    finally:
        out.close()
        os.close(slave)
        os.close(master)


def test_a_serial_write_error_is_reported_and_the_output_goes_on():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    said = []
    out = NmeaHeadingOutput(settings(serial={"port": path, "baud": 38400}, rate_hz=5), lambda now: state(), said.append)
    try:
        drive(out, 0.0, 1.0)
        assert _read_available(master).count("THS") == 5
        os.close(master)                     # the other end goes away: writes fail with EIO
        os.close(slave)
        drive(out, 1.0, 30.0)                # no exception; said once, retried every 5 s
        o = out.outputs[0]
        assert len(said) == 1 and said[0].startswith(f"NMEA serial {path}: ") and said[0].endswith("; retrying")
        assert o.errors >= 5 and o.failed_since_s is not None
    finally:
        out.close()


def test_loop_url():
    out = NmeaHeadingOutput(settings(serial={"port": "loop://", "baud": 9600}, sentences=["THS"], rate_hz=2), lambda now: state(sigma=3.0),
                            lambda text: None)
    try:
        drive(out, 0.0, 1.5)
        port = out.outputs[0].sink.port
        text = port.read(port.in_waiting).decode("ascii")
        msgs = [parse(x + "\r\n") for x in text.split("\r\n") if x]
        assert [(type(m).__name__, m.mode) for m in msgs] == [("THS", "E")] * 3
    finally:
        out.close()


def test_the_service_sends_v_then_a_then_e_over_udp_in_virtual_time(tmp_path):
    """The simulated service with a 30 deg target (one lap suffices) and a gyro whose bias instability makes
    the carried sigma pass the target in minutes: THS says V before the heading, A after the ok verdict, E
    once the carry has grown the sigma past the target; a heading only with A (HDT and THS), THS with an
    empty heading field otherwise, both at 2 Hz."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.setblocking(False)
    port = rx.getsockname()[1]
    b = bundle(tmp_path, procedure={"target_sigma_deg": 30.0},
               service={"nmea": {"udp": f"127.0.0.1:{port}", "rate_hz": 2},
                        "carry": {"bias_instability_dps": 0.05, "white_noise_deg_rts": 2.5e-3, "rate_random_walk_dps_rts": 8.0e-6}})
    got = []

    def drain(now):
        while True:
            try:
                data = rx.recv(200)
            except BlockingIOError:
                return
            got.append((now, parse(data.decode("ascii"))))

    b.service.pollers = tuple(b.service.pollers) + (drain,)
    try:
        after(b, 3.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda s: bool(s.outcomes), max_s=600.0)
        out = b.service.outcomes[-1]
        assert out.ok and out.result.quality == "ok" and out.sigma_deg < 30.0
        t_end = b.service.clock.monotonic_s()
        serve_until(b, lambda s: False, max_s=900.0)
        modes = [(t, m.mode) for t, m in got if isinstance(m, THS)]
        firsts = [modes[0][1]] + [m for (_, p), (_, m) in zip(modes, modes[1:]) if m != p]
        assert firsts == ["V", "A", "E"], firsts
        assert all((m.heading is not None) == (m.mode == "A") for _, m in got if isinstance(m, THS))
        assert all(t < t_end + 1.0 for t, m in modes if m == "V")
        assert not any(isinstance(m, pynmea2.HDT) for t, m in got if t < modes[[x[1] for x in modes].index("A")][0] - 0.6)
        last_hdt = [m for _, m in got if isinstance(m, pynmea2.HDT)][-1]
        last_a = [m for _, m in got if isinstance(m, THS) and m.mode == "A"][-1]
        assert abs(float(last_hdt.heading) - last_a.heading) < 1e-9      # HDT stops with the last A
        last = [m for _, m in got if isinstance(m, THS)][-1]
        assert last.mode == "E" and last.heading is None and b.service.carried.heading_deg() is not None
        t_e = next(t for t, m in modes if m == "E")
        sigma_at_e = b.service.injector.carried.sigma_deg(t_e, b.service.settings.carry)
        assert 30.0 <= sigma_at_e < 30.5                     # E from the first sentence past the target
        span = modes[-1][0] - modes[0][0]
        assert abs(len(modes) - 2 * span) <= 3               # 2 Hz of service time
        assert b.service.nmea.outputs[0].errors == 0 and nmea_out.MODE_AUTONOMOUS == "A"
    finally:
        b.close()
        rx.close()


def test_null_outputs_are_the_same_as_absent_ones():
    assert settings(serial=None, udp="127.0.0.1:10110").serial_port is None
    with pytest.raises(ConfigError, match=r"service\.nmea\.serial"):
        settings(serial=None, udp=None)


def test_an_unresolvable_udp_host_is_a_reported_failure_not_a_crash():
    said = []
    out = NmeaHeadingOutput(settings(udp="no-such-host.invalid:10110"), lambda now: state(), said.append)
    drive(out, 0.0, 3.0)
    assert len(said) == 1 and said[0].startswith("NMEA udp no-such-host.invalid:10110: ") and out.outputs[0].errors == 1
    out.close()


def test_the_commented_example_in_the_shipped_configs_loads_when_uncommented(tmp_path):
    from companion.app.config import load_config
    from companion.domain.shipped import shipped_config_dir

    for name in ("sim.yaml", "pi.yaml"):
        lines = (shipped_config_dir() / name).read_text().splitlines()
        start = lines.index(next(x for x in lines if x.startswith("  # nmea:")))
        block = [lines[start]] + [x for x in lines[start + 1:] if x.startswith("  #   ")][: len(lines)]
        end = start + len(block)
        assert all(x.startswith("  #   ") for x in lines[start + 1:end])
        text = "\n".join(lines[:start] + [x.replace("  # ", "  ", 1) for x in block] + lines[end:]) + "\n"
        path = tmp_path / name
        path.write_text(text)
        s = load_config(path).service.nmea
        assert s is not None and s.talker == "HE" and s.serial_port == "/dev/ttyUSB0" and s.udp == ("192.168.2.255", 10110), name


def test_a_serial_port_lost_mid_run_does_not_stop_the_service(tmp_path):
    """The pty's far end closes 20 s into a run: the ground station reads one WARNING naming the port, the
    alignment ends with its heading, and the output keeps retrying."""
    from companion.mavlink import enums as mavlink

    master, slave = os.openpty()
    path = os.ttyname(slave)
    b = bundle(tmp_path, service={"nmea": {"serial": {"port": path, "baud": 38400}, "rate_hz": 5}})
    try:
        after(b, 3.0, lambda now: b.ground_station.start(laps=1))
        after(b, 20.0, lambda now: (os.close(master), os.close(slave)))
        serve_until(b, lambda s: bool(s.outcomes), max_s=600.0)
        serve_until(b, lambda s: False, max_s=30.0)
        assert b.service.outcomes[-1].ok
        said = [(sev, t) for _, sev, t in b.ground_station.texts if t.startswith(f"NF: NMEA serial {path}: ")]
        assert len(said) == 1 and said[0][0] == mavlink.MAV_SEVERITY_WARNING and said[0][1].endswith("; retrying")
        assert b.service.nmea.outputs[0].errors >= 2 and b.service.nmea.outputs[0].sent > 0
    finally:
        b.close()
