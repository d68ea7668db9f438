"""A MAVLink 2 connection through pymavlink with our dialect, optional signing, a telemetry log, and
recovery from I/O errors (the run in progress is never lost to a link problem).

Pacing (`set_pacing`): a router that forwards through a small buffer loses a burst. PX4 passes a message
from one of its links to another through a buffer of two messages per link that the other link empties
one message per pass of its loop (mavlink_main.cpp: Mavlink::pass_message, `_message_buffer` allocated
for 2 * sizeof(mavlink_message_t), popped once per pass): what we send within one pass beyond that is
dropped. With pacing on, send() queues and one sender thread writes the queue out at most one message
per `spacing_s` (wall time), in order; close() writes out what is queued first. Off (0) by default:
send() writes at once, as before.

Connection strings are pymavlink's: `udpin:HOST:PORT`, `udpout:HOST:PORT`, `tcp:HOST:PORT`,
`/dev/ttyAMA0` (with `baud`), ... For TCP and serial pymavlink's autoreconnect is on; on any OSError
the link is closed and reopened after `reopen_backoff_s`, while the service goes on.
"""

import collections
import logging
import os
import socket
import struct
import sys
import threading
import time
from typing import Any, BinaryIO

from companion.mavlink import dialect

log = logging.getLogger(__name__)

PACED_QUEUE_MAX = 500
"""Messages waiting for the paced sender at most (5 s at 10 ms spacing); beyond, the newest is dropped
and counted (`paced_dropped`): a link that cannot keep up must not grow without bound."""
CLOSE_DRAIN_S = 3.0
"""close() waits at most this long (wall time) for the paced queue to be written out."""


