"""Service configuration: typed dataclasses, validated when loaded from YAML; errors name file and key.

Nothing has a silent default where a guess would be wrong: the site latitude is required.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from companion.domain.enums import Method
from companion.domain.exceptions import ConfigError
from companion.domain.live_settings import LAPS, METHOD, TARGET_SIGMA, TIME_LIMIT
from companion.northfinding.earth_rate import latitude_problem
from companion.northfinding.position_pipeline import PIPELINE_FIELDS, PaperPipelineParams
from companion.procedure.schedule_by_part import schedule_for_part
from companion.procedure.carousel import DEFAULT_LEG_TURNS, DEFAULT_RATE_RPM, DEFAULT_WRAP_LIMIT_TURNS, MAX_RATE_RPM, carousel_schedule
from companion.procedure.turntable import RELEASE_COILS, SETTLE, YAW_APPROACH_STEPS
from companion.procedure.schedule import (
    PAPER_DWELL_S,
    Schedule,
    ordered_schedule,
    paper_schedule,
)
from companion.domain.shipped import shipped_config_dir
from companion.hardware.gyro_parts import gyro_figures
from companion.hardware.settings import RigSettings, rig_settings_from_fields
from companion.service.settings import ServiceSettings, service_settings_from_fields
from sim.noise_profile import load_noise_profile
from sim.scenario import SimScenario, samples_per_position_problem, scenario_from_fields
from companion.domain.yaml_fields import Fields, load_yaml_mapping, read_fields

if TYPE_CHECKING:
    from sim.autopilot import SimAutopilotConfig  # loaded lazily (link sim only), below

SCHEDULES = ("paper", "ordered", "carousel")
HARDWARE = ("sim", "emulated", "pi")
MAX_LAPS = 10000
CONFIG_VERSION = 1
"""The main config's format. A file without `version` is read as version 1: every config written before
the key existed is version 1 (README "Configuration version")."""


@dataclass(frozen=True)
class ProcedureConfig:
    """laps is the most the run records; it stops earlier once the method's sigma is below
    target_sigma_deg (when set) or the acquisition has lasted time_limit_s (when set)."""

    laps: int
    schedule: Schedule
    method: Method
    settle_s: float
    release_coils_when_dwelling: bool
    target_sigma_deg: float | None = None
    time_limit_s: float | None = None
    yaw_approach_steps: int = YAW_APPROACH_STEPS.default
    """procedure/turntable.py YAW_APPROACH_STEPS."""


@dataclass(frozen=True)
class ServiceConfig:
    """latitude_deg None (`site.latitude_deg: null`, hardware pi only) means: from the autopilot's origin."""

    source: Path
    latitude_deg: float | None
    procedure: ProcedureConfig
    pipeline: PaperPipelineParams
    accel_calibration: Path | None
    recordings_dir: Path
    hardware: str
    simulation: SimScenario | None
    """hardware sim and emulated: the simulated world."""
    service: ServiceSettings
    rig: RigSettings | None = None
    """hardware emulated and pi: the `pi:` section."""
    simulated_autopilot: "SimAutopilotConfig | None" = None
    """service.link sim: the simulated autopilot."""


def default_config_path() -> Path:
    return shipped_config_dir() / "sim.yaml"


def load_config(path: str | Path | None = None) -> ServiceConfig:
    path = Path(path) if path is not None else default_config_path()
    return config_from_mapping(load_yaml_mapping(path), path)


