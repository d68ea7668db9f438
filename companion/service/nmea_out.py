"""NMEA 0183 heading out: `$--HDT` and `$--THS` for sonars, plotters and survey software, to a serial port
and/or a UDP address, at 1-10 Hz (default 5) of the service's clock (virtual time in the simulator).

THS's mode indicator says what the heading is (IEC 61162-1: A autonomous, E estimated / dead reckoning,
V not valid):

- A: the heading of an alignment the model check called `ok`, while its sigma, grown by the carry, is
  still within `autonomous_sigma_deg` (default: the live target sigma NF_TARGET_SD; with no target, the
  sigma the alignment ended with);
- E: a heading we still hold but only estimate: carried forward on the turntable's gyro past that sigma,
  held while a new alignment turns the turntable, or from a `degraded` verdict that was injected;
- V: no heading (none yet, dropped, yaw stage unknown).

A heading goes out only where a consumer that ignores the mode may use it. ArduPilot's NMEA reader
(AP_GPS_NMEA.cpp) never reads THS's mode field and takes any THS or HDT with a heading as valid yaw, and
HDT has no status field at all; so HDT is sent only in mode A, and THS with mode E or V carries an empty
heading field (ArduPilot skips an empty field and keeps no yaw from it; the mode still tells a reader that
honours it why). `send_estimated: true` puts the heading into THS with mode E, for consumers known to
honour the mode (never into HDT). An empty field is sent rather than nothing so that a THS consumer sees
the source alive and its status, as a gyro compass does while it settles.

A write that fails (a USB adapter unplugged, a network down) is reported once in the log and as a
STATUSTEXT, the sentence is dropped, and the port is reopened every REOPEN_S of service time; the service
goes on. Nothing is queued, so memory does not grow however long the output is down.
"""

import logging
import math
import socket
from dataclasses import dataclass
from typing import Callable

from companion.domain.yaml_fields import Fields

log = logging.getLogger(__name__)

SENTENCES = ("HDT", "THS")
MAX_SENTENCE_CHARS = 82
"""NMEA 0183's limit, from `$` to the `<CR><LF>` inclusive."""
MODE_AUTONOMOUS, MODE_ESTIMATED, MODE_NOT_VALID = "A", "E", "V"
RATE_RANGE_HZ = (1.0, 10.0)
DEFAULT_RATE_HZ = 5.0
"""ArduPilot drops an NMEA yaw 300 ms after the last HDT/THS (AP_GPS_NMEA.cpp): 5 Hz (200 ms) holds it with
100 ms of margin for a late sentence; 1 Hz would hold it 30 % of the time."""
ARDUPILOT_YAW_TIMEOUT_S = 0.3
REOPEN_S = 5.0
SERIAL_WRITE_TIMEOUT_S = 0.1
"""Wall time a serial write may take before it counts as failed (a port that stopped draining)."""
BITS_PER_CHAR = 10
"""8N1 framing: one start bit, 8 data bits, one stop bit."""


@dataclass(frozen=True)
class NmeaSettings:
    """`service.nmea` of the config (absent or null: no NMEA output)."""

    talker: str
    rate_hz: float
    sentences: tuple[str, ...]
    serial_port: str | None
    serial_baud: int
    udp: tuple[str, int] | None
    autonomous_sigma_deg: float | None
    send_estimated: bool = False
    """THS with mode E carries the heading (for consumers that honour the mode); False: an empty field."""


def checksum(body: str) -> str:
    """The two hex digits of NMEA's checksum: XOR of every character between `$` and `*`."""
    x = 0
    for ch in body.encode("ascii"):
        x ^= ch
    return f"{x:02X}"


def sentence(body: str) -> str:
    """`$body*hh<CR><LF>`; a body that would make it longer than 82 characters is a programming error."""
    out = f"${body}*{checksum(body)}\r\n"
    if len(out) > MAX_SENTENCE_CHARS:
        raise ValueError(f"NMEA sentence of {len(out)} characters (at most {MAX_SENTENCE_CHARS}): {out!r}")
    return out


def heading_field(heading_deg: float) -> str:
    """Degrees true, 2 decimals, in [0, 360): 359.996 is written 0.00, never 360.00."""
    text = f"{math.fmod(heading_deg, 360.0) % 360.0:.2f}"
    return "0.00" if text == "360.00" else text


def hdt(talker: str, heading_deg: float) -> str:
    return sentence(f"{talker}HDT,{heading_field(heading_deg)},T")


def ths(talker: str, heading_deg: float | None, mode: str) -> str:
    return sentence(f"{talker}THS,{'' if heading_deg is None else heading_field(heading_deg)},{mode}")


