"""Recording formats v1 and v2: names, units, the sample columns and the metadata record of recording.yaml.

v2 (docs/recording-format.md) adds what a carousel and a gyro array need: a `table_rate_dps` column
(0 for a still dwell; the segment's mean yaw rate by the step count, signed, for a segment taken while the
yaw stage turns, whose `yaw_deg` then varies row by row) and, for an array of `gyro_count` chips, chip
k's gyro and temperature columns after chip 0's (which stay gx..gz, temp_c)."""

import math
from dataclasses import dataclass, field

import numpy as np

from companion.domain.exceptions import RecordingFormatError
from companion.northfinding.earth_rate import latitude_problem

FORMAT_NAME = "north-finder-recording"
FORMAT_VERSION = 2
"""The version this code writes for a recording that needs it (turning segments or a gyro array); a
recording of still dwells of one gyro is still written as v1, which every older reader reads."""
FORMAT_VERSIONS = (1, 2)
MAX_GYRO_COUNT = 16
"""Most gyro chips one recording may hold (a row then stays under MAX_LINE_BYTES: 16 chips is ~700 bytes)."""
META_FILE = "recording.yaml"
SAMPLES_FILE = "samples.csv"
MISSING_FILE = "missing-positions.jsonl"
RESTARTS_FILE = "restarts.jsonl"
SAMPLES_FILE_GZ = "samples.csv.gz"
COLUMNS = (
    "t_s", "lap", "position", "yaw_deg",
    "gx_dps", "gy_dps", "gz_dps",
    "ax_mps2", "ay_mps2", "az_mps2",
    "temp_c",
)
INDEX_COLUMNS = ("lap", "position")
TABLE_RATE_COLUMN = "table_rate_dps"


def columns_for(version: int, gyro_count: int = 1) -> tuple[str, ...]:
    """The samples.csv header of a recording: v1's COLUMNS, or v2's (table_rate_dps after yaw_deg, then
    chip k = 1..gyro_count-1's gk x/y/z and tempk_c after chip 0's temp_c)."""
    if version == 1:
        return COLUMNS
    chips = tuple(c for k in range(1, gyro_count) for c in (f"g{k}x_dps", f"g{k}y_dps", f"g{k}z_dps", f"temp{k}_c"))
    return COLUMNS[:4] + (TABLE_RATE_COLUMN,) + COLUMNS[4:] + chips


def layout_of(columns: tuple[str, ...]) -> "ColumnLayout":
    """Where each signal sits in a row of these columns."""
    return ColumnLayout(columns)


@dataclass(frozen=True)
class ColumnLayout:
    """Column indices of a samples.csv header (v1 or v2): t 0, lap 1, position 2, yaw 3, then (v2) the
    table rate, chip 0's gyro, the accelerometer, chip 0's temperature and the other chips'."""

    columns: tuple[str, ...]

    @property
    def version(self) -> int:
        return 2 if TABLE_RATE_COLUMN in self.columns else 1

    @property
    def rate(self) -> int | None:
        return 4 if self.version == 2 else None

    @property
    def gyro(self) -> int:
        return 4 if self.version == 1 else 5

    @property
    def accel(self) -> int:
        return self.gyro + 3

    @property
    def temp(self) -> int:
        return self.gyro + 6

    @property
    def gyro_count(self) -> int:
        return 1 + (len(self.columns) - self.temp - 1) // 4

    def chip_gyro(self, k: int) -> int:
        """First (x) column of chip k's gyro (k >= 1)."""
        return self.temp + 1 + 4 * (k - 1)