def config_from_mapping(data: dict, path: Path) -> ServiceConfig:
    """The config of the YAML mapping `data` read from `path` (errors name `path` and the key)."""
    root = Fields(data, str(path))
    version = root.raw("version", CONFIG_VERSION)
    if type(version) is not int or version != CONFIG_VERSION:
        raise root.error("version", f"unknown config version {version!r}: this north-finder reads version {CONFIG_VERSION}")
    site = root.section("site")
    hardware_name = root.raw("hardware", None)
    if site.raw("latitude_deg", None) is None and hardware_name == "pi":
        latitude: float | None = None
    else:
        latitude = site.number("latitude_deg")
        problem = latitude_problem(latitude)
        if problem is not None:
            raise site.error("latitude_deg", problem)
    site.reject_unknown()
    pr = root.section("procedure")
    hardware = root.text("hardware", choices=HARDWARE)
    simulation: SimScenario | None = None
    rig: RigSettings | None = None
    if hardware in ("sim", "emulated"):
        assert latitude is not None  # site.latitude_deg may be null with hardware pi only (above)
        simulation = scenario_from_fields(root.section("simulation"), latitude)
    else:
        root.raw("simulation", None)
    if hardware in ("emulated", "pi"):
        rig = rig_settings_from_fields(root.section("pi"))
    else:
        root.raw("pi", None)
    schedule_name = _schedule_name(pr, simulation, rig)
    if schedule_name == "paper":
        schedule = paper_schedule(pr.number("dwell_s", PAPER_DWELL_S, positive=True))
    elif schedule_name == "carousel":
        if pr.has("dwell_s"):
            raise pr.error("dwell_s", "a carousel leg lasts carousel.leg_turns at carousel.rate_rpm; remove dwell_s")
        schedule = _carousel(pr.section("carousel", {}))
    else:
        schedule = None
        if pr.has("schedule_noise"):
            noise = pr.section("schedule_noise")
            schedule = ordered_schedule(noise.number("white_noise_dps_rthz", positive=True), noise.number("bias_instability_dps", positive=True))
            noise.reject_unknown()
        if pr.has("dwell_s"):
            raise pr.error("dwell_s", "the ordered schedule sets its own dwell from schedule_noise (or the gyro's data sheet); remove dwell_s")
    laps, method = LAPS.read(pr), METHOD.read(pr)
    settle_s, release_coils, approach = SETTLE.read(pr), RELEASE_COILS.read(pr), YAW_APPROACH_STEPS.read(pr)
    target_sigma, time_limit = TARGET_SIGMA.read(pr), TIME_LIMIT.read(pr)
    pr.reject_unknown()
    pipeline = _pipeline(root.section("pipeline", {}))
    calib = root.raw("accel_calibration", None)
    if calib is not None and not isinstance(calib, str):
        raise root.error("accel_calibration", f"must be a file path or null, got {calib!r}")
    if schedule is None:
        schedule = _schedule_from_the_gyro(pr, hardware, simulation, rig)
    procedure = ProcedureConfig(laps=laps, schedule=schedule, method=method, settle_s=settle_s, release_coils_when_dwelling=release_coils,
                                yaw_approach_steps=approach, target_sigma_deg=target_sigma, time_limit_s=time_limit)
    if simulation is not None:
        problem = samples_per_position_problem(schedule.dwell_s, simulation.sample_rate_hz)
        if problem is not None:
            raise root.error("simulation.sample_rate_hz", f"with the schedule's dwell: {problem}")
    service = service_settings_from_fields(root.section("service"))
    if simulation is not None and service.link != "sim" and not simulation.real_time:
        raise root.error("simulation", f"service.link {service.link!r} is a real autopilot, which keeps wall time: set simulation.real_time: true")
    simulated_autopilot = None
    if service.link == "sim":
        from sim.autopilot import sim_autopilot_config_from_fields  # lazy: the simulated autopilot loads only for link sim

        simulated_autopilot = sim_autopilot_config_from_fields(root.section("simulated_autopilot", {}))
    else:
        root.raw("simulated_autopilot", None)
    config = ServiceConfig(
        source=path,
        latitude_deg=latitude,
        procedure=procedure,
        pipeline=pipeline,
        accel_calibration=Path(calib) if calib else None,
        recordings_dir=Path(root.text("recordings_dir")),
        hardware=hardware,
        simulation=simulation,
        rig=rig,
        service=service,
        simulated_autopilot=simulated_autopilot,
    )
    root.reject_unknown()
    return config