class MavlinkLink:
    def __init__(self, url: str, source_system: int, source_component: int, signing_key: bytes | None = None, baud: int = 115200,
                 reopen_backoff_s: float = 2.0, clock=None):
        dialect.load()
        os.environ["MAVLINK20"] = "1"
        os.environ.setdefault("MAVLINK_DIALECT", dialect.DIALECT)  # mavutil's import-time default, else its 'all' (6 MB)
        self.url = url
        self.baud = baud
        self.source_system = source_system
        self.source_component = source_component
        self.signing_key = signing_key
        self.reopen_backoff_s = reopen_backoff_s
        self.clock = clock
        self.conn: Any = None  # pymavlink's mavfile (untyped), opened by _open()
        self.down_since_s: float | None = None
        self.errors = 0
        self.unsigned_rejected = 0
        self._tlog: BinaryIO | None = None
        self._io = threading.RLock()
        """Held around every use of the connection and the tlog: the paced sender writes from its own thread."""
        self.spacing_s = 0.0
        self.paced_sent = 0
        self.paced_dropped = 0
        self._queue: collections.deque = collections.deque()
        self._wake = threading.Condition(threading.Lock())
        self._sender: threading.Thread | None = None
        self._closing = False
        self._open()

    def _open(self) -> None:
        if "pymavlink.mavutil" not in sys.modules:
            # mavutil imports the MAVLink 1 'all' dialect for pyinstaller only, ignoring an ImportError:
            # 4 MB a MAVLink 2 service never uses (None in sys.modules makes that import fail).
            sys.modules.setdefault("pymavlink.dialects.v10.all", None)  # type: ignore[arg-type]  # None is the import system's "cannot import" mark; typeshed types the values as modules only
        from pymavlink import mavutil  # lazy: only after the guard above

        self.conn = mavutil.mavlink_connection(self.url, baud=self.baud, source_system=self.source_system,
                                               source_component=self.source_component, dialect=dialect.DIALECT, autoreconnect=True)
        if self.signing_key is not None:
            def refuse_unsigned(mav, msg_id):
                self.unsigned_rejected += 1
                return False

            self.conn.setup_signing(self.signing_key, sign_outgoing=True, allow_unsigned_callback=refuse_unsigned)
        self.down_since_s = None

    @property
    def mav(self):
        return self.conn.mav

    @property
    def bound_port(self) -> int | None:
        port: Any = getattr(self.conn, "port", None)
        try:
            return port.getsockname()[1]
        except (AttributeError, OSError):
            return None

    def set_source_system(self, sysid: int) -> None:
        self.source_system = sysid
        self.conn.mav.srcSystem = sysid

    def set_pacing(self, spacing_s: float) -> None:
        """Write at most one message per spacing_s (wall time) from a sender thread; 0 writes at once."""
        if not spacing_s >= 0.0:
            raise ValueError(f"pacing: a spacing of {spacing_s!r} s")
        self.spacing_s = float(spacing_s)
        if self.spacing_s > 0.0 and self._sender is None:
            self._sender = threading.Thread(target=self._send_paced, name="mavlink-paced-sender", daemon=True)
            self._sender.start()

    @property
    def queued(self) -> int:
        """Messages waiting for the paced sender."""
        return len(self._queue)

    def _send_paced(self) -> None:
        next_s = time.monotonic()
        while True:
            with self._wake:
                while not self._queue and not self._closing:
                    self._wake.wait()
                if not self._queue:
                    return
                msg = self._queue.popleft()
            delay = next_s - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self._write(msg)
            self.paced_sent += 1
            next_s = max(next_s, time.monotonic()) + self.spacing_s

    def _failed(self, exc: OSError) -> None:
        self.errors += 1
        now = self.clock.monotonic_s() if self.clock is not None else 0.0
        if self.down_since_s is None:
            log.warning("MAVLink %s: %s; will reopen", self.url, exc)
            self.down_since_s = now
        elif now - self.down_since_s >= self.reopen_backoff_s:
            try:
                self.conn.close()
            except OSError:
                pass
            try:
                self._open()
                log.info("MAVLink %s reopened", self.url)
            except OSError as again:
                log.warning("MAVLink %s: reopen failed: %s", self.url, again)
                self.down_since_s = now

    def start_tlog(self, path) -> None:
        """Log every message received and sent to `path` in pymavlink's .tlog format (8-byte big-endian
        microseconds since the Unix epoch, then the raw MAVLink packet), readable by MAVExplorer and
        mavutil.mavlink_connection(path)."""
        with self._io:
            self.stop_tlog()
            self._tlog = open(path, "ab")

    def flush_tlog(self) -> None:
        """Hand the buffered tlog to the OS (the status reporter does so once a second of service time), so a
        reader, or a crash, loses at most that second."""
        with self._io:
            if self._tlog is not None:
                self._tlog.flush()

    def stop_tlog(self) -> None:
        with self._io:
            if self._tlog is not None:
                self._tlog.flush()
                os.fsync(self._tlog.fileno())
                self._tlog.close()
                self._tlog = None

    def _log(self, msg) -> None:
        with self._io:
            if self._tlog is not None:
                buf = msg.get_msgbuf()
                if buf:
                    self._tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + bytes(buf))

    def receive(self, limit: int = 500) -> list:
        """Every message waiting now (non-blocking), bad data dropped."""
        out = []
        try:
            for _ in range(limit):
                with self._io:
                    msg = self.conn.recv_msg()
                if msg is None:
                    break
                if msg.get_type() == "BAD_DATA":
                    continue
                self._log(msg)
                out.append(msg)
        except OSError as exc:
            with self._io:
                self._failed(exc)
        return out

    def send(self, msg) -> bool:
        """Write msg now, or with pacing on queue it for the sender (True: written or queued)."""
        if self._sender is None:
            return self._write(msg)
        with self._wake:
            if len(self._queue) >= PACED_QUEUE_MAX:
                self.paced_dropped += 1
                if self.paced_dropped == 1:
                    log.warning("MAVLink %s: paced queue full (%d); dropping messages", self.url, PACED_QUEUE_MAX)
                return False
            self._queue.append(msg)
            self._wake.notify()
        return True

    def _write(self, msg) -> bool:
        with self._io:
            try:
                self.conn.mav.send(msg)
                self._log(msg)
                return True
            except OSError as exc:
                self._failed(exc)
                return False

    def _stop_sender(self, timeout_s: float) -> None:
        """Write out the paced queue (at most timeout_s) and end the sender thread."""
        sender = self._sender
        if sender is None:
            return
        with self._wake:
            self._closing = True
            self._wake.notify()
        sender.join(timeout_s)
        self._sender = None

    def close(self, linger_s: float = 0.5, hold_s: float = 0.5) -> None:
        """Close the link so that what was sent last arrives. A peer may drop bytes it has received but not
        yet parsed when the connection goes: on ArduSub SITL the service's last STATUSTEXT ("NF: stopped;
        autopilot yaw now unaided") reached the ground station in 1 of 8 trials when the socket was
        half-closed at once (tests/sitl/close_repro.py), because ArduPilot closes its end on our FIN and
        discards what it had not yet routed; a socket closed with unread input sends a reset, which loses
        more. So a TCP link is first held open for hold_s, reading and discarding what comes in, for the peer
        to take what we sent; then half-closed and read until the peer closes too, for at most linger_s
        (wall time both). With pacing on, what is queued is written out first (CLOSE_DRAIN_S at most)."""
        self._stop_sender(CLOSE_DRAIN_S)
        self.stop_tlog()
        sock = getattr(self.conn, "port", None)
        if isinstance(sock, socket.socket) and sock.type == socket.SOCK_STREAM:
            self._drain(sock, hold_s)
            try:
                sock.shutdown(socket.SHUT_WR)
            except OSError:
                pass
            else:
                self._drain(sock, linger_s)
        try:
            self.conn.close()
        except OSError:
            pass

    @staticmethod
    def _drain(sock: socket.socket, duration_s: float) -> None:
        """Read and discard for duration_s, or until the peer closes or the socket fails."""
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            try:
                if not sock.recv(65536):
                    return
            except BlockingIOError:
                time.sleep(0.01)
            except OSError:
                return
