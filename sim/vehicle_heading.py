"""The turntable base's true heading, shared by everything that simulates one body.

The simulated rig (sim/world.py) and the simulated autopilot (sim/autopilot.py) read and turn the same
object, so a vehicle that turns turns the rig with it; with a real ArduPilot SITL the service feeds it
from SITL's SIMSTATE / SIM_STATE (the simulation's own true attitude), so "truth" means the same thing
for the rig and for SITL's vehicle. heading_deg is of the turntable's yaw-0 mark (the sensor x axis with
the yaw stage approached positively to index 0: the vehicle's heading plus the mount offset), whatever
the stages do; rate_dps the rotation rate about NED down.
"""

import math
from dataclasses import dataclass

from companion.northfinding.circular import wrap_360


@dataclass
class BaseHeading:
    heading_deg: float
    rate_dps: float = 0.0
    source: str = "scenario"
    updates: int = 0

    def advance(self, rate_dps: float, dt_s: float) -> None:
        """Turn at rate_dps for dt_s (the simulated autopilot's scripted rotations)."""
        self.rate_dps = float(rate_dps)
        self.heading_deg = wrap_360(self.heading_deg + rate_dps * dt_s)

    def set_from_vehicle(self, vehicle_yaw_rad: float, yaw_rate_rad_s: float, mount_yaw_offset_deg: float, source: str) -> None:
        """A SITL truth message: the vehicle's true yaw (rad, NED) and rate; the base is offset by the mount."""
        if not (math.isfinite(vehicle_yaw_rad) and math.isfinite(yaw_rate_rad_s)):
            return
        self.heading_deg = wrap_360(math.degrees(vehicle_yaw_rad) + mount_yaw_offset_deg)
        self.rate_dps = math.degrees(yaw_rate_rad_s)
        self.source = source
        self.updates += 1


def sitl_truth_listener(truth: BaseHeading, mount_yaw_offset_deg: float, autopilot_system: int | None = None):
    """A message hook for the service: SIMSTATE (ardupilotmega), SIM_STATE (common) or, from PX4 SIH,
    HIL_STATE_QUATERNION from the autopilot set the base heading."""

    def on_message(msg) -> None:
        t = msg.get_type()
        if autopilot_system is not None and msg.get_srcSystem() != autopilot_system:
            return
        if t == "SIMSTATE":
            truth.set_from_vehicle(float(msg.yaw), float(msg.zgyro), mount_yaw_offset_deg, "SIMSTATE")
        elif t == "SIM_STATE":
            truth.set_from_vehicle(float(msg.yaw), float(msg.zgyro), mount_yaw_offset_deg, "SIM_STATE")
        elif t == "HIL_STATE_QUATERNION":  # PX4 SIH's ground truth (vehicle_attitude_groundtruth)
            w, x, y, z = (float(v) for v in msg.attitude_quaternion)
            yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
            truth.set_from_vehicle(yaw, float(msg.yawspeed), mount_yaw_offset_deg, "HIL_STATE_QUATERNION")

    return on_message
