"""What differs between the autopilots the service feeds (service.autopilot): one strategy object each, so
no other module branches on the autopilot's name.

- ArduPilot: the heading goes as VISION_POSITION_ESTIMATE (yaw only, EK3_SRC1_YAW = 6); a new heading
  replacing ours is snapped in by switching EKF3 to source set 2 and back (injector.py); parameters are
  real-valued on the wire.
- PX4: the heading goes as MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE, or as ODOMETRY when the autopilot has
  refused that command; its parameters are encoded bytewise (param_server.py); no source switch: a new
  heading goes with a new reset_counter, and again with another one YAW_RESET_AGAIN_S later; what we
  send is paced (SEND_SPACING_S), for PX4 forwards it to the ground station through a two-message buffer.
"""

from enum import StrEnum

from companion.mavlink import injection
from companion.service.autopilot_setup import WANTED, Wanted


class AutopilotKind(StrEnum):
    ARDUPILOT = "ardupilot"
    PX4 = "px4"


class Autopilot:
    """The autopilot-specific part of the service (a base: ArduPilot, PX4)."""

    kind: AutopilotKind
    params_bytewise: bool = False
    """PARAM_VALUE/PARAM_SET carry integers bytewise in the float (PX4), not by value (ArduPilot)."""
    snaps_yaw_by_source_switch: bool = False
    """A replacing heading is snapped in by switching the EKF's source set and back (ArduPilot EKF3)."""
    firmware_caveat: str | None = None
    """What has not been checked against this autopilot's real firmware; `run` says it once at start."""
    send_spacing_s: float = 0.0
    """Wall time between two messages we send on a real link (0: at once; mavlink/link.py set_pacing)."""
    yaw_reset_again_s: float | None = None
    """A new heading's reset_counter is changed once more this long after it (None: not)."""
    unaided_yaw: str = ""
    """What this autopilot's EKF does with its yaw once our heading stops (the service stopping), for the log."""

    @property
    def wanted(self) -> tuple[Wanted, ...]:
        """The parameters injection needs (setup-autopilot sets them; the service reports a wrong one)."""
        return WANTED[self.kind]

    def heading_message(self, mav, usec: int, heading_deg: float, sigma_deg: float, reset_counter: int, sysid: int | None,
                        compid: int | None, command_ok: bool | None):
        """The one message that carries our heading (deg) and its sigma at time usec."""
        raise NotImplementedError


class ArduPilot(Autopilot):
    kind = AutopilotKind.ARDUPILOT
    snaps_yaw_by_source_switch = True
    unaided_yaw = "ArduSub EKF3 with EK3_SRC1_YAW=6 then holds its last yaw and drifts with its own gyro"

    def heading_message(self, mav, usec, heading_deg, sigma_deg, reset_counter, sysid, compid, command_ok):
        return injection.vision_position_estimate(mav, usec, heading_deg, sigma_deg, reset_counter)


SEND_SPACING_S = 0.01
"""PX4 passes a message from the link it came in on to each other link through a buffer of two messages
that the other link empties one message per pass of its loop (mavlink_main.cpp pass_message,
`_message_buffer`), and a link's loop passes at least every 10 ms (MAVLINK_MAX_INTERVAL; a 4 MB/s SITL
link every 2.5 ms). Measured on PX4 SITL (tests/sitl/px4_probe.py forward): of bursts of 20
NAMED_VALUE_FLOATs sent at once 54 of 60 reached the GCS link, 30 of 60 beside our 10 Hz ODOMETRY; with
1 ms or more between messages 60 of 60. 10 ms is one message per pass of PX4's slowest link loop (a
telemetry radio's): the 11 PARAM_VALUEs of a list take 0.11 s."""
YAW_RESET_AGAIN_S = 1.0
"""EKF2 resets its yaw to a sample with a new reset_counter only while EV yaw fusion runs
(ev_yaw_control.cpp); it stops after 400 ms without a sample (ev_control.cpp, 2 x EV_MAX_INTERVAL) and
restarts, on the ground, with a fusion clipped to the heading gate at most once a second (yaw_fusion.cpp):
a heading after a gap crept in at about 0.5 deg/s. Measured on PX4 SITL (px4_probe.py realign): 90 deg
with a new counter, stream continuous: 0.20 s to 1 deg; after a 1 s gap: not within 12 s; after a 1 s gap
with the counter changed again 1 s later: 1.22 s. A second change on a running stream resets to the
heading EKF2 already took: harmless."""


class PX4(Autopilot):
    kind = AutopilotKind.PX4
    params_bytewise = True
    send_spacing_s = SEND_SPACING_S
    yaw_reset_again_s = YAW_RESET_AGAIN_S
    firmware_caveat = ("service.autopilot px4: tested against PX4 SITL (SIH on the ground, the carried heading for an hour), not on a "
                       "vehicle; service.stillness must sit above the vehicle's rate noise and EKF2's velocity wander (docs/service.md, "
                       "Measured on PX4 SITL)")
    unaided_yaw = ("PX4 EKF2 with EKF2_MAG_TYPE=5 stops fusing vision yaw 0.4 s after our last sample and then drifts with its own "
                   "gyro (4.5 deg within 36 min on PX4 SITL)")

    def heading_message(self, mav, usec, heading_deg, sigma_deg, reset_counter, sysid, compid, command_ok):
        """command_ok: whether PX4 accepted MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE (None: not yet known);
        refused, the heading goes as ODOMETRY."""
        if command_ok is False:
            return injection.odometry(mav, usec, heading_deg, sigma_deg, reset_counter)
        return injection.external_attitude_command(mav, sysid, compid or 1, heading_deg, sigma_deg)


AUTOPILOTS: dict[AutopilotKind, Autopilot] = {a.kind: a for a in (ArduPilot(), PX4())}


def autopilot_for(name: str) -> Autopilot:
    """The strategy for service.autopilot (validated on load: ardupilot or px4)."""
    try:
        return AUTOPILOTS[AutopilotKind(name)]
    except ValueError:
        raise ValueError(f"service.autopilot: {name!r} is not one of {', '.join(AutopilotKind)}") from None
