"""A parameter's value as PARAM_VALUE / PARAM_SET carry it in their float field.

ArduPilot sends every value C-cast (an integer 8 as 8.0) whatever param_type says. PX4 (and MAVLink's
default) sends an integer parameter bytewise: the int32's four bytes are the float's, so EKF2_EV_CTRL = 8
arrives as the float 1.1e-44, and PX4 refuses a PARAM_SET whose param_type is not the parameter's own
("param types mismatch", src/modules/mavlink/mavlink_parameters.cpp: an INT32 parameter takes only
MAV_PARAM_TYPE_INT32, a float one only MAV_PARAM_TYPE_REAL32) and then sends no PARAM_VALUE back.
PX4's parameters are INT32 or REAL32 only.
"""

import struct

from companion.mavlink.enums import MAV_PARAM_TYPE_INT32


def from_wire(raw: float, param_type: int, bytewise: bool) -> float:
    """The value a PARAM_VALUE's (or PARAM_SET's) float carries."""
    if bytewise and param_type == MAV_PARAM_TYPE_INT32:
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return float(raw)


def to_wire(value: float, param_type: int, bytewise: bool) -> float:
    """The float a PARAM_SET carries for value (from_wire's inverse); an INT32 value must be whole."""
    if bytewise and param_type == MAV_PARAM_TYPE_INT32:
        if value != int(value):
            raise ValueError(f"an INT32 parameter's value must be whole, not {value!r}")
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)
