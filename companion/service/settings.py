"""The `service:` section of the config: MAVLink link, identity, security, triggers, injection, carry-forward.

link `sim` starts the in-process simulated autopilot (sim/autopilot.py) on loopback UDP; anything
else is a pymavlink connection string (`udpin:0.0.0.0:14550`, `tcp:127.0.0.1:5760`, `/dev/ttyAMA0`).
"""

from dataclasses import dataclass
from pathlib import Path

from companion.northfinding.heading_carry import CARRY_FIELDS, CarryModel
from companion.northfinding.stage_uncertainty import STAGE_UNCERTAINTY_FIELDS, StageUncertainty
from companion.service.vehicle_state import STILL_MAX_RATE, STILL_MAX_SPEED, StillnessLimits
from companion.service.web.settings import WebSettings, web_settings_from_fields
from companion.domain.enums import DisturbancePolicy
from companion.domain.live_settings import AUTO_ALIGN, FRESH, INJECT, MOUNT_YAW, ON_DISTURBANCE, STATIONARY
from companion.domain.yaml_fields import Fields, FieldSpec, read_fields
from companion.mavlink.enums import MAV_COMP_ID_ONBOARD_COMPUTER
from companion.service.nmea_out import NmeaSettings, nmea_settings_from_fields

AUTOPILOTS = ("ardupilot", "px4")

# Each setting of the section once (default, range, unit); the reader and the dataclass defaults use these.
BAUD = FieldSpec("baud", int, 115200, low=1200)
COMPONENT_ID = FieldSpec("component_id", int, MAV_COMP_ID_ONBOARD_COMPUTER, low=1, high=254)
AUTOPILOT = FieldSpec("autopilot", str, "ardupilot", choices=AUTOPILOTS)
HEARTBEAT_TIMEOUT = FieldSpec("heartbeat_timeout_s", float, 3.0, low=0.0, low_open=True, unit="s")
LINK_LOSS_ABORT = FieldSpec("link_loss_abort_s", float, 600.0, low=0.0, low_open=True, unit="s")
POLL_INTERVAL = FieldSpec("poll_interval_s", float, 0.1, low=0.0, high=1.0, low_open=True, unit="s")
INJECTION_RATE = FieldSpec("injection_rate_hz", float, 10.0, low=4.0, high=50.0, unit="Hz")
CONFIRM_TIMEOUT = FieldSpec("timeout_s", float, 30.0, low=0.0, low_open=True, unit="s")
CONFIRM_TOLERANCE = FieldSpec("tolerance_deg", float, 1.0, low=0.0, low_open=True, unit="deg")
INJECT_DEGRADED = FieldSpec("inject_degraded", bool, False)
INJECT_BELOW_SIGMA = FieldSpec("inject_below_sigma_deg", float, None, low=0.0, low_open=True, high=180.0, unit="deg")
RESUME_MAX_GAP = FieldSpec("max_gap_s", float, 1800.0, low=0.0, unit="s")
RESUME_TILT_TOLERANCE = FieldSpec("tilt_tolerance_deg", float, 0.2, low=0.0, low_open=True, unit="deg")
RESUME_YAW_TOLERANCE = FieldSpec("yaw_tolerance_deg", float, 2.0, low=0.0, low_open=True, unit="deg")


@dataclass(frozen=True)
class ServiceSettings:
    link: str
    baud: int
    component_id: int
    allowed_systems: tuple[int, ...]
    signing_key: bytes | None
    autopilot: str
    heartbeat_timeout_s: float
    link_loss_abort_s: float
    poll_interval_s: float
    injection_rate_hz: float
    mount_yaw_offset_deg: float
    stage_uncertainty: StageUncertainty
    auto_align: bool
    stationary_s: float
    fresh_heading_s: float
    on_disturbance: DisturbancePolicy
    stillness: StillnessLimits
    carry: CarryModel
    confirm_timeout_s: float
    confirm_tolerance_deg: float
    params_file: Path | None
    inject: bool
    exit_after_alignment: bool
    inject_degraded: bool = INJECT_DEGRADED.default
    inject_below_sigma_deg: float | None = None
    """Anytime injection (alignment_run.py): after each lap the run's `ok` estimate is injected as a
    provisional heading once its sigma (with the stage's parts) is below this, each better one again, until
    the stop rule ends the run with the final heading; None: only the final heading is injected."""
    resume_max_gap_s: float = RESUME_MAX_GAP.default
    resume_tilt_tolerance_deg: float = RESUME_TILT_TOLERANCE.default
    resume_yaw_tolerance_deg: float = RESUME_YAW_TOLERANCE.default
    nmea: NmeaSettings | None = None
    """NMEA 0183 heading out (service.nmea; nmea_out.py); None: off."""
    web: WebSettings = WebSettings()
    """The live status page (service.web, companion/service/web/); off unless enabled."""


