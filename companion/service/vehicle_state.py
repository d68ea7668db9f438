"""What the service knows of the autopilot, from its telemetry: identity, arming, stillness, origin, yaw.

Only messages from the autopilot (the first system that sends an autopilot HEARTBEAT, component 1)
are used. Stationary means: a fresh HEARTBEAT, disarmed, and for the last `stationary_s` every
RAW_IMU / SCALED_IMU / HIGHRES_IMU gyro (the raw sensor) below `max_rate_dps`, ATTITUDE's roll and pitch
rates below it too, and the LOCAL_POSITION_NED speed (where sent) below `max_speed_mps`.

A rate is judged as its mean over the stream's last STILL_WINDOW_S (by the messages' own timestamps),
not sample by sample: PX4 sends ATTITUDE at 100 Hz and HIGHRES_IMU at 50 Hz on its onboard link, and
SIH's gyro noise on the ground (median 0.35 deg/s, PX4.md) put single samples over any limit a bench
vehicle could meet, so the service paused for "motion" that was noise (issue 28). The mean over the
window is the attitude change over it divided by its length: a turn at the limit for the window is
motion, white noise averages down by the square root of the samples in it. A sample above
SPIKE_FACTOR x the limit is motion on its own (a knock too short to move the window's mean). A stream
sent at 4-10 Hz (ArduPilot's ATTITUDE, RAW_IMU) has one or two samples in the window: as before. ATTITUDE.yawspeed
is not used: it is the raw gyro less EKF3's bias estimate, which absorbs the yaw we inject, so a static
vehicle reports a yaw rate after every change of our heading (measured on ArduSub SITL, issue 18). A reboot is seen as a HEARTBEAT after
silence with a smaller ATTITUDE time_boot_ms than before.
"""

import collections
import math
from dataclasses import dataclass

from companion.domain.yaml_fields import FieldSpec
from companion.mavlink.enums import MAV_AUTOPILOT_INVALID, MAV_MODE_FLAG_SAFETY_ARMED, MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER

STILL_MAX_RATE = FieldSpec("max_rate_dps", float, 0.5, low=0.0, low_open=True, unit="deg/s")
STILL_MAX_SPEED = FieldSpec("max_speed_mps", float, 0.05, low=0.0, low_open=True, unit="m/s")
STILL_WINDOW_S = 0.2
"""The window over which a rate stream is averaged (the stream's own time)."""
SPIKE_FACTOR = 4.0
"""One sample above this many times max_rate_dps is motion, whatever the window's mean."""
WINDOW_MAX_SAMPLES = 64
"""At most this many samples in a window (PX4's 100 Hz ATTITUDE puts 20 in 0.2 s)."""


class RateWindow:
    """One rate stream's samples over the last STILL_WINDOW_S of its own time; the largest axis mean."""

    def __init__(self) -> None:
        self._samples: collections.deque[tuple[float, tuple[float, ...]]] = collections.deque()
        self._sums: list[float] = []

    def add(self, t_s: float, rates: tuple[float, ...]) -> float:
        """A sample (its own timestamp, s; rates in any one unit); the largest |mean| over the window now.
        A timestamp not after the last one (a reboot, a clock step, a stream that leaves it 0) starts the
        window afresh: such a stream is judged sample by sample, never averaged over its whole past."""
        if self._samples and (t_s <= self._samples[-1][0] or len(rates) != len(self._sums)):
            self._samples.clear()
        if not self._samples:
            self._sums = [0.0] * len(rates)
        self._samples.append((t_s, rates))
        for i, r in enumerate(rates):
            self._sums[i] += r
        while self._samples and (self._samples[0][0] <= t_s - STILL_WINDOW_S or len(self._samples) > WINDOW_MAX_SAMPLES):
            _, old = self._samples.popleft()
            for i, r in enumerate(old):
                self._sums[i] -= r
        n = len(self._samples)
        return max(abs(x) / n for x in self._sums)


@dataclass(frozen=True)
class StillnessLimits:
    """The config's service.stillness (STILL_MAX_RATE, STILL_MAX_SPEED)."""

    max_rate_dps: float = STILL_MAX_RATE.default
    max_speed_mps: float = STILL_MAX_SPEED.default