@dataclass(frozen=True)
class HeadingState:
    """The heading the service holds at one instant, as the NMEA output needs it."""

    heading_deg: float | None
    """Vehicle heading, deg true; None: no heading."""
    sigma_deg: float | None
    """Its 1-sigma now (grown by the carry)."""
    aligned_sigma_deg: float | None
    """Its 1-sigma when the alignment ended."""
    quality: str
    """The model check's verdict on the alignment it came from (ok, degraded)."""
    held: bool
    """Held while a new alignment turns the turntable (not carried by our gyro)."""
    target_sigma_deg: float | None
    """The live target sigma (NF_TARGET_SD), None when there is none."""


def mode_indicator(h: HeadingState, autonomous_sigma_deg: float | None) -> str:
    """THS's mode for the heading we hold now (module docstring); autonomous_sigma_deg None: the target
    sigma, else the sigma the alignment ended with."""
    if h.heading_deg is None or h.sigma_deg is None:
        return MODE_NOT_VALID
    limit = autonomous_sigma_deg or h.target_sigma_deg or h.aligned_sigma_deg
    if h.quality == "ok" and not h.held and limit is not None and h.sigma_deg <= limit:
        return MODE_AUTONOMOUS
    return MODE_ESTIMATED


def sentences_for(settings: NmeaSettings, heading_deg: float | None, mode: str) -> list[str]:
    """The sentences for one instant: a heading only in mode A (HDT, THS), or in THS with mode E when
    send_estimated is on; THS otherwise with an empty heading field, HDT otherwise not at all."""
    in_ths = heading_deg is not None and (mode == MODE_AUTONOMOUS or (mode == MODE_ESTIMATED and settings.send_estimated))
    out = []
    for kind in settings.sentences:
        if kind == "THS":
            out.append(ths(settings.talker, heading_deg if in_ths else None, mode))
        elif mode == MODE_AUTONOMOUS and heading_deg is not None:
            out.append(hdt(settings.talker, heading_deg))
    return out


def _udp_target(f: Fields) -> tuple[str, int] | None:
    v = f.raw("udp", None)
    if v is None:
        return None
    host, sep, port = str(v).rpartition(":")
    if not isinstance(v, str) or not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise f.error("udp", f"must be HOST:PORT (port 1..65535) or null, got {v!r}")
    return host, int(port)


def nmea_settings_from_fields(f: Fields) -> NmeaSettings:
    """Typed and checked; every error names its key (service.nmea.<key>)."""
    talker = f.text("talker", "HE")
    if len(talker) != 2 or not talker.isascii() or not talker.isalpha() or not talker.isupper():
        raise f.error("talker", f"must be two capital letters (HE: heading, north-seeking gyro), got {talker!r}")
    rate_hz = f.number("rate_hz", DEFAULT_RATE_HZ, min_value=RATE_RANGE_HZ[0], max_value=RATE_RANGE_HZ[1])
    kinds = f.raw("sentences", list(SENTENCES))
    if not isinstance(kinds, list) or not kinds or len(set(kinds)) != len(kinds) or not all(k in SENTENCES for k in kinds):
        raise f.error("sentences", f"must be a non-empty list of distinct {', '.join(SENTENCES)}, got {kinds!r}")
    serial = None if f.raw("serial", None) is None else f.section("serial")
    port = serial.text("port") if serial is not None else None
    baud = serial.integer("baud", 4800, min_value=1200) if serial is not None else 4800
    if serial is not None:
        serial.reject_unknown()
    udp = _udp_target(f)
    if port is None and udp is None:
        raise f.error("serial", "service.nmea needs serial and/or udp (or leave service.nmea out)")
    sigma = f.raw("autonomous_sigma_deg", None)
    autonomous = None if sigma is None else f.number("autonomous_sigma_deg", positive=True)
    send_estimated = f.boolean("send_estimated", False)
    settings = NmeaSettings(talker, rate_hz, tuple(kinds), port, baud, udp, autonomous, send_estimated)
    if port is not None:
        worst = sum(len(s) for s in sentences_for(settings, 359.99, MODE_AUTONOMOUS))
        need, have = worst * BITS_PER_CHAR * rate_hz, baud
        if need > have:
            raise f.error("rate_hz", f"{rate_hz:g} Hz of {'+'.join(kinds)} ({worst} characters) needs {need:.0f} bit/s, "
                                     f"more than service.nmea.serial.baud {baud} carries")
    f.reject_unknown()
    return settings


