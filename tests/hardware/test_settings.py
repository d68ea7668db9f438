import pytest
from hw_support import rig_settings

from companion.domain.exceptions import ConfigError


def test_defaults_are_the_documented_wiring():
    s = rig_settings()
    assert s.gyro.address == 0x68 and s.accel.transport == "spi"
    assert s.yaw.steps_per_rev == 2048 and s.roll.steps_per_rev == 512


@pytest.mark.parametrize("pi,key", [
    ({"gyro": {"address": 0x70}}, "pi.gyro.address"),
    ({"gyro": {"axes": ["x", "y", "-z"]}}, "pi.gyro.axes"),
    ({"gyro": {"axes": ["x", "x", "z"]}}, "pi.gyro.axes"),
    ({"accel": {"transport": "usb"}}, "pi.accel.transport"),
    ({"steppers": {"yaw": {"lines": [17, 6, 13, 19]}}}, "pi.steppers.yaw"),
    ({"steppers": {"roll": {"lines": [1, 2]}}}, "pi.steppers.roll.lines"),
    ({"gyro": {"dlpf_cfg": 3, "colour": 1}}, "pi.gyro.colour"),
    ({"steppers": {"pitch": {"lines": [23, 24, 25, 8]}}}, "pi.steppers.pitch"),
])
def test_bad_keys_are_named(pi, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        rig_settings(**pi)


def test_g_sensitivity_figure_is_required():
    from companion.hardware.settings import rig_settings_from_fields
    from companion.domain.yaml_fields import Fields

    with pytest.raises(ConfigError, match="gyro_g_sensitivity_dps_per_g"):
        rig_settings_from_fields(Fields({}, "test.yaml", "pi"))