def _schedule_name(pr: Fields, simulation: SimScenario | None, rig: RigSettings | None) -> str:
    """procedure.schedule, or, when it is not set, the one the benchmark found best for the configured gyro
    (procedure/schedule_by_part.py; docs/estimator.md): the rig's part (pi.gyro.part) when there is a rig,
    else the simulated unit's noise profile."""
    if pr.raw("schedule", None) is not None:
        return pr.text("schedule", choices=SCHEDULES)
    if rig is not None:
        part, where = rig.gyro.part, f"pi.gyro.part {rig.gyro.part}"
    elif simulation is not None:
        part = load_noise_profile(simulation.profile).name
        where = f"simulation.profile {part}"
    else:
        raise pr.error("schedule", f"must be one of {', '.join(SCHEDULES)}: there is no gyro part to choose it from")
    name = schedule_for_part(part)
    if name is None:
        raise pr.error("schedule", f"not set, and {where} has no default schedule (procedure/schedule_by_part.py): "
                                   f"set it to one of {', '.join(SCHEDULES)}")
    if name != "ordered" and pr.has("schedule_noise"):
        raise pr.error("schedule", f"not set, so {where} gives the {name} schedule, but schedule_noise is the ordered schedule's: "
                                   f"set schedule: ordered, or remove schedule_noise")
    return name


def _carousel(f: Fields) -> Schedule:
    """procedure.carousel: rate_rpm (at most the 28BYJ-48's pull-out, procedure/carousel.py), leg_turns,
    wrap_limit_turns (the cable's limit, turns from the mark; null: a slip ring, every leg one way),
    legs_per_lap (even when back and forth)."""
    rate = f.number("rate_rpm", DEFAULT_RATE_RPM, positive=True, max_value=MAX_RATE_RPM)
    leg = f.number("leg_turns", DEFAULT_LEG_TURNS, positive=True, max_value=100.0)
    slip_ring = "wrap_limit_turns" in f.data and f.data["wrap_limit_turns"] is None
    wrap = None if slip_ring else f.number("wrap_limit_turns", DEFAULT_WRAP_LIMIT_TURNS, positive=True, max_value=100.0)
    f.raw("wrap_limit_turns", None)
    legs = f.integer("legs_per_lap", 2, min_value=1, max_value=1000)
    f.reject_unknown()
    try:
        return carousel_schedule(rate, leg, wrap, legs)
    except ValueError as exc:
        key = "leg_turns" if "leg_turns" in str(exc) else "legs_per_lap" if "legs_per_lap" in str(exc) else "rate_rpm"
        raise f.error(key, str(exc)) from None


def _schedule_from_the_gyro(pr: Fields, hardware: str, simulation: SimScenario | None, rig: RigSettings | None) -> Schedule:
    """The ordered schedule when the config gives no measured `schedule_noise`: from the gyro's figures,
    the configured part's data sheet (hardware emulated or pi) or the simulated unit's noise profile
    (hardware sim: its mean x/y white noise and bias instability)."""
    if rig is not None:
        f = gyro_figures(rig.gyro)
        return ordered_schedule(f.white_noise_dps_rthz, f.bias_instability_dps)
    if simulation is not None:
        g = load_noise_profile(simulation.profile).gyro
        white, bias = sum(g.white_noise_dps_rthz[:2]) / 2.0, sum(g.bias_instability_dps[:2]) / 2.0
        if white > 0 and bias > 0:
            return ordered_schedule(white, bias)
    raise pr.error("schedule_noise", f"the ordered schedule needs the gyro's white noise and bias instability: give schedule_noise "
                                     f"(`north-finder allan` of a recording of this unit); hardware {hardware} has no gyro part or noisy profile to take them from")


def _pipeline(f: Fields) -> PaperPipelineParams:
    d = PaperPipelineParams()
    try:
        w = f.vector("fusion_weights", 4, d.fusion_weights)
        params = PaperPipelineParams(**read_fields(f, PIPELINE_FIELDS), fusion_weights=(w[0], w[1], w[2], w[3]))
    except ValueError as exc:
        raise ConfigError(f"{f.where}: {f.prefix}: {exc}") from None  # the message names the input and says what is wrong; the parse's traceback is noise
    f.reject_unknown()
    return params