class UdpSink:
    """Datagrams to HOST:PORT (one sentence each; SO_BROADCAST on, so a broadcast address works)."""

    def __init__(self, host: str, port: int):
        self.name = f"udp {host}:{port}"
        self.host, self.port = host, port
        self.target: tuple | None = None
        self.sock: socket.socket | None = None

    @property
    def is_open(self) -> bool:
        return self.sock is not None

    def open(self) -> None:
        """Resolve the host here, once per opening, so that a send never waits for a name server."""
        self.target = socket.getaddrinfo(self.host, self.port, socket.AF_INET, socket.SOCK_DGRAM)[0][4]
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        sock.setblocking(False)
        self.sock = sock

    def write(self, data: bytes) -> None:
        if self.sock is None or self.target is None:
            raise OSError("not open")
        self.sock.sendto(data, self.target)

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None


class SerialSink:
    """A serial port through pyserial: a device (/dev/ttyUSB0) or a pyserial URL (loop://, rfc2217://...)."""

    def __init__(self, port: str, baud: int):
        self.name = f"serial {port}"
        self.port_name, self.baud = port, baud
        self.port = None

    @property
    def is_open(self) -> bool:
        return self.port is not None

    def open(self) -> None:
        import serial  # lazy: pyserial loads only when a serial NMEA port is configured

        self.port = serial.serial_for_url(self.port_name, baudrate=self.baud, write_timeout=SERIAL_WRITE_TIMEOUT_S)

    def write(self, data: bytes) -> None:
        if self.port is None:
            raise OSError("not open")
        written = self.port.write(data)
        if written is not None and written != len(data):
            raise OSError(f"wrote {written} of {len(data)} bytes")

    def close(self) -> None:
        if self.port is not None:
            try:
                self.port.close()
            except OSError:
                pass
            self.port = None


class _Output:
    """One sink with its failure state: a failure is said once, then the sink is retried every REOPEN_S."""

    def __init__(self, sink, say: Callable[[str], None]):
        self.sink, self.say = sink, say
        self.failed_since_s: float | None = None
        self.retry_at_s = 0.0
        self.sent = self.errors = 0

    def _fail(self, now: float, what: str, exc: OSError) -> None:
        self.errors += 1
        self.sink.close()
        self.retry_at_s = now + REOPEN_S
        if self.failed_since_s is None:
            self.failed_since_s = now
            log.warning("NMEA %s: %s failed: %s; sentences dropped, retrying every %g s", self.sink.name, what, exc, REOPEN_S)
            self.say(f"NMEA {self.sink.name}: {exc}; retrying")

    def send(self, now: float, lines: list[str]) -> None:
        if self.failed_since_s is not None and now < self.retry_at_s:
            return
        if not self.sink.is_open:
            try:
                self.sink.open()
            except OSError as exc:
                self._fail(now, "open", exc)
                return
        try:
            for line in lines:
                self.sink.write(line.encode("ascii"))
                self.sent += 1
        except OSError as exc:
            self._fail(now, "write", exc)
            return
        if self.failed_since_s is not None:
            log.info("NMEA %s: writing again after %.0f s", self.sink.name, now - self.failed_since_s)
            self.say(f"NMEA {self.sink.name}: writing again")
            self.failed_since_s = None


class NmeaHeadingOutput:
    """The heading as HDT/THS at rate_hz of the service clock; `state(now)` is the HeadingState then, `say`
    reports a failing or recovered sink (STATUSTEXT)."""

    def __init__(self, settings: NmeaSettings, state: Callable[[float], HeadingState], say: Callable[[str], None], sinks=None):
        self.settings, self.state = settings, state
        if sinks is None:
            sinks = []
            if settings.serial_port is not None:
                sinks.append(SerialSink(settings.serial_port, settings.serial_baud))
            if settings.udp is not None:
                sinks.append(UdpSink(*settings.udp))
        self.outputs = [_Output(s, say) for s in sinks]
        self.period_s = 1.0 / settings.rate_hz
        self._next_s: float | None = None
        self.last_mode = MODE_NOT_VALID

    def mode_and_heading(self, now: float) -> tuple[str, float | None]:
        h = self.state(now)
        return mode_indicator(h, self.settings.autonomous_sigma_deg), h.heading_deg

    def periodic(self, now: float) -> None:
        """Send when due; after a stall (a long blocking step) the schedule restarts rather than bursting."""
        if self._next_s is None:
            self._next_s = now
        if now < self._next_s:
            return
        self._next_s += self.period_s
        if now - self._next_s > self.period_s:
            self._next_s = now + self.period_s
        mode, heading = self.mode_and_heading(now)
        self.last_mode = mode
        lines = sentences_for(self.settings, heading, mode)
        for out in self.outputs:
            out.send(now, lines)

    def close(self) -> None:
        for out in self.outputs:
            out.sink.close()
