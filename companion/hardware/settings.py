"""The `pi:` section of the service config: buses, addresses, filters, pins and mounting of Appendix A's rig.

Every field is checked when loaded and an error names the file and dotted key. Defaults are the wiring
in docs/deploy.md; nothing that depends on the individual rig is guessed (the gyro's g-sensitivity
figure for the estimator has to be stated).
"""

from dataclasses import dataclass

from companion.hardware.adxl355 import Adxl355Settings
from companion.hardware.axes import mounting_matrix
from companion.hardware.gpio_stepper import StepperWiring
from companion.hardware.mpu9250 import Mpu9250Settings
from companion.yaml_fields import Fields

BUS_PINS = frozenset({2, 3, 7, 8, 9, 10, 11})


@dataclass(frozen=True)
class RigSettings:
    gyro: Mpu9250Settings
    accel: Adxl355Settings
    roll: StepperWiring
    pitch: StepperWiring
    yaw: StepperWiring
    sample_rate_hz: float
    gyro_g_sensitivity_dps_per_g: float

    def sensors_metadata(self) -> dict:
        """What the recording states about the rig's parts."""
        return {
            "gyro": "MPU-9250", "accelerometer": "ADXL355", "turntable": "3 x 28BYJ-48",
            "gyro_g_sensitivity_dps_per_g": self.gyro_g_sensitivity_dps_per_g,
            "gyro_dlpf_cfg": self.gyro.dlpf_cfg, "accel_odr_hz": self.accel.output_rate_hz,
        }


def _checked(f: Fields, build, what: str):
    try:
        return build()
    except ValueError as exc:
        raise f.error(what, str(exc)) from None


def _axes(f: Fields, default) -> tuple[str, str, str]:
    axes = f.raw("axes", list(default))
    _checked(f, lambda: mounting_matrix(axes), "axes")
    return tuple(str(a) for a in axes)


def _stepper(f: Fields, name: str, default_lines, steps_per_rev: int) -> StepperWiring:
    lines = f.raw("lines", list(default_lines))
    if not isinstance(lines, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in lines):
        raise f.error("lines", f"must be a list of four GPIO line offsets, got {lines!r}")
    wiring = _checked(f, lambda: StepperWiring(
        name=name,
        chip=f.text("chip", "/dev/gpiochip0"),
        lines=tuple(lines),
        mode=f.text("mode", "full", choices=("full", "half")),
        steps_per_rev=f.integer("steps_per_rev", steps_per_rev, min_value=1),
        step_period_s=f.number("step_period_s", 0.01, positive=True),
        reversed=f.boolean("reversed", False),
    ), "lines")
    f.reject_unknown()
    return wiring


def rig_settings_from_fields(f: Fields) -> RigSettings:
    g = f.section("gyro", {})
    gyro = _checked(g, lambda: Mpu9250Settings(
        i2c_bus=g.integer("i2c_bus", 1, min_value=0),
        address=g.integer("address", 0x68),
        dlpf_cfg=g.integer("dlpf_cfg", 3),
        sample_rate_divider=g.integer("sample_rate_divider", 9),
        axes=_axes(g, ("x", "-y", "-z")),
    ), "address")
    g.reject_unknown()
    a = f.section("accel", {})
    accel = _checked(a, lambda: Adxl355Settings(
        transport=a.text("transport", "spi", choices=("spi", "i2c")),
        spi_bus=a.integer("spi_bus", 0, min_value=0),
        spi_device=a.integer("spi_device", 0, min_value=0),
        spi_speed_hz=a.integer("spi_speed_hz", 5_000_000),
        i2c_bus=a.integer("i2c_bus", 1, min_value=0),
        i2c_address=a.integer("i2c_address", 0x1D),
        odr_lpf=a.integer("odr_lpf", 5),
        hpf_corner=a.integer("hpf_corner", 0),
        temp_intercept_lsb=a.number("temp_intercept_lsb", 1885.0),
        axes=_axes(a, ("x", "-y", "-z")),
    ), "transport")
    a.reject_unknown()
    st = f.section("steppers", {})
    roll = _stepper(st.section("roll", {}), "roll", (17, 18, 27, 22), 512)
    pitch = _stepper(st.section("pitch", {}), "pitch", (23, 24, 25, 12), 512)
    yaw = _stepper(st.section("yaw", {}), "yaw", (5, 6, 13, 19), 2048)
    st.reject_unknown()
    for w in (roll, pitch, yaw):
        clash = sorted(set(w.lines) & BUS_PINS) if w.chip == "/dev/gpiochip0" else []
        if clash:
            raise st.error(w.name, f"lines {clash} are I2C1/SPI0 pins (GPIO 2, 3, 7-11) the sensors use")
    used = [(w.chip, line) for w in (roll, pitch, yaw) for line in w.lines]
    if len(set(used)) != len(used):
        raise st.error("yaw", "two motors share a GPIO line")
    rate = f.number("sample_rate_hz", 100.0, positive=True)
    settings = _checked(f, lambda: RigSettings(
        gyro, accel, roll, pitch, yaw, rate, f.number("gyro_g_sensitivity_dps_per_g", min_value=0.0),
    ), "sample_rate_hz")
    for name, device_rate in (("gyro.sample_rate_divider", gyro.output_rate_hz), ("accel.odr_lpf", accel.output_rate_hz)):
        if device_rate < rate:
            raise f.error("sample_rate_hz", f"{rate} Hz is faster than {name} gives ({device_rate} Hz)")
    f.reject_unknown()
    return settings
