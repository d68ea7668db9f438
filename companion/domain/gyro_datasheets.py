"""The gyro parts north-finder has drivers for, and their data-sheet noise figures.

These are the figures the estimator's priors and the ordered schedule's dwell fall back to when the config
gives no measured (`north-finder allan`) figures of the unit itself. Each figure names where it comes from;
a figure a data sheet does not give is marked as our assumption. Conventions as in sim/noise_profile.py:
white noise as the angle random walk in deg/sqrt(s) (written deg/s/sqrt(Hz); ARW in deg/sqrt(h) / 60): a
data sheet's one-sided rate noise spectral density D is D / sqrt(2) here (the ADIS16470's sheet gives both),
bias instability as the Allan-deviation floor (deg/s), g-sensitivity as the 1-sigma linear-acceleration
effect on the bias (deg/s/g).
"""

from dataclasses import dataclass

from companion.domain.exceptions import MethodInputError


@dataclass(frozen=True)
class GyroFigures:
    """One part's noise figures with their sources (text, for docs and the recording's `sensors` block)."""

    part: str
    display_name: str
    white_noise_dps_rthz: float
    bias_instability_dps: float
    g_sensitivity_dps_per_g: float
    sources: tuple[str, ...]
    cross_axis_max: float = 0.0
    """The data sheet's cross-axis sensitivity (or axis-to-axis misalignment) limit as a fraction: the
    carousel's sigma carries the rotation of the gyro's axes about z it allows (northfinding/methods.py
    alignment_floor_sd_deg)."""

    def as_metadata(self) -> dict:
        """What a recording's `sensors` block states of the part's data-sheet figures."""
        return {
            "white_noise_dps_rthz": self.white_noise_dps_rthz,
            "bias_instability_dps": self.bias_instability_dps,
            "g_sensitivity_dps_per_g": self.g_sensitivity_dps_per_g,
            "cross_axis_max": self.cross_axis_max,
            "sources": list(self.sources),
        }


MPU9250 = GyroFigures(
    "mpu9250", "MPU-9250", 7.07e-3, 2.22e-3, 0.1,
    ("TDK PS-MPU-9250A-01 rev 1.1 Table 1: rate noise spectral density 0.01 deg/s/sqrt(Hz) (one-sided: ARW 0.01 / sqrt(2) = 7.07e-3), "
     "linear acceleration sensitivity 0.1 deg/s/g",
     "bias instability: not in the data sheet; Hayashi & Terada 2026 Appendix A.2's measured floor 2.22e-3 deg/s (8 deg/h)",
     "cross-axis sensitivity +-2 % (Table 1)"),
    cross_axis_max=0.02,
)
ICM42688P = GyroFigures(
    "icm42688p", "ICM-42688-P", 1.98e-3, 1.39e-3, 0.05,
    ("TDK DS-000347 (ICM-42688-P data sheet) rev 1.x Table 1: gyroscope rate noise spectral density 0.0028 deg/s/sqrt(Hz) "
     "(one-sided: ARW 0.0028 / sqrt(2) = 1.98e-3)",
     "bias instability: not in the data sheet; our assumption 5 deg/h (1.39e-3 deg/s) for a consumer MEMS gyro of this class",
     "g-sensitivity: not in the data sheet; our assumption 0.05 deg/s/g (half the MPU-9250's data-sheet figure)",
     "cross-axis sensitivity +-1.25 % (Table 1)"),
    cross_axis_max=0.0125,
)
ADIS16470 = GyroFigures(
    "adis16470", "ADIS16470", 0.34 / 60.0, 8.0 / 3600.0, 0.009,
    ("Analog Devices ADIS16470 data sheet Rev. C, Table 1: angle random walk 0.34 deg/sqrt(h) (5.67e-3 deg/s/sqrt(Hz)), "
     "in-run bias stability 8 deg/h (2.22e-3 deg/s), linear acceleration effect on bias 0.009 deg/s/g",
     "axis-to-axis misalignment +-0.05 deg (8.7e-4 rad)"),
    cross_axis_max=8.7e-4,
)
PARTS = {f.part: f for f in (MPU9250, ICM42688P, ADIS16470)}
PART_NAMES = tuple(PARTS)


def figures_for(part: str) -> GyroFigures:
    """The data-sheet figures of a part by its config name (mpu9250, icm42688p, adis16470) or display name."""
    key = str(part).lower().replace("-", "").replace("_", "")
    for f in PARTS.values():
        if key in (f.part, f.display_name.lower().replace("-", "")):
            return f
    raise KeyError(f"unknown gyro part {part!r}; known: {', '.join(PART_NAMES)}")


