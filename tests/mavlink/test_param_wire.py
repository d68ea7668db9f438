"""A parameter's value on the wire: PX4's bytewise integers, ArduPilot's C-cast ones."""

import struct

import pytest

from companion.mavlink import enums as mavlink
from companion.mavlink.param_wire import from_wire, to_wire


def test_px4_sends_an_int32_parameter_as_its_bytes_so_8_is_a_tiny_float():
    raw = struct.unpack("<f", struct.pack("<i", 8))[0]         # what PX4 sends for EKF2_EV_CTRL = 8
    assert raw < 1e-40
    assert from_wire(raw, mavlink.MAV_PARAM_TYPE_INT32, bytewise=True) == 8.0
    assert to_wire(8, mavlink.MAV_PARAM_TYPE_INT32, bytewise=True) == raw
    assert from_wire(raw, mavlink.MAV_PARAM_TYPE_INT32, bytewise=False) == raw      # read C-cast it is ~0, not 8


def test_floats_and_ardupilot_values_pass_as_they_are():
    assert from_wire(0.05, mavlink.MAV_PARAM_TYPE_REAL32, bytewise=True) == 0.05
    assert to_wire(6, mavlink.MAV_PARAM_TYPE_INT8, bytewise=False) == 6.0
    minus_one = to_wire(-1, mavlink.MAV_PARAM_TYPE_INT32, bytewise=True)   # its bytes are a NaN's
    assert struct.pack("<f", minus_one) == struct.pack("<i", -1) and from_wire(minus_one, mavlink.MAV_PARAM_TYPE_INT32, True) == -1.0


def test_a_fraction_for_an_int32_parameter_is_refused():
    with pytest.raises(ValueError, match="whole"):
        to_wire(0.5, mavlink.MAV_PARAM_TYPE_INT32, bytewise=True)
