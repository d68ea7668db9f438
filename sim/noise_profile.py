"""Sensor noise profiles (YAML in config/noise-profiles/): the error model of the simulated gyro and accelerometer.

Conventions: white noise as the angle random walk N (deg/sqrt(s), written deg/s/sqrt(Hz)): the Allan
deviation at tau = 1 s, per-sample s.d. N / sqrt(dt), a mean over T has s.d. N / sqrt(T). A data sheet's
"rate noise (spectral) density" D is a one-sided amplitude density, and N = D / sqrt(2) (a mean over T
has s.d. D / sqrt(2 T)): the ADIS16470 data sheet (Rev. C, Table 1) gives both, rate noise density
0.008 deg/s/sqrt(Hz) and angle random walk 0.34 deg/sqrt(h) = 5.67e-3 deg/sqrt(s), and 0.008 / 5.67e-3 =
1.41 = sqrt(2). So a profile built from a data sheet's density (icm42688p, datasheet-mpu9250) holds
D / sqrt(2); one from an ARW or a measured Allan curve (adis16470, tactical-mems, paper-mpu9250) holds
it as given. The accelerometer's white noise keeps the data sheet's density as given (not converted); bias instability as the Allan-deviation floor value (IEEE Std 952's B
is this floor divided by 0.664); rate random walk K in deg/s/sqrt(s) (Allan deviation K sqrt(tau/3)).
Per-unit constants (initial bias, scale factor, misalignment, g-sensitivity) are maxima from which each
simulated unit draws its own values, uniformly, with the seed.

The accelerometer's own calibration (its true Eq. 3 offset and scale, each linear in temperature) is
drawn per unit the same way: a class calibration (`accel.unit_calibration.class_calibration`, a
calibration file, the shipped Table 1 by name) plus, per axis, a uniform draw within +-spread of each of
the four terms. So the simulated sensor's truth is not the estimator's default model: a run that keeps
the default (the shipped Table 1) sees the mismatch a real uncalibrated unit would show, and a run with
`north-finder calibrate`'s file of the same simulated unit does not.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from companion.domain.exceptions import ConfigError
from companion.domain.shipped import shipped_config_dir
from companion.domain.yaml_fields import Fields, load_yaml_mapping
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.storage.calibration_file import load_accel_calibration
from sim.stage_vibration import GyroSignalChain, StageVibration

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class GyroNoise:
    lsb_per_dps: float | None
    range_dps: float
    initial_bias_max_dps: float
    white_noise_dps_rthz: Vec3
    bias_instability_dps: Vec3
    rate_random_walk_dps_rts: Vec3
    temp_coefficient_dps_per_c: Vec3
    scale_factor_error_max: float
    misalignment_max_rad: float
    g_sensitivity_max_dps_per_g: float
    outlier_probability: float
    outlier_magnitude_dps: float
    vibration_noise_dps: float
    """Legacy broadband term: white, per sample at the simulation rate, whenever a coil is energised
    (an assumption that depends on no step rate or filter; 0 where stage_vibration models the stage)."""
    stage_vibration: StageVibration = StageVibration()
    """The stage's shaking while its stepper turns (sim/stage_vibration.py): tones at the electrical
    frequency's harmonics and a named broadband density."""
    signal_chain: GyroSignalChain | None = None
    """The chip's filters, ODR and the driver's decimation (None: a recorded sample is the exact mean of
    its interval, a boxcar)."""

    @property
    def g_sensitivity_sd_dps_per_g(self) -> float:
        """S.d. of the per-unit g-sensitivity draw (uniform within +-max, world.py): what a recording states."""
        return float(self.g_sensitivity_max_dps_per_g / np.sqrt(3.0))


