"""A simulated PX4 autopilot: sim/autopilot.py's SimAutopilot with what PX4 does differently, from PX4's
source (upstream main f2471861a3, 2025-02, the tree built for tests/sitl/PX4.md) and its SITL.

Parameters (src/modules/mavlink/mavlink_parameters.cpp): typed, INT32 or REAL32; an INT32 one travels
bytewise in PARAM_VALUE's float; a PARAM_SET whose param_type is not the parameter's own is refused
("param types mismatch") with no PARAM_VALUE back; a reboot_required one (EKF2_MAG_TYPE) takes effect at
the next boot.

Commands: MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE (620) and MAV_CMD_SET_EKF_SOURCE_SET are not PX4's:
commander answers MAV_RESULT_UNSUPPORTED (Commander.cpp, the default case).

ODOMETRY into EKF2's external-vision yaw (mavlink_receiver.cpp handle_message_odometry, EKF2.cpp
UpdateExtVisionSample, EKF/aid_sources/external_vision/ev_yaw_control.cpp), as `Ekf2EvYaw`:
- the pose frame is set only from a finite position: with x, y or z NaN the sample's frame stays EKF2's
  default, FRD (a local frame of unknown heading), not NED;
- EKF2_EV_CTRL bit 3 (yaw) must be set; the yaw variance is floored at EKF2_EVA_NOISE^2 (EV_NOISE_MD 0);
- on a vehicle with GPS whose yaw is aligned (by the magnetometer), EV yaw in a frame other than NED is
  refused outright;
- EV yaw in NED starts by snapping the yaw if no other source aligned it (EKF2_MAG_TYPE 5, None), else
  by an ordinary fusion that must pass the heading gate (EKF2_HDG_GATE, 2.6 SD) against the
  magnetometer's yaw; while EV yaw fuses, the magnetometer's heading fusion stops;
- while EV yaw fuses, a new reset_counter snaps the yaw to the sample (resetQuatStateYaw); a sample
  outside the gate is rejected;
- EV fusion starts only from a sample less than 200 ms after the previous one and stops after 400 ms
  without one (EV_MAX_INTERVAL, ev_control.cpp): after such a gap a new heading, new reset_counter or
  not, can get in only through the gate against the yaw EKF2 holds;
- on the ground (our static vehicle) a sample outside the gate is not simply rejected: at most once a
  second it is fused with its innovation clipped to the gate (yaw_fusion.cpp fuseYaw, "we allow to use
  it when on the ground"), which also starts EV yaw fusion: a far heading creeps in (about 0.5 deg/s on
  SITL), and once EV yaw fuses again a new reset_counter snaps it (SITL: after a 1 s gap a new counter
  alone did nothing in 12 s; the counter changed again 1 s later snapped in 1.22 s: px4_probe.py realign).
Measured on PX4 SITL (tests/sitl/PX4.md): the REAL32 set refused ("param types mismatch"), 620
answered UNSUPPORTED, a NaN-position ODOMETRY left the yaw at the compass's, a finite one with the
compass on moved the yaw 30 deg in about 8 s (fusion, no snap), with EKF2_MAG_TYPE 5 the first sample
snapped; a new reset_counter in a continuous stream snapped 90 deg within 1 s; a 90 deg change with the
same counter was not reset within 8 s (EKF2's timed reset, EKF2_NOAID_TOUT, is therefore not modelled).
The fusion itself is a scalar Kalman update of the yaw (a model, not EKF2's 24-state algebra).

Forwarding (mavlink_main.cpp forward_message, pass_message): what the companion sends goes on to the
ground station's link through that link's buffer of 2 * sizeof(mavlink_message_t) + 1 bytes (a 4-byte
length before each message of 12 bytes plus its payload), emptied one message per pass of the link's
loop; a message that does not fit is dropped. `ForwardBuffer`, on when forward_pass_s is given (the
datagrams' kernel arrival times, so it needs a wall-time sender; off, everything is forwarded).
Measured on SITL (px4_probe.py forward): bursts of 20 NAMED_VALUE_FLOATs lost 6 of 60 alone and 30
of 60 beside a 10 Hz ODOMETRY, none with 1 ms or more between messages.

It sends HEARTBEAT (MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4: the SIH quadrotor of the SITL runs),
ATTITUDE at 100 Hz (EKF2's yaw; roll and pitch rates with PX4 SIH's gyro noise on the ground,
ATTITUDE_RATE_NOISE_DPS: single samples over 0.5 deg/s in a quarter of them, over 1 deg/s in about one
in a hundred, as on SITL), HIGHRES_IMU at 50 Hz (the raw gyro: the same noise and the vehicle's turn on
z), HIL_STATE_QUATERNION (SIH's ground truth) and LOCAL_POSITION_NED with EKF2's velocity of the static,
GPS-aided vehicle: a slow wander (VELOCITY_WANDER_MPS per axis, correlated over VELOCITY_WANDER_TAU_S),
median about 0.03 m/s, over the shipped stillness limit of 0.05 m/s now and then (SITL, the service's
tlog: median 0.013-0.032 m/s, p99 0.08, max 0.166); no RAW_IMU.
"""