G_SENSITIVITY_KEY = "gyro_g_sensitivity_dps_per_g"
PART_KEY = "gyro"
SUPPLY_HINT = "give it with --gyro-g-sensitivity X (deg/s/g) or --gyro-part NAME"
"""How `replay` and `analyze` supply what a recording's `sensors` block lacks (cli.py)."""


def part_figures(sensors: dict) -> GyroFigures | None:
    """The data-sheet figures of the gyro part a recording's `sensors` block names (its `gyro`: the part's
    name, or a mapping with `part`); None when it names none. KeyError (figures_for) for a part not known."""
    part = sensors.get(PART_KEY)
    name = part.get("part") if isinstance(part, dict) else part
    return None if name is None else figures_for(str(name))


def g_sensitivity_from_sensors(sensors: dict | None) -> tuple[float, str]:
    """The gyro g-sensitivity prior a recording's `sensors` block gives, and where it came from: its
    `gyro_g_sensitivity_dps_per_g` (the config's or a simulated unit's figure), else the data-sheet figure
    of its `gyro` part. A recording that gives neither is refused: the prior is a property of the gyro,
    and there is no part-independent default."""
    sensors = sensors or {}
    value = sensors.get(G_SENSITIVITY_KEY)
    if value is not None:
        return float(value), ""
    try:
        f = part_figures(sensors)
    except KeyError as exc:
        raise MethodInputError(f"recording.yaml sensors: {exc.args[0]}, and it gives no sensors.{G_SENSITIVITY_KEY}: "
                               f"method 'kalman' needs the gyro's g-sensitivity; {SUPPLY_HINT}") from None
    if f is not None:
        return f.g_sensitivity_dps_per_g, f"g-sensitivity prior: {f.display_name} data sheet {f.g_sensitivity_dps_per_g} deg/s/g (recording does not give {G_SENSITIVITY_KEY})"
    raise MethodInputError(f"recording.yaml sensors gives neither sensors.{G_SENSITIVITY_KEY} nor sensors.{PART_KEY} (the part): "
                           f"method 'kalman' needs the gyro's g-sensitivity; {SUPPLY_HINT} (known parts: {', '.join(PART_NAMES)})")


def supplied_gyro(sensors: dict, part: str | None = None, g_sensitivity_dps_per_g: float | None = None) -> tuple[dict, str]:
    """A copy of a recording's `sensors` with the gyro a user names for it (`replay`/`analyze`
    --gyro-part / --gyro-g-sensitivity), and a note saying what it replaced. `part` sets `gyro` and drops
    the recording's own figure, so that the part's data-sheet figure is the prior; the figure sets
    `gyro_g_sensitivity_dps_per_g`. Neither given: the sensors unchanged, no note."""
    if part is None and g_sensitivity_dps_per_g is None:
        return sensors, ""
    if part is not None and g_sensitivity_dps_per_g is not None:
        raise MethodInputError("give --gyro-part or --gyro-g-sensitivity, not both")
    out = dict(sensors)
    had = f"the recording gives {G_SENSITIVITY_KEY} {sensors[G_SENSITIVITY_KEY]!r}" if sensors.get(G_SENSITIVITY_KEY) is not None \
        else f"the recording gives gyro {sensors[PART_KEY]!r}" if sensors.get(PART_KEY) is not None else "the recording gives neither"
    if part is not None:
        f = figures_for(part)
        out[PART_KEY] = f.display_name
        out.pop(G_SENSITIVITY_KEY, None)
        return out, f"g-sensitivity prior from --gyro-part {f.part}: {f.display_name} data sheet {f.g_sensitivity_dps_per_g} deg/s/g ({had})"
    assert g_sensitivity_dps_per_g is not None
    if not (g_sensitivity_dps_per_g >= 0.0 and g_sensitivity_dps_per_g < float("inf")):
        raise MethodInputError(f"--gyro-g-sensitivity must be a finite number >= 0, got {g_sensitivity_dps_per_g!r}")
    out[G_SENSITIVITY_KEY] = float(g_sensitivity_dps_per_g)
    return out, f"g-sensitivity prior from --gyro-g-sensitivity: {g_sensitivity_dps_per_g:g} deg/s/g ({had})"