@dataclass(frozen=True)
class AccelUnitCalibration:
    """Where each simulated unit's true Eq. 3 model comes from: the class model plus a uniform per-axis
    draw within +-spread of each term (offset intercept g, offset slope g/degC, scale intercept -, scale
    slope 1/degC). Spreads are unit-to-unit tolerances from the part's data sheet (the profile says which)."""

    class_model: AccelTemperatureModel
    offset_spread_g: float
    offset_slope_spread_g_per_c: float
    scale_spread: float
    scale_slope_spread_per_c: float

    def draw(self, rng: np.random.Generator) -> AccelTemperatureModel:
        """One unit's true model; draws 12 numbers from rng (in this order, so a seed names one unit)."""
        c = self.class_model
        d = rng.uniform(-1.0, 1.0, (4, 3))
        return AccelTemperatureModel(
            offset_slope_g_per_c=tuple(np.asarray(c.offset_slope_g_per_c) + d[0] * self.offset_slope_spread_g_per_c),
            offset_intercept_g=tuple(np.asarray(c.offset_intercept_g) + d[1] * self.offset_spread_g),
            scale_slope_per_c=tuple(np.asarray(c.scale_slope_per_c) + d[2] * self.scale_slope_spread_per_c),
            scale_intercept=tuple(np.asarray(c.scale_intercept) + d[3] * self.scale_spread),
        )


@dataclass(frozen=True)
class AccelNoise:
    lsb_per_g: float | None
    range_g: float
    white_noise_mps2_rthz: Vec3
    bias_instability_mps2: Vec3
    random_walk_mps2_rts: Vec3
    vibration_noise_mps2: float
    unit_calibration: AccelUnitCalibration


@dataclass(frozen=True)
class NoiseProfile:
    name: str
    description: str
    gyro: GyroNoise
    accel: AccelNoise
    temperature_sensor_noise_c: float