class VehicleState:
    def __init__(self, limits: StillnessLimits, heartbeat_timeout_s: float):
        self.limits = limits
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.sysid: int | None = None
        self.compid: int | None = None
        self.autopilot_type: int | None = None
        self.vehicle_type: int | None = None
        self.armed = False
        self.last_heartbeat_s: float | None = None
        self.last_motion_s: float | None = None
        self.first_seen_s: float | None = None
        self.origin_latitude_deg: float | None = None
        self.attitude_yaw_rad: float | None = None
        self.attitude_time_s: float | None = None
        self.time_boot_ms: int | None = None
        self.reboots = 0
        self.statustexts: list[tuple[float, int, str]] = []
        self.params: dict[str, float] = {}
        self.param_types: dict[str, int] = {}
        """Each parameter's MAV_PARAM_TYPE as its PARAM_VALUE gave it (params holds the float as sent)."""
        self._rates: dict[str, RateWindow] = {}

    def _rate_is_motion(self, stream: str, t_s: float, rates_rad_s: tuple[float, ...]) -> bool:
        if not all(math.isfinite(r) for r in rates_rad_s):
            return False                                   # a field the autopilot did not fill (NaN): no sample
        limit = math.radians(self.limits.max_rate_dps)
        window = self._rates.setdefault(stream, RateWindow())
        mean = window.add(t_s, rates_rad_s)
        return mean > limit or max(abs(r) for r in rates_rad_s) > SPIKE_FACTOR * limit

    def is_autopilot_heartbeat(self, msg) -> bool:
        return msg.type not in (MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER) and msg.autopilot != MAV_AUTOPILOT_INVALID

    def update(self, msg, now_s: float) -> None:
        t = msg.get_type()
        if t == "HEARTBEAT":
            if self.sysid is None and self.is_autopilot_heartbeat(msg):
                self.sysid, self.compid = msg.get_srcSystem(), msg.get_srcComponent()
                self.first_seen_s = now_s
            if (msg.get_srcSystem(), msg.get_srcComponent()) != (self.sysid, self.compid):
                return
            self.autopilot_type, self.vehicle_type = msg.autopilot, msg.type
            was_armed = self.armed
            self.armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
            if self.armed or was_armed:
                self.last_motion_s = now_s
            self.last_heartbeat_s = now_s
            return
        if self.sysid is None or msg.get_srcSystem() != self.sysid:
            return
        if t == "ATTITUDE":
            if self.time_boot_ms is not None and msg.time_boot_ms + 2000 < self.time_boot_ms:
                self.reboots += 1
                self.last_motion_s = now_s
            self.time_boot_ms = msg.time_boot_ms
            self.attitude_yaw_rad = float(msg.yaw)
            self.attitude_time_s = now_s
            if self._rate_is_motion(t, msg.time_boot_ms * 1e-3, (float(msg.rollspeed), float(msg.pitchspeed))):
                self.last_motion_s = now_s
        elif t in ("RAW_IMU", "SCALED_IMU", "SCALED_IMU2", "HIGHRES_IMU"):
            scale = 1.0 if t == "HIGHRES_IMU" else 1e-3            # HIGHRES_IMU: rad/s; the others mrad/s
            stamp = msg.time_usec * 1e-6 if t in ("RAW_IMU", "HIGHRES_IMU") else msg.time_boot_ms * 1e-3
            if self._rate_is_motion(t, stamp, (msg.xgyro * scale, msg.ygyro * scale, msg.zgyro * scale)):
                self.last_motion_s = now_s
        elif t == "LOCAL_POSITION_NED":
            if math.hypot(msg.vx, msg.vy, msg.vz) > self.limits.max_speed_mps:
                self.last_motion_s = now_s
        elif t in ("GPS_GLOBAL_ORIGIN", "HOME_POSITION"):
            lat = msg.latitude * 1e-7
            if -90.0 <= lat <= 90.0 and (lat != 0.0 or msg.longitude != 0):
                self.origin_latitude_deg = lat
        elif t == "STATUSTEXT":
            self.statustexts.append((now_s, msg.severity, msg.text))
            del self.statustexts[:-50]
        elif t == "PARAM_VALUE":
            self.params[msg.param_id] = float(msg.param_value)
            self.param_types[msg.param_id] = int(msg.param_type)

    def link_alive(self, now_s: float) -> bool:
        return self.last_heartbeat_s is not None and now_s - self.last_heartbeat_s <= self.heartbeat_timeout_s

    def still_for_s(self, now_s: float) -> float:
        """Seconds the vehicle has been disarmed and still (0 when unknown, armed or moving)."""
        if not self.link_alive(now_s) or self.armed:
            return 0.0
        since = self.last_motion_s if self.last_motion_s is not None else self.first_seen_s
        return max(0.0, now_s - since) if since is not None else 0.0

    def moved_since(self, t_s: float) -> bool:
        return self.last_motion_s is not None and self.last_motion_s >= t_s
