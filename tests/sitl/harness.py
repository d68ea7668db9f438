"""ArduSub SITL on loopback with a router and a ground station, for acceptance runs of the service.

Topology (../shared/sitl/README.md): SITL's SERIAL0 tcp:127.0.0.1:5760 to the service, SERIAL1 5762 to
an observer (pymavlink: ATTITUDE, SIMSTATE, STATUSTEXT, NAMED_VALUE_FLOAT), SERIAL2 5763 to MAVProxy,
which forwards to udp:127.0.0.1:14552 where the ground station (pymavlink, system 255) sends start,
cancel and PARAM_SET and reads what comes back. Everything binds 127.0.0.1.

Environment: NF_ARDUSUB (the ardusub binary, required), NF_ARDUSUB_DEFAULTS (its sub.parm; default:
Tools/autotest/default_params/sub.parm of the tree the binary was built in), NF_MAVPROXY (mavproxy.py;
default: the one on PATH).
"""

import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from companion.mavlink import enums as mavlink
from sim.ground_station import StatustextChunks

SERVICE_PORT, OBSERVER_PORT, MAVPROXY_PORT, GCS_UDP_PORT = 5760, 5762, 5763, 14552
HOME = "35.26,139.73,0,0"


def ardusub_binary() -> Path | None:
    b = os.environ.get("NF_ARDUSUB")
    return Path(b) if b else None


def _defaults(binary: Path) -> Path:
    d = os.environ.get("NF_ARDUSUB_DEFAULTS")
    return Path(d) if d else binary.resolve().parents[3] / "Tools" / "autotest" / "default_params" / "sub.parm"


def _wait_port(port: int, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {timeout_s:g} s")


class Sitl:
    """One ArduSub SITL process in `workdir`; restart() keeps its parameters (eeprom.bin)."""

    def __init__(self, workdir: Path):
        self.binary = ardusub_binary()
        if self.binary is None or not self.binary.is_file():
            raise FileNotFoundError("NF_ARDUSUB must point at an ardusub SITL binary")
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.proc = None

    def start(self, wipe: bool) -> None:
        args = [str(self.binary), "--model", "vectored", "--home", HOME, "--defaults", str(_defaults(self.binary)), "-I0"]
        if wipe:
            args.append("-w")
        log = open(self.workdir / "sitl.log", "ab")
        self.proc = subprocess.Popen(args, cwd=self.workdir, stdout=log, stderr=subprocess.STDOUT)
        _wait_port(SERVICE_PORT, 30.0)

    def stop(self) -> None:
        if self.proc is not None:
            stop_process(self.proc, timeout_s=10.0)
        self.proc = None

    def restart(self) -> None:
        self.stop()
        time.sleep(1.0)
        self.start(wipe=False)


@dataclass
class Seen:
    attitude: list = field(default_factory=list)     # (wall s, yaw deg [0, 360), yawspeed deg/s)
    simstate: list = field(default_factory=list)     # (wall s, yaw deg)
    texts: list = field(default_factory=list)        # (wall s, src system, src component, text), long ones joined
    text_chunks: int = 0                             # STATUSTEXT chunks of long texts received
    named: dict = field(default_factory=dict)        # name -> [(wall s, value)]
    acks: list = field(default_factory=list)         # (wall s, command, result, progress, param2)
    raw_gyro_z: list = field(default_factory=list)   # (wall s, mrad/s)
    nf_status: int = 0                               # NORTH_FINDER_STATUS messages received
    params: list = field(default_factory=list)       # (wall s, src component, param_id, param_index, param_count)


class Listener:
    """A pymavlink connection read on a thread into a Seen; send() from any thread."""

    def __init__(self, url: str, source_system: int, source_component: int, heartbeat: bool):
        from pymavlink import mavutil

        from companion.mavlink import dialect

        dialect.load()
        os.environ["MAVLINK20"] = "1"
        self.conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component, dialect=dialect.DIALECT)
        self.mav = self.conn.mav
        self.seen = Seen()
        self._chunks = StatustextChunks()
        self.heartbeat = heartbeat
        self._lock = threading.Lock()
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def send(self, msg) -> None:
        with self._lock:
            self.conn.mav.send(msg)

    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop:
            now = time.time()
            if self.heartbeat and now >= next_hb:
                next_hb = now + 1.0
                self.send(self.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE))
            try:
                m = self.conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, ConnectionError):
                time.sleep(0.1)
                continue
            if m is None:
                continue
            self._keep(m, time.time())

    def _keep(self, m, now: float) -> None:
        t = m.get_type()
        s = self.seen
        if t == "ATTITUDE" and m.get_srcComponent() == 1:
            s.attitude.append((now, math.degrees(m.yaw) % 360.0, math.degrees(m.yawspeed)))
        elif t == "SIMSTATE":
            s.simstate.append((now, math.degrees(m.yaw) % 360.0))
        elif t == "HIL_STATE_QUATERNION":                 # PX4 SIH's ground truth (px4_harness.py)
            w, x, y, z = m.attitude_quaternion
            s.simstate.append((now, math.degrees(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))) % 360.0))
        elif t == "STATUSTEXT":
            text = self._chunks.add(m)
            if text is not None:
                s.texts.append((now, m.get_srcSystem(), m.get_srcComponent(), text))
            if m.id:
                s.text_chunks += 1
        elif t == "NAMED_VALUE_FLOAT":
            s.named.setdefault(m.name, []).append((now, float(m.value)))
        elif t == "COMMAND_ACK":
            s.acks.append((now, m.command, m.result, m.progress, m.result_param2))
        elif t == "NORTH_FINDER_STATUS":
            s.nf_status += 1
        elif t == "PARAM_VALUE":
            s.params.append((now, m.get_srcComponent(), m.param_id, m.param_index, m.param_count))
        elif t == "RAW_IMU":
            s.raw_gyro_z.append((now, m.zgyro))

    def close(self) -> None:
        self._stop = True
        self._thread.join(2.0)
        self.conn.close()