MAX_INDEX = 2**31 - 1
"""lap and position are whole numbers in 0..MAX_INDEX: they pass through float64 (exact to 2**53), int64
arrays and JSON, and a larger value would not survive (lap 1e19 came back as -9223372036854775808)."""
# Limits on what a recording (or a simulation writing one) may ask of memory; one place, shared.
MAX_SAMPLE_RATE_HZ = 10_000.0
"""Highest sample_rate_hz (the MPU-9250's gyro tops out at 8 kHz)."""
MAX_DWELL_S = 86_400.0
"""Longest dwell_s: one day."""
MAX_DWELL_SAMPLES = 1_000_000
"""Most samples one dwell may hold (about 2.8 h at 100 Hz): a dwell is the unit held in memory while reading."""
MAX_POSITIONS = 100_000
"""Most dwells one recording may hold (29 days of 25-s dwells); their summaries are what stays in memory."""
MAX_LINE_BYTES = 1024
"""Longest samples.csv line; ours are about 110 bytes."""
MAX_METADATA_BYTES = 1 << 20
"""Largest recording.yaml or restarts.jsonl read."""
UNITS = {"gyro": "deg/s", "accel": "m/s^2", "temperature": "degC", "yaw": "deg"}
_REQUIRED = ("format", "version", "sample_rate_hz", "latitude_deg", "dwell_s", "positions_per_lap", "yaw_step_deg", "units")
_OPTIONAL = ("sensors", "notes", "truth_heading_deg")
_REQUIRED_V2 = ("gyro_count",)