import collections
import math
import random
import socket
import struct
import time
from dataclasses import dataclass

from companion.mavlink.enums import (
    MAV_AUTOPILOT_PX4,
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_PARAM_TYPE_INT32,
    MAV_PARAM_TYPE_REAL32,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_UNSUPPORTED,
    MAV_STATE_ACTIVE,
    MAV_STATE_STANDBY,
    MAV_TYPE_QUADROTOR,
)
from companion.northfinding.circular import wrap_180, wrap_360
from sim.autopilot import DEFAULT_PARAMS, TILT_ALIGN_S, SimAutopilot

EV_CTRL_YAW = 8
MAG_TYPE_NONE = 5
HDG_GATE_SD = 2.6
EV_START_INTERVAL_S = 0.2          # EV_MAX_INTERVAL: a sample starts EV fusion only this soon after the previous one
EV_STOP_S = 0.4                    # 2 * EV_MAX_INTERVAL without a sample stops it
ATTITUDE_RATE_NOISE_DPS = 0.33     # PX4 SIH on the ground: max(|roll rate|, |pitch rate|) median 0.34 deg/s (px4_probe.py link)
HIGHRES_GYRO_NOISE_DPS = 0.37      # SIH's HIGHRES_IMU gyro: max of the three axes median 0.51 deg/s, its 0.2 s mean 0.17 (white)
ATTITUDE_HZ = 100.0
VELOCITY_WANDER_MPS = 0.02         # EKF2's LOCAL_POSITION_NED velocity per axis on the static SIH vehicle (s.d.)
VELOCITY_WANDER_TAU_S = 2.0        # its correlation time: a 0.2 s mean is no smaller than a sample
HIGHRES_IMU_HZ = 50.0
GYRO_NOISE_RAD_S = 0.015            # EKF2_GYR_NOISE: the yaw variance grows by its square per second
GROUND_FORCED_FUSION_S = 1.0       # fuseYaw on the ground: a gated-out sample is fused clipped, if none fused for 1 s

PX4_MESSAGE_T_BYTES = 291          # sizeof(mavlink_message_t): 12 header, 264 payload64, 2 ck, 13 signature
FORWARD_BUFFER_BYTES = 2 * PX4_MESSAGE_T_BYTES + 1
FORWARD_PASS_RADIO_S = 0.01            # MAVLINK_MAX_INTERVAL: the slowest pass of a PX4 link's loop (a radio's data rate)
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)     # Linux: kernel receive time of each datagram


