"""PX4 SITL (SIH: PX4's built-in simulator, no Gazebo) on loopback, beside the ArduSub harness.

Topology (PX4's own ports, ROMFS/px4fmu_common/init.d-posix/px4-rc.mavlink, instance 0): the service on
PX4's onboard/API link (PX4 listens on 14580 and sends to 14540, where the service binds: udpin
127.0.0.1:14540); PX4's GCS link (listens 18570, sends to 14550) to MAVProxy (udpin 127.0.0.1:14550),
which forwards to the ground station (udp 14552, pymavlink, system 255) and an observer (udp 14553:
ATTITUDE, HIL_STATE_QUATERNION, STATUSTEXT, NAMED_VALUE_FLOAT). HIL_STATE_QUATERNION is SIH's ground
truth (vehicle_attitude_groundtruth), asked for on both links with `px4-mavlink stream`. The vehicle is
the SIH quadrotor (airframe 10040_sihsim_quadx) on the ground, disarmed: the static vehicle (PX4 has no
SIH airframe for a UUV).

Environment: NF_PX4 (the px4 binary of a px4_sitl_default build, required), NF_PX4_ETC (its etc
directory; default: the build's etc beside bin/), NF_PX4_SPEED (PX4_SIM_SPEED_FACTOR, default 1),
NF_MAVPROXY (mavproxy.py; default: the one on PATH).
"""

import os
import shutil
import subprocess
import time
from pathlib import Path

from harness import stop_process

SERVICE_UDP_PORT, PX4_ONBOARD_PORT, PX4_GCS_PORT, GCS_REMOTE_PORT = 14540, 14580, 18570, 14550
GCS_UDP_PORT, OBSERVER_UDP_PORT = 14552, 14553
AIRFRAME = "10040"
MODEL = "sihsim_quadx"
TRUTH_RATE_HZ = 4
GCS_STREAM_RATES_HZ = {"POSITION_TARGET_LOCAL_NED": 2, "LOCAL_POSITION_NED": 5, "GLOBAL_POSITION_INT": 5, "ATTITUDE": 10,
                       "ATTITUDE_QUATERNION": 2, "ATTITUDE_TARGET": 2, "SERVO_OUTPUT_RAW_0": 2, "RC_CHANNELS": 2, "OPTICAL_FLOW_RAD": 0}
"""PX4 SITL's GCS link streams six messages at 50 Hz (px4-rc.mavlink, a 4 MB/s UDP link); MAVProxy, a
Python router, does not keep up and drops at random, ours among them: measured, of about 40 messages
of the service's (1/191) 8 reached the ground station through MAVProxy, 36 straight from PX4's port.
These rates are a telemetry radio's, what a ground station gets on a vehicle."""
STILL_MAX_RATE_DPS = 1.0
"""service.stillness.max_rate_dps for PX4 SIH. Its rates on the ground, disarmed, are gyro noise: single
samples of ATTITUDE roll/pitch rate median 0.34 deg/s, max 1.24, of HIGHRES_IMU gyro median 0.51, max
1.85; the service judges a rate by its mean over 0.2 s (vehicle_state.STILL_WINDOW_S), which was at most
0.51 (ATTITUDE) and 0.52 deg/s (HIGHRES_IMU) in 60 s (tests/sitl/px4_probe.py link, 2026-12-24): the
shipped 0.5 is at the noise, 1.0 twice above it (and a single sample needs 4 deg/s to count alone)."""
STILL_MAX_SPEED_MPS = 0.3
"""service.stillness.max_speed_mps for PX4 SIH: EKF2's LOCAL_POSITION_NED velocity of the static, GPS-aided
vehicle wanders (correlated, so a window's mean is no smaller): median 0.013-0.02 m/s before our heading,
0.03 after it, max 0.166 m/s over 12 min; with the shipped 0.05 the re-alignment of the 2026-12-24 run
paused 26 times ("the vehicle moved during a dwell" and before moves, every one from this speed: the service's tlog)."""


def px4_binary() -> Path | None:
    b = os.environ.get("NF_PX4")
    return Path(b) if b else None


def _etc(binary: Path) -> Path:
    e = os.environ.get("NF_PX4_ETC")
    return Path(e) if e else binary.resolve().parents[1] / "etc"