def profile_path(name_or_path) -> Path:
    """A profile by name (shipped config/noise-profiles/NAME.yaml) or by file path."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    candidate = shipped_config_dir() / "noise-profiles" / f"{name_or_path}.yaml"
    if not candidate.is_file():
        known = sorted(x.stem for x in (shipped_config_dir() / "noise-profiles").glob("*.yaml"))
        raise ConfigError(f"unknown noise profile {name_or_path!r}; shipped profiles: {', '.join(known)}")
    return candidate


def available_profiles() -> list[str]:
    return sorted(x.stem for x in (shipped_config_dir() / "noise-profiles").glob("*.yaml"))


def load_noise_profile(name_or_path) -> NoiseProfile:
    path = profile_path(name_or_path)
    root = Fields(load_yaml_mapping(path), str(path))
    g = root.section("gyro")
    gyro = GyroNoise(
        lsb_per_dps=_optional_positive(g, "lsb_per_dps"),
        range_dps=g.number("range_dps", positive=True),
        initial_bias_max_dps=g.number("initial_bias_max_dps", min_value=0.0),
        white_noise_dps_rthz=g.vector3("white_noise_dps_rthz", min_value=0.0),
        bias_instability_dps=g.vector3("bias_instability_dps", min_value=0.0),
        rate_random_walk_dps_rts=g.vector3("rate_random_walk_dps_rts", min_value=0.0),
        temp_coefficient_dps_per_c=g.vector3("temp_coefficient_dps_per_c"),
        scale_factor_error_max=g.number("scale_factor_error_max", min_value=0.0, max_value=0.5),
        misalignment_max_rad=g.number("misalignment_max_rad", min_value=0.0, max_value=0.1),
        g_sensitivity_max_dps_per_g=g.number("g_sensitivity_max_dps_per_g", min_value=0.0),
        outlier_probability=g.number("outlier_probability", min_value=0.0, max_value=0.1),
        outlier_magnitude_dps=g.number("outlier_magnitude_dps", min_value=0.0),
        vibration_noise_dps=g.number("vibration_noise_dps", min_value=0.0),
        stage_vibration=_stage_vibration(g),
        signal_chain=_signal_chain(g),
    )
    g.reject_unknown()
    a = root.section("accel")
    accel = AccelNoise(
        lsb_per_g=_optional_positive(a, "lsb_per_g"),
        range_g=a.number("range_g", positive=True),
        white_noise_mps2_rthz=a.vector3("white_noise_mps2_rthz", min_value=0.0),
        bias_instability_mps2=a.vector3("bias_instability_mps2", min_value=0.0),
        random_walk_mps2_rts=a.vector3("random_walk_mps2_rts", min_value=0.0),
        vibration_noise_mps2=a.number("vibration_noise_mps2", min_value=0.0),
        unit_calibration=_unit_calibration(a.section("unit_calibration"), path),
    )
    a.reject_unknown()
    profile = NoiseProfile(
        name=root.text("name"),
        description=root.text("description", ""),
        gyro=gyro,
        accel=accel,
        temperature_sensor_noise_c=root.number("temperature_sensor_noise_c", min_value=0.0),
    )
    root.raw("sources", [])
    root.reject_unknown()
    return profile


def _unit_calibration(f: Fields, profile: Path) -> AccelUnitCalibration:
    """accel.unit_calibration: class_calibration (a shipped calibration by name, e.g. accel-table1, or a
    file path relative to the profile) and the four spreads, all required (facts of the part)."""
    name = f.text("class_calibration")
    shipped = shipped_config_dir() / f"{name}.yaml"
    path = shipped if shipped.is_file() else profile.parent / name
    if not path.is_file():
        raise f.error("class_calibration", f"no shipped calibration {name!r} and no file {path}")
    unit = AccelUnitCalibration(
        class_model=load_accel_calibration(path),
        offset_spread_g=f.number("offset_spread_g", min_value=0.0, max_value=0.5),
        offset_slope_spread_g_per_c=f.number("offset_slope_spread_g_per_c", min_value=0.0, max_value=0.01),
        scale_spread=f.number("scale_spread", min_value=0.0, max_value=0.2),
        scale_slope_spread_per_c=f.number("scale_slope_spread_per_c", min_value=0.0, max_value=0.01),
    )
    f.reject_unknown()
    return unit


def _stage_vibration(g: Fields) -> StageVibration:
    """gyro.stage_vibration (optional): electrical_harmonics_dps, a list of [x, y, z] amplitudes (deg/s)
    of harmonics 1, 2, .. of the electrical frequency; broadband_dps_rthz, a white density."""
    if not g.has("stage_vibration"):
        g.raw("stage_vibration", None)
        return StageVibration()
    f = g.section("stage_vibration")
    rows = f.raw("electrical_harmonics_dps", [])
    if not isinstance(rows, list):
        raise f.error("electrical_harmonics_dps", f"must be a list of [x, y, z] amplitudes, got {rows!r}")
    sub = Fields({f"{i}": r for i, r in enumerate(rows)}, f.where, f.key("electrical_harmonics_dps"))
    harmonics = tuple(sub.vector3(f"{i}", min_value=0.0) for i in range(len(rows)))
    out = StageVibration(harmonics, f.number("broadband_dps_rthz", 0.0, min_value=0.0))
    f.reject_unknown()
    return out


def _signal_chain(g: Fields) -> GyroSignalChain | None:
    """gyro.signal_chain (optional): odr_hz, aaf_bandwidth_hz / aaf_order, ui_bandwidth_hz / ui_order
    (null bandwidth: no such filter), fifo_mean (the driver's mean of the ODR samples)."""
    if not g.has("signal_chain"):
        g.raw("signal_chain", None)
        return None
    f = g.section("signal_chain")
    try:
        chain = GyroSignalChain(
            odr_hz=f.number("odr_hz", positive=True),
            aaf_bandwidth_hz=_optional_positive(f, "aaf_bandwidth_hz"),
            aaf_order=f.integer("aaf_order", 2, min_value=1, max_value=3),
            ui_bandwidth_hz=_optional_positive(f, "ui_bandwidth_hz"),
            ui_order=f.integer("ui_order", 1, min_value=1, max_value=3),
            fifo_mean=f.boolean("fifo_mean", True),
        )
    except ValueError as e:
        raise ConfigError(f"{f.where}: {e}") from None
    f.reject_unknown()
    return chain


def _optional_positive(f: Fields, name: str) -> float | None:
    if f.raw(name, None) is None:
        return None
    return f.number(name, positive=True)