class ForwardBuffer:
    """One PX4 link's `_message_buffer` (VariableLengthRingbuffer): messages in, one out per pass."""

    def __init__(self, pass_s: float, capacity_bytes: int = FORWARD_BUFFER_BYTES):
        self.pass_s = pass_s
        self.free_bytes = capacity_bytes - 1              # the ring's empty-element marker
        self._held: collections.deque[int] = collections.deque()
        self._pass_index: int | None = None
        self.passed = 0
        self.dropped = 0

    def offer(self, arrival_s: float, mavlink_bytes: int) -> bool:
        """A message of mavlink_bytes (its packet: 10 header + payload + 2 checksum) arriving at arrival_s
        (wall); whether it fits (it is then passed on, in order)."""
        index = int(arrival_s // self.pass_s)
        if self._pass_index is not None:
            for _ in range(min(len(self._held), max(0, index - self._pass_index))):
                self.free_bytes += self._held.popleft()
        self._pass_index = index if self._pass_index is None else max(index, self._pass_index)
        size = 4 + mavlink_bytes                          # the ring's length word + 12 + payload
        if size > self.free_bytes:
            self.dropped += 1
            return False
        self.free_bytes -= size
        self._held.append(size)
        self.passed += 1
        return True


PX4_FACTORY_PARAMS: dict[str, tuple[int, float]] = {
    "EKF2_EV_CTRL": (MAV_PARAM_TYPE_INT32, 0), "EKF2_EV_NOISE_MD": (MAV_PARAM_TYPE_INT32, 0),
    "EKF2_MAG_TYPE": (MAV_PARAM_TYPE_INT32, 0), "EKF2_EVA_NOISE": (MAV_PARAM_TYPE_REAL32, 0.1),
    "EKF2_HDG_GATE": (MAV_PARAM_TYPE_REAL32, HDG_GATE_SD), "EKF2_GPS_CTRL": (MAV_PARAM_TYPE_INT32, 7),
}
PX4_CONFIGURED_PARAMS = {**PX4_FACTORY_PARAMS, "EKF2_EV_CTRL": (MAV_PARAM_TYPE_INT32, EV_CTRL_YAW),
                         "EKF2_MAG_TYPE": (MAV_PARAM_TYPE_INT32, MAG_TYPE_NONE), "EKF2_EVA_NOISE": (MAV_PARAM_TYPE_REAL32, 0.05)}
REBOOT_REQUIRED = ("EKF2_MAG_TYPE",)


def _bytewise(value: float) -> float:
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def _from_bytewise(raw: float) -> int:
    return struct.unpack("<i", struct.pack("<f", raw))[0]


@dataclass
class Ekf2EvYaw:
    """EKF2's yaw with external-vision yaw aiding (the module docstring's rules)."""

    yaw_deg: float = 0.0
    var_rad2: float = 1.0
    yaw_align: bool = False
    ev_yaw: bool = False
    reset_counter: int = 0                   # EKF2's previous sample's (0 before any)
    last_fuse_s: float | None = None
    last_sample_s: float | None = None
    stops: int = 0                           # EV yaw stopped for want of samples
    resets: int = 0
    fused: int = 0
    rejected: int = 0
    forced: int = 0                          # gated-out samples fused clipped to the gate (on the ground)
    refused_frame: int = 0                   # samples refused as not NED on a GPS vehicle with its yaw aligned

    def predict(self, now: float, dt_s: float) -> None:
        self.var_rad2 += GYRO_NOISE_RAD_S ** 2 * dt_s
        if self.ev_yaw and self.last_sample_s is not None and now - self.last_sample_s > EV_STOP_S:
            self.ev_yaw = False
            self.stops += 1

    def align_from_mag(self, mag_yaw_deg: float) -> None:
        """The magnetometer aligns the yaw at tilt alignment (EKF2_MAG_TYPE not None) and fuses it while EV yaw is off."""
        if not self.ev_yaw:
            self.yaw_deg, self.var_rad2, self.yaw_align = wrap_360(mag_yaw_deg), math.radians(5.0) ** 2, True

    def _reset(self, yaw_deg: float, var_rad2: float, now: float) -> None:
        self.yaw_deg, self.var_rad2, self.last_fuse_s = wrap_360(yaw_deg), var_rad2, now
        self.resets += 1

    def _fuse(self, yaw_deg: float, var_rad2: float, now: float) -> bool:
        innov = math.radians(wrap_180(yaw_deg - self.yaw_deg))
        gate = HDG_GATE_SD * math.sqrt(self.var_rad2 + var_rad2)
        if abs(innov) > gate:
            self.rejected += 1
            if self.last_fuse_s is not None and now - self.last_fuse_s <= GROUND_FORCED_FUSION_S:
                return False
            innov = math.copysign(gate, innov)            # on the ground: fused, clipped to the gate
            self.forced += 1
        k = self.var_rad2 / (self.var_rad2 + var_rad2)
        self.yaw_deg = wrap_360(self.yaw_deg + math.degrees(k * innov))
        self.var_rad2 *= 1.0 - k
        self.last_fuse_s = now
        self.fused += 1
        return True

    def sample(self, now: float, yaw_deg: float, var_rad2: float, frame_ned: bool, reset_counter: int, gps: bool) -> None:
        ev_reset = reset_counter != self.reset_counter
        recent = self.last_sample_s is not None and now - self.last_sample_s < EV_START_INTERVAL_S
        self.reset_counter, self.last_sample_s = reset_counter, now
        if gps and self.yaw_align and not frame_ned:
            self.refused_frame += 1
            self.ev_yaw = False
            return
        if self.ev_yaw:
            if ev_reset:
                self._reset(yaw_deg, var_rad2, now)
            else:
                self._fuse(yaw_deg, var_rad2, now)
            return
        if not recent:
            return
        if frame_ned and self.yaw_align:
            self.ev_yaw = self._fuse(yaw_deg, var_rad2, now)
        else:                                             # NED with nothing else aligned, or FRD: reset to EV
            self._reset(yaw_deg, var_rad2, now)
            self.yaw_align, self.ev_yaw = frame_ned, True


class SimPx4Autopilot(SimAutopilot):
    """SimAutopilot with PX4's parameters, commands and EKF2 (the module docstring). params: name ->
    (MAV_PARAM_TYPE, value); default PX4_CONFIGURED_PARAMS."""

    def __init__(self, clock, companion_url, truth, mount_yaw_offset_deg=0.0, sysid=1, params=None, signing_key=None,
                 origin_latitude_deg=None, events=(), gcs_url="udpin:127.0.0.1:0", gps: bool = True, forward_pass_s: float | None = None):
        """forward_pass_s: model PX4's forwarding buffer to the ground station (ForwardBuffer) with this pass
        period (FORWARD_PASS_RADIO_S: a radio link's); None: forward everything."""
        # the base's ArduPilot parameters at factory values: a VISION_POSITION_ESTIMATE reaches no EKF here
        super().__init__(clock, companion_url, truth, mount_yaw_offset_deg, sysid, dict(DEFAULT_PARAMS), signing_key, origin_latitude_deg,
                         events, gcs_url)
        self.px4_params = dict(PX4_CONFIGURED_PARAMS if params is None else params)
        self.active_mag_type = self._value("EKF2_MAG_TYPE")
        self.gps = gps
        self.ekf2 = Ekf2EvYaw()
        self.refused_param_sets: list[str] = []
        self._rate_noise = random.Random(sysid)
        self._velocity = [0.0, 0.0, 0.0]
        self.forward_buffer: ForwardBuffer | None = None
        if forward_pass_s is not None:
            self.forward_buffer = ForwardBuffer(forward_pass_s)
            self.companion.port.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
        self._arrival_s = 0.0

    def _receive(self, conn) -> list:                    # type: ignore[override]  # the base's is static
        if self.forward_buffer is None or conn is not self.companion:
            return SimAutopilot._receive(conn)
        out = []
        while True:
            try:
                data, ancillary, _, _ = conn.port.recvmsg(65535, 64)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            arrival = time.time()
            for level, kind, value in ancillary:
                if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(value) >= 16:
                    sec, nsec = struct.unpack("qq", value[:16])
                    arrival = sec + nsec * 1e-9
            for m in conn.mav.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    m._nf_arrival_s = arrival
                    out.append(m)
        return out

    def _forward(self, msg, to) -> None:
        if to is self.gcs and self.forward_buffer is not None and msg.get_msgId() in self.known_ids:
            if not self.forward_buffer.offer(getattr(msg, "_nf_arrival_s", time.time()), len(msg.get_msgbuf())):
                return
        super()._forward(msg, to)

    def _value(self, name: str) -> float:
        return float(self.px4_params[name][1])

    def reboot(self, now: float) -> None:
        super().reboot(now)
        self.active_mag_type = self._value("EKF2_MAG_TYPE")
        self.ekf2 = Ekf2EvYaw()

    def poll(self, now: float) -> None:
        dt = max(0.0, now - self._last_poll_s)
        self.ekf2.predict(now, dt)
        if self.active_mag_type != MAG_TYPE_NONE and now - self.boot_s >= TILT_ALIGN_S:
            self.ekf2.align_from_mag(self.true_yaw_deg)
        super().poll(now)

    # ---- what differs on the wire --------------------------------------------------------------
    def _periodic(self, now: float, rate_dps: float) -> None:
        n = self._next
        boot_ms = int((now - self.boot_s) * 1000)
        if now >= n["hb"]:
            n["hb"] = now + 1.0
            self._send_all(self.mav.heartbeat_encode(MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0, 0,
                                                     MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY))
        if now - n["att"] > 1.0:                          # a long step of the clock: the last second's samples only
            n["att"] = n["imu"] = now - 1.0
        yaw = math.radians(self.ekf2.yaw_deg) if self.ekf2.yaw_align or self.ekf2.ev_yaw else 0.0
        while now >= n["att"]:                            # 100 Hz, as PX4's onboard link (px4_probe.py link: 97.8 Hz)
            t_ms = int((n["att"] - self.boot_s) * 1000)
            n["att"] += 1.0 / ATTITUDE_HZ
            roll_rate, pitch_rate = (math.radians(self._rate_noise.gauss(0.0, ATTITUDE_RATE_NOISE_DPS)) for _ in range(2))
            self._send_all(self.mav.attitude_encode(t_ms, 0.0, 0.0, math.atan2(math.sin(yaw), math.cos(yaw)), roll_rate, pitch_rate,
                                                    math.radians(rate_dps)))
        while now >= n["imu"]:                            # 50 Hz HIGHRES_IMU: the raw gyro, the vehicle's turn on z
            t_us = int((n["imu"] - self.boot_s) * 1e6)
            n["imu"] += 1.0 / HIGHRES_IMU_HZ
            gx, gy, gz = (math.radians(self._rate_noise.gauss(0.0, HIGHRES_GYRO_NOISE_DPS)) for _ in range(3))
            self._send_all(self.mav.highres_imu_encode(t_us, 0.0, 0.0, -9.81, gx, gy, gz + math.radians(rate_dps), 0.2, 0.0, 0.4, 1013.0, 0.0,
                                                       0.0, 20.0, 0b111111, 0))
        if now >= n["sim"]:
            n["sim"] = now + 0.25
            half = 0.5 * math.radians(self.true_yaw_deg)
            self._send_all(self.mav.hil_state_quaternion_encode(int((now - self.boot_s) * 1e6), [math.cos(half), 0.0, 0.0, math.sin(half)],
                                                                0.0, 0.0, math.radians(rate_dps), 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
        if now >= n["pos"]:
            n["pos"] = now + 0.5
            a = math.exp(-0.5 / VELOCITY_WANDER_TAU_S)
            self._velocity = [a * v + math.sqrt(1.0 - a * a) * self._rate_noise.gauss(0.0, VELOCITY_WANDER_MPS) for v in self._velocity]
            self._send_all(self.mav.local_position_ned_encode(boot_ms, 0.0, 0.0, 0.0, *self._velocity))

    def _from_companion(self, msg, now: float) -> None:
        if msg.get_type() == "ODOMETRY":
            self._on_odometry(msg, now)
            self._forward(msg, self.gcs)                  # PX4 forwards it too (it has no target)
            return
        super()._from_companion(msg, now)

    def _on_odometry(self, msg, now: float) -> None:
        self.log.vpe.append((now, msg.time_usec, list(msg.q), list(msg.pose_covariance), msg.reset_counter, msg.x, msg.y, msg.z))
        if not (int(self._value("EKF2_EV_CTRL")) & EV_CTRL_YAW) or now - self.boot_s < TILT_ALIGN_S:
            return
        q = [float(v) for v in msg.q]
        if not all(math.isfinite(v) for v in q) or abs(math.sqrt(sum(v * v for v in q)) - 1.0) > 1e-5:
            return
        w, x, y, z = q
        yaw_deg = math.degrees(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
        var = float(msg.pose_covariance[20])
        floor = self._value("EKF2_EVA_NOISE") ** 2
        var = max(floor, var) if self._value("EKF2_EV_NOISE_MD") == 0 and math.isfinite(var) else floor
        frame_ned = all(math.isfinite(v) for v in (msg.x, msg.y, msg.z))
        self.ekf2.sample(now, yaw_deg, var, frame_ned, int(msg.reset_counter), self.gps)

    def _handle(self, msg, now: float, reply_to) -> None:
        t = msg.get_type()
        if t == "COMMAND_LONG":
            self.log.commands.append((now, msg.command, msg.param1))
            result = MAV_RESULT_UNSUPPORTED
            if msg.command == MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and int(msg.param1) == 1:
                reply_to.mav.send(self.mav.command_ack_encode(msg.command, MAV_RESULT_ACCEPTED, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))
                self.reboot(now)
                return
            if msg.command == MAV_CMD_COMPONENT_ARM_DISARM:
                self.armed, result = msg.param1 == 1, MAV_RESULT_ACCEPTED
            reply_to.mav.send(self.mav.command_ack_encode(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))
            return
        name = ""
        if t in ("PARAM_REQUEST_READ", "PARAM_SET"):
            name = str(msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else msg.param_id.decode().rstrip("\x00"))
        if t == "PARAM_REQUEST_LIST":
            for i, n in enumerate(self.px4_params):
                reply_to.mav.send(self._px4_param_value(n, i))
        elif t == "PARAM_REQUEST_READ" and name in self.px4_params:
            reply_to.mav.send(self._px4_param_value(name, list(self.px4_params).index(name)))
        elif t == "PARAM_SET" and name in self.px4_params:
            kind = self.px4_params[name][0]
            if msg.param_type != kind:                     # PX4: "param types mismatch", nothing sent back
                self.refused_param_sets.append(name)
                return
            value = float(_from_bytewise(msg.param_value)) if kind == MAV_PARAM_TYPE_INT32 else float(msg.param_value)
            self.px4_params[name] = (kind, value)
            reply_to.mav.send(self._px4_param_value(name, list(self.px4_params).index(name)))

    def _px4_param_value(self, name: str, index: int):
        kind, value = self.px4_params[name]
        raw = _bytewise(value) if kind == MAV_PARAM_TYPE_INT32 else float(value)
        return self.mav.param_value_encode(name.encode(), raw, kind, len(self.px4_params), index)