class Px4Sitl:
    """One PX4 SITL (SIH) process with its working directory `workdir`; restart() keeps its parameters
    (parameters.bson there). The same interface as harness.Sitl."""

    def __init__(self, workdir: Path):
        self.binary = px4_binary()
        if self.binary is None or not self.binary.is_file():
            raise FileNotFoundError("NF_PX4 must point at a px4 SITL binary (build/px4_sitl_default/bin/px4)")
        self.etc = _etc(self.binary)
        if not (self.etc / "init.d-posix" / "rcS").is_file():
            raise FileNotFoundError(f"{self.etc}: no init.d-posix/rcS; set NF_PX4_ETC to the build's etc directory")
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.proc = None
        self.starts = 0

    def _env(self) -> dict:
        env = dict(os.environ)
        env.update({"PX4_SYS_AUTOSTART": AIRFRAME, "PX4_SIM_MODEL": MODEL, "PX4_SIMULATOR": "sihsim",
                    "PX4_SIM_SPEED_FACTOR": os.environ.get("NF_PX4_SPEED", "1"),
                    "PATH": f"{self.binary.parent}:{env.get('PATH', '')}"})
        return env

    def start(self, wipe: bool) -> None:
        if wipe:
            for name in ("parameters.bson", "parameters_backup.bson", "eeprom", "dataman"):
                p = self.workdir / name
                if p.is_dir():
                    shutil.rmtree(p)
                elif p.exists():
                    p.unlink()
        log = open(self.workdir / "px4.log", "ab")
        self.proc = subprocess.Popen([str(self.binary), "-d", str(self.etc), "-w", str(self.workdir), "-s", "etc/init.d-posix/rcS",
                                      "-i", "0"], cwd=self.workdir, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     env=self._env())
        self.starts += 1
        self._wait_text("Startup script returned successfully", 90.0)
        for port in (PX4_ONBOARD_PORT, PX4_GCS_PORT):
            self.shell("mavlink", "stream", "-u", str(port), "-s", "HIL_STATE_QUATERNION", "-r", str(TRUTH_RATE_HZ))
        for stream, rate_hz in GCS_STREAM_RATES_HZ.items():
            self.shell("mavlink", "stream", "-u", str(PX4_GCS_PORT), "-s", stream, "-r", str(rate_hz))

    def _wait_text(self, text: str, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        log = self.workdir / "px4.log"
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"px4 exited ({self.proc.returncode}) before {text!r}; see {log}")
            if log.exists() and log.read_text(errors="replace").count(text) >= self.starts:
                return
            time.sleep(0.5)
        raise TimeoutError(f"px4: no {text!r} within {timeout_s:g} s; see {log}")

    def shell(self, module: str, *args: str) -> str:
        """A PX4 shell command through its client (`px4-<module> --instance 0 ...`); its output."""
        client = self.binary.parent / f"px4-{module}"
        r = subprocess.run([str(client), "--instance", "0", *args], cwd=self.workdir, capture_output=True, text=True, timeout=30,
                           env=self._env())
        return r.stdout + r.stderr

    def stop(self) -> None:
        """PX4's own `shutdown` first (it saves its parameters), then SIGTERM, then SIGKILL."""
        if self.proc is not None and self.proc.poll() is None:
            self.shell("shutdown")
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                stop_process(self.proc, timeout_s=10.0)
        self.proc = None

    def restart(self) -> None:
        """PX4's reboot for a reboot_required parameter (EKF2_MAG_TYPE): a new px4 process, parameters kept."""
        time.sleep(2.0)        # PX4 saves a changed parameter shortly after the set (param autosave)
        self.stop()
        time.sleep(1.0)
        self.start(wipe=False)


def start_mavproxy(workdir: Path):
    """MAVProxy as the ground station's router on PX4's GCS link: to the ground station and the observer."""
    exe = os.environ.get("NF_MAVPROXY") or shutil.which("mavproxy.py")
    if not exe:
        raise FileNotFoundError("MAVProxy not found: set NF_MAVPROXY to mavproxy.py")
    log = open(Path(workdir) / "mavproxy.log", "ab")
    return subprocess.Popen([exe, "--master", f"udpin:127.0.0.1:{GCS_REMOTE_PORT}", "--source-system", "255",
                             "--out", f"udp:127.0.0.1:{GCS_UDP_PORT}", "--out", f"udp:127.0.0.1:{OBSERVER_UDP_PORT}",
                             "--non-interactive", "--state-basedir", str(workdir)],
                            cwd=workdir, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