def start_mavproxy(workdir: Path):
    exe = os.environ.get("NF_MAVPROXY") or shutil.which("mavproxy.py")
    if not exe:
        raise FileNotFoundError("MAVProxy not found: set NF_MAVPROXY to mavproxy.py")
    log = open(Path(workdir) / "mavproxy.log", "ab")
    return subprocess.Popen([exe, "--master", f"tcp:127.0.0.1:{MAVPROXY_PORT}", "--source-system", "255",
                             "--out", f"udp:127.0.0.1:{GCS_UDP_PORT}", "--non-interactive", "--state-basedir", str(workdir)],
                            cwd=workdir, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)


def require_free_udp_ports(*ports: int) -> None:
    """Refuse to start when another process holds a UDP port the harness listens on: pymavlink's udpin
    binds with SO_REUSEADDR, so a second acceptance run (ArduSub and PX4 both send the ground station's
    traffic to GCS_UDP_PORT) would share the port silently and each would read the other's messages
    (seen 2026-12-24: the ArduSub run's ground station counted the PX4 run's NF_STATE 4). A plain bind
    without SO_REUSEADDR fails while such a socket exists."""
    import socket

    for port in ports:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError as exc:
                raise SystemExit(f"UDP port {port} is in use ({exc.strerror}): another SITL acceptance run or ground station is "
                                 "listening there; run one at a time") from None


def service_config(path: Path, recordings: Path, params_file: Path, profile: str = "tactical-mems", time_limit_s: float = 300.0,
                   bias_instability_dps: float = 7.9e-4, link: str | None = None, autopilot: str | None = None,
                   max_rate_dps: float | None = None, max_speed_mps: float | None = None) -> Path:
    """config/sim-sitl.yaml with a short alignment (10 s dwells, one lap or so), no automatic start, and a
    home switch on the simulated yaw stage; link and autopilot (service.link, service.autopilot) for
    PX4 SITL (px4_harness.py), else the shipped ArduSub ones; max_rate_dps, max_speed_mps: service.stillness's."""
    import yaml

    from companion.domain.shipped import shipped_config_dir

    d = yaml.safe_load((shipped_config_dir() / "sim-sitl.yaml").read_text())
    d["procedure"]["schedule_noise"]["bias_instability_dps"] = bias_instability_dps
    d["procedure"]["time_limit_s"] = time_limit_s
    d["simulation"]["profile"] = profile
    d["recordings_dir"] = str(recordings)
    d["service"]["auto_align"]["enabled"] = False
    d["service"]["params_file"] = str(params_file)
    if link is not None:
        d["service"]["link"] = link
    if autopilot is not None:
        d["service"]["autopilot"] = autopilot
    if max_rate_dps is not None:
        d["service"].setdefault("stillness", {})["max_rate_dps"] = max_rate_dps
    if max_speed_mps is not None:
        d["service"].setdefault("stillness", {})["max_speed_mps"] = max_speed_mps
    d["simulation"]["home_switches"] = {"yaw": {"offset_steps": 40, "window_steps": 30, "repeatability_sd_steps": 0.1}}
    path.write_text(yaml.safe_dump(d))
    return path


def run_cli(args, cwd: Path, log_name: str, timeout_s: float | None = None, background: bool = False):
    cmd = [sys.executable, "-m", "companion"] + [str(a) for a in args]
    log = open(Path(cwd) / log_name, "ab")
    p = subprocess.Popen(cmd, cwd=cwd, stdout=log, stderr=subprocess.STDOUT)
    if background:
        return p
    p.wait(timeout_s)
    return p.returncode


def tear_down(links, processes, sitl) -> None:
    """The end of a SITL run, whatever of it was started (None: not started): the pymavlink connections
    closed, the processes stopped (SIGTERM, then SIGKILL), the SITL last."""
    for part in links:
        if part is not None:
            part.close()
    for p in processes:
        if p is not None:
            stop_process(p)
    sitl.stop()


def stop_process(p, sig=signal.SIGTERM, timeout_s: float = 15.0) -> int:
    if p.poll() is None:
        p.send_signal(sig)
        try:
            p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    return p.returncode
