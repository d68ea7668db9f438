"""What differs between the autopilots the service feeds (service.autopilot): one strategy object each, so
no other module branches on the autopilot's name.

- ArduPilot: the heading goes as VISION_POSITION_ESTIMATE (yaw only, EK3_SRC1_YAW = 6); a new heading
  replacing ours is snapped in by switching EKF3 to source set 2 and back (injector.py); parameters are
  real-valued on the wire.
- PX4: the heading goes as MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE, or as ODOMETRY when the autopilot has
  refused that command; its parameters are encoded bytewise (param_server.py); no source switch.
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

    def heading_message(self, mav, usec, heading_deg, sigma_deg, reset_counter, sysid, compid, command_ok):
        return injection.vision_position_estimate(mav, usec, heading_deg, sigma_deg, reset_counter)


class PX4(Autopilot):
    kind = AutopilotKind.PX4
    params_bytewise = True
    firmware_caveat = ("service.autopilot px4: tested against PX4 SITL in part; a re-alignment did not take there, QGC's parameter list "
                       "and acks lose messages through PX4's forwarding, and the stillness limit must exceed the vehicle's rate noise "
                       "(docs/service.md, Measured on PX4 SITL)")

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