def _key(f: Fields) -> bytes | None:
    v = f.raw("signing_key", None)
    if v is None:
        return None
    if not isinstance(v, str) or len(v) != 64:
        raise f.error("signing_key", "must be 64 hex digits (a 32-byte MAVLink 2 secret key) or null")
    try:
        return bytes.fromhex(v)
    except ValueError:
        raise f.error("signing_key", "must be 64 hex digits") from None  # fromhex's message would only repeat it


def service_settings_from_fields(f: Fields) -> ServiceSettings:
    allowed = f.raw("allowed_systems", [255])
    if not isinstance(allowed, list) or not allowed or not all(isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= 255 for x in allowed):
        raise f.error("allowed_systems", f"must be a non-empty list of system ids 1..255, got {allowed!r}")
    rs = f.section("resume", {})
    aa = f.section("auto_align", {})
    still = f.section("stillness", {})
    carry = f.section("carry", {})
    su = f.section("stage_uncertainty")
    confirm = f.section("confirm", {})
    params_file = f.raw("params_file", None)
    if params_file is not None and not isinstance(params_file, str):
        raise f.error("params_file", f"must be a path or null, got {params_file!r}")
    link = f.text("link")
    nmea = None if f.raw("nmea", None) is None else nmea_settings_from_fields(f.section("nmea"))
    settings = ServiceSettings(
        link=link,
        baud=BAUD.read(f),
        component_id=COMPONENT_ID.read(f),
        allowed_systems=tuple(allowed),
        signing_key=_key(f),
        autopilot=AUTOPILOT.read(f),
        heartbeat_timeout_s=HEARTBEAT_TIMEOUT.read(f),
        link_loss_abort_s=LINK_LOSS_ABORT.read(f),
        poll_interval_s=POLL_INTERVAL.read(f),
        injection_rate_hz=INJECTION_RATE.read(f),
        mount_yaw_offset_deg=MOUNT_YAW.read(f),
        stage_uncertainty=StageUncertainty(**read_fields(su, STAGE_UNCERTAINTY_FIELDS)),
        auto_align=AUTO_ALIGN.read(aa),
        stationary_s=STATIONARY.read(aa),
        fresh_heading_s=FRESH.read(aa),
        on_disturbance=ON_DISTURBANCE.read(aa),
        stillness=StillnessLimits(STILL_MAX_RATE.read(still), STILL_MAX_SPEED.read(still)),
        carry=CarryModel(**read_fields(carry, CARRY_FIELDS)),
        confirm_timeout_s=CONFIRM_TIMEOUT.read(confirm),
        confirm_tolerance_deg=CONFIRM_TOLERANCE.read(confirm),
        params_file=Path(params_file) if params_file else None,
        inject=INJECT.read(f),
        exit_after_alignment=f.boolean("exit_after_alignment", link == "sim"),
        inject_degraded=INJECT_DEGRADED.read(f),
        inject_below_sigma_deg=None if f.raw(INJECT_BELOW_SIGMA.name, None) is None else INJECT_BELOW_SIGMA.read(f),
        resume_max_gap_s=RESUME_MAX_GAP.read(rs),
        resume_tilt_tolerance_deg=RESUME_TILT_TOLERANCE.read(rs),
        resume_yaw_tolerance_deg=RESUME_YAW_TOLERANCE.read(rs),
        nmea=nmea,
        web=web_settings_from_fields(f.section("web", {})),
    )
    for sec in (aa, still, carry, confirm, rs, su):
        sec.reject_unknown()
    f.reject_unknown()
    return settings