@dataclass(frozen=True)
class RecordingMeta:
    """The contents of recording.yaml. truth_heading_deg exists only in simulations; estimators never read it."""

    sample_rate_hz: float
    latitude_deg: float
    dwell_s: float
    positions_per_lap: int = 17
    yaw_step_deg: float = 22.5
    sensors: dict = field(default_factory=dict)
    notes: str = ""
    truth_heading_deg: float | None = None
    version: int = 1
    gyro_count: int = 1

    def __post_init__(self):
        if self.version not in FORMAT_VERSIONS or isinstance(self.version, bool):
            raise RecordingFormatError(f"{META_FILE}: unsupported version {self.version!r} (this code knows versions 1 and 2)")
        if not (isinstance(self.gyro_count, int) and not isinstance(self.gyro_count, bool) and 1 <= self.gyro_count <= MAX_GYRO_COUNT):
            raise RecordingFormatError(f"{META_FILE}: gyro_count must be an integer in 1..{MAX_GYRO_COUNT}, got {self.gyro_count!r}")
        if self.version == 1 and self.gyro_count != 1:
            raise RecordingFormatError(f"{META_FILE}: gyro_count {self.gyro_count} needs format version 2 (v1 holds one gyro)")
        _positive(self.sample_rate_hz, "sample_rate_hz")
        _positive(self.dwell_s, "dwell_s")
        _positive(self.yaw_step_deg, "yaw_step_deg")
        if self.sample_rate_hz > MAX_SAMPLE_RATE_HZ:
            raise RecordingFormatError(f"{META_FILE}: sample_rate_hz {self.sample_rate_hz!r} is above the limit {MAX_SAMPLE_RATE_HZ:g} Hz")
        if self.dwell_s > MAX_DWELL_S:
            raise RecordingFormatError(f"{META_FILE}: dwell_s {self.dwell_s!r} is above the limit {MAX_DWELL_S:g} s")
        if self.dwell_s * self.sample_rate_hz > MAX_DWELL_SAMPLES:
            raise RecordingFormatError(
                f"{META_FILE}: dwell_s {self.dwell_s:g} s at sample_rate_hz {self.sample_rate_hz:g} is "
                f"{self.dwell_s * self.sample_rate_hz:.4g} samples per dwell, above the limit {MAX_DWELL_SAMPLES}"
            )
        latitude = latitude_problem(self.latitude_deg)
        if latitude is not None:
            raise RecordingFormatError(f"{META_FILE}: latitude_deg {latitude}")
        if not (isinstance(self.positions_per_lap, int) and not isinstance(self.positions_per_lap, bool)
                and 1 <= self.positions_per_lap <= MAX_INDEX):
            raise RecordingFormatError(f"{META_FILE}: positions_per_lap must be an integer in 1..{MAX_INDEX}, got {self.positions_per_lap!r}")
        if not isinstance(self.sensors, dict):
            raise RecordingFormatError(f"{META_FILE}: sensors must be a mapping, got {type(self.sensors).__name__}")
        g_sens = self.sensors.get("gyro_g_sensitivity_dps_per_g")
        if g_sens is not None and not (_is_number(g_sens) and g_sens >= 0):
            raise RecordingFormatError(f"{META_FILE}: sensors.gyro_g_sensitivity_dps_per_g must be a number >= 0, got {g_sens!r}")
        gyro = self.sensors.get("gyro")
        if gyro is not None and not isinstance(gyro, str):
            raise RecordingFormatError(f"{META_FILE}: sensors.gyro must be the gyro part's name, got {gyro!r}")
        if not isinstance(self.notes, str):
            raise RecordingFormatError(f"{META_FILE}: notes must be text, got {type(self.notes).__name__}")
        if self.truth_heading_deg is not None and not _is_number(self.truth_heading_deg):
            raise RecordingFormatError(f"{META_FILE}: truth_heading_deg must be a number, got {self.truth_heading_deg!r}")

    def to_yaml_dict(self) -> dict:
        d = {
            "format": FORMAT_NAME,
            "version": int(self.version),
            "sample_rate_hz": float(self.sample_rate_hz),
            "latitude_deg": float(self.latitude_deg),
            "dwell_s": float(self.dwell_s),
            "positions_per_lap": int(self.positions_per_lap),
            "yaw_step_deg": float(self.yaw_step_deg),
            "units": dict(UNITS),
            "sensors": self.sensors,
            "notes": self.notes,
        }
        if self.version >= 2:
            d["gyro_count"] = int(self.gyro_count)
        if self.truth_heading_deg is not None:
            d["truth_heading_deg"] = float(self.truth_heading_deg)
        return d

    @property
    def columns(self) -> tuple[str, ...]:
        """The samples.csv header this recording has."""
        return columns_for(self.version, self.gyro_count)

    @classmethod
    def from_yaml_dict(cls, d, where: str = META_FILE) -> "RecordingMeta":
        if not isinstance(d, dict):
            raise RecordingFormatError(f"{where}: expected a mapping at the top level, got {type(d).__name__}")
        missing = [k for k in _REQUIRED if k not in d]
        if missing:
            raise RecordingFormatError(f"{where}: missing key(s) {', '.join(missing)}")
        if d["format"] != FORMAT_NAME:
            raise RecordingFormatError(f"{where}: format is {d['format']!r}, expected {FORMAT_NAME!r}")
        version = d["version"]
        if type(version) is not int or version not in FORMAT_VERSIONS:  # an integer: 1.0 (a float) and true are not versions
            raise RecordingFormatError(f"{where}: unsupported version {version!r} (this reader knows versions 1 and 2, written as integers)")
        extra = _REQUIRED_V2 if version >= 2 else ()
        missing = [k for k in extra if k not in d]
        if missing:
            raise RecordingFormatError(f"{where}: missing key(s) {', '.join(missing)} (required in version {version})")
        unknown = sorted(set(d) - set(_REQUIRED) - set(_OPTIONAL) - set(extra))
        if unknown:
            raise RecordingFormatError(f"{where}: unknown key(s) {', '.join(map(str, unknown))}")
        units = d["units"]
        if not isinstance(units, dict) or units != UNITS:
            raise RecordingFormatError(f"{where}: units must be exactly {UNITS}, got {units!r}")
        try:
            return cls(
                sample_rate_hz=d["sample_rate_hz"],
                latitude_deg=d["latitude_deg"],
                dwell_s=d["dwell_s"],
                positions_per_lap=d["positions_per_lap"],
                yaw_step_deg=d["yaw_step_deg"],
                sensors=d.get("sensors") or {},
                notes=d.get("notes") or "",
                truth_heading_deg=d.get("truth_heading_deg"),
                version=version,
                gyro_count=d.get("gyro_count", 1),
            )
        except RecordingFormatError as exc:
            raise RecordingFormatError(str(exc).replace(META_FILE, where, 1)) from None


def index_out_of_range(values) -> np.ndarray:
    """Mask of the values that are not a lap or position index (a whole number in 0..MAX_INDEX)."""
    v = np.asarray(values, dtype=float)
    return ~((v >= 0) & (v <= MAX_INDEX) & (v == np.round(v)))


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _positive(v, name: str) -> None:
    if not (_is_number(v) and v > 0):
        raise RecordingFormatError(f"{META_FILE}: {name} must be a positive number, got {v!r}")
