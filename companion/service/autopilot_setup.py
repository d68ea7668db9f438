"""`north-finder setup-autopilot`: read the autopilot parameters the heading injection needs and, only when
asked, set them (PARAM_SET, then read back).

ArduPilot / ArduSub (EKF3 with external-nav yaw): AHRS_EKF_TYPE = 3, VISO_TYPE = 1 (MAVLink; takes
effect after a reboot), EK3_SRC1_YAW = 6 (ExternalNav), EK3_SRC2_YAW = 0 (None: EKF3 re-initialises
its yaw from external nav only when the yaw source type changes, so the service's re-alignment switches
to source set 2 and back; with 6 in both sets the switch resets nothing and the EKF slews at ~3.5 deg/s
instead, measured on SITL), VISO_YAW_M_NSE <= 0.05 rad (its floor on our angle noise; EKF3 then floors
it at 5 deg per sample anyway, AP_NavEKF3_Measurements.cpp). PX4 (EKF2): EKF2_EV_CTRL = 8
(yaw only), EKF2_EV_NOISE_MD = 0 (use the message's covariance), EKF2_MAG_TYPE = 5 (None; takes effect
after a reboot: with the magnetometer aligning the yaw, EKF2 starts our yaw only through its heading gate
against the magnetometer's, so a compass off by more than the gate keeps our heading out,
ev_yaw_control.cpp), EKF2_EVA_NOISE <= 0.05 rad (the parameter's minimum, EKF2's floor on our angle
noise; 0.1 by default). PX4's integer parameters travel
bytewise and a PARAM_SET must carry the parameter's own type (companion/mavlink/param_wire.py), so a value
is decoded with the type its PARAM_VALUE gave and set with that type.
"""

from dataclasses import dataclass
from typing import Callable

from companion.mavlink.enums import MAV_PARAM_TYPE_REAL32
from companion.mavlink.param_wire import from_wire, to_wire


@dataclass(frozen=True)
class Wanted:
    name: str
    value: float
    at_most: bool = False
    needs_reboot: bool = False

    def ok(self, current: float | None) -> bool:
        if current is None:
            return False
        return current <= self.value + 1e-6 if self.at_most else abs(current - self.value) < 1e-6


WANTED = {
    "ardupilot": (Wanted("AHRS_EKF_TYPE", 3), Wanted("VISO_TYPE", 1, needs_reboot=True), Wanted("EK3_SRC1_YAW", 6),
                  Wanted("EK3_SRC2_YAW", 0), Wanted("VISO_YAW_M_NSE", 0.05, at_most=True)),
    "px4": (Wanted("EKF2_EV_CTRL", 8), Wanted("EKF2_EV_NOISE_MD", 0), Wanted("EKF2_MAG_TYPE", 5, needs_reboot=True),
            Wanted("EKF2_EVA_NOISE", 0.05, at_most=True)),
}


@dataclass(frozen=True)
class ParamCheck:
    name: str
    current: float | None
    wanted: Wanted
    set_to: float | None

    @property
    def ok(self) -> bool:
        return self.wanted.ok(self.current)


def setup_autopilot(link, vehicle, poll: Callable[[], None], clock, autopilot: str, apply: bool, timeout_s: float = 10.0) -> list[ParamCheck]:
    """Wait for the autopilot, read each wanted parameter, set the wrong ones when apply, read back."""
    deadline = clock.monotonic_s() + timeout_s
    while vehicle.sysid is None:
        if clock.monotonic_s() > deadline:
            raise TimeoutError(f"no autopilot HEARTBEAT on {link.url} within {timeout_s:g} s")
        poll()
        clock.sleep_s(0.05)
    mav = link.mav
    from companion.service.autopilots import autopilot_for  # here: autopilots.py imports WANTED from this module

    bytewise = autopilot_for(autopilot).params_bytewise

    def read(name: str) -> float | None:
        vehicle.params.pop(name, None)
        link.send(mav.param_request_read_encode(vehicle.sysid, vehicle.compid, name.encode(), -1))
        end = clock.monotonic_s() + 2.0
        while name not in vehicle.params and clock.monotonic_s() < end:
            poll()
            clock.sleep_s(0.05)
        if name not in vehicle.params:
            return None
        return from_wire(vehicle.params[name], vehicle.param_types.get(name, MAV_PARAM_TYPE_REAL32), bytewise)

    out = []
    for w in WANTED[autopilot]:
        current = read(w.name)
        set_to = None
        if apply and current is not None and not w.ok(current):
            # ArduPilot takes every value as REAL32; PX4 only the parameter's own type (its PARAM_VALUE's)
            kind = vehicle.param_types.get(w.name, MAV_PARAM_TYPE_REAL32) if bytewise else MAV_PARAM_TYPE_REAL32
            link.send(mav.param_set_encode(vehicle.sysid, vehicle.compid, w.name.encode(), to_wire(w.value, kind, bytewise), kind))
            set_to = w.value
            current = read(w.name)
        out.append(ParamCheck(w.name, current, w, set_to))
    return out
