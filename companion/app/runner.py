"""Composition of the service from a config: the rig, the link (or the simulated autopilot and ground
station on loopback UDP), the live parameters (config plus the persisted overlay) and the service."""

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from companion.storage.atomic_file import previous_path
from companion.storage.calibration_file import load_accel_calibration
from companion.storage.instance_lock import InstanceLock, recordings_lock
from companion.storage.output_files import check_writable_directory
from companion.storage.recording.journal import latest_running
from companion.service.autopilots import AutopilotKind, autopilot_for
from companion.service.stage_state import read_stage_intent
from companion.domain.exceptions import ConfigError
from companion.app.rig_factory import ConfiguredRig, open_configured_rig
from companion.mavlink.commands import DISTURBANCE_CODE, METHOD_CODE
from companion.mavlink.link import MavlinkLink
from companion.service.params import ServiceParams, load_params_overlay
from companion.service.service import NorthFinderService

if TYPE_CHECKING:  # the simulator and the status page load lazily, only when the config asks for them
    from companion.service.web.server import StatusServer
    from sim.autopilot import SimAutopilot
    from sim.ground_station import SimGroundStation

log = logging.getLogger(__name__)


@dataclass
class ServiceBundle:
    service: NorthFinderService
    rig: ConfiguredRig
    link: MavlinkLink
    autopilot: "SimAutopilot | None" = None
    ground_station: "SimGroundStation | None" = None
    lock: InstanceLock | None = None
    web: "StatusServer | None" = None
    """The status page's server (service.web, companion/service/web/), when it serves."""

    def close(self) -> None:
        self.service.close_outputs()
        if self.web is not None:
            self.web.stop()
        for part in (self.ground_station, self.autopilot, self.link):
            if part is not None:
                part.close()
        self.rig.close()
        if self.lock is not None:
            self.lock.release()


def params_from_config(config) -> ServiceParams:
    pr, sv = config.procedure, config.service
    base = ServiceParams(
        laps=pr.laps, target_sigma_deg=pr.target_sigma_deg or 0.0, time_limit_s=pr.time_limit_s or 0.0,
        method=METHOD_CODE[pr.method], auto_align=int(sv.auto_align), stationary_s=sv.stationary_s,
        mount_yaw_deg=sv.mount_yaw_offset_deg, latitude_deg=math.nan if config.latitude_deg is None else config.latitude_deg,
        fresh_heading_s=sv.fresh_heading_s, inject=int(sv.inject), on_disturbance=DISTURBANCE_CODE[sv.on_disturbance],
    )
    if sv.params_file is None:
        return base
    try:
        return load_params_overlay(sv.params_file, base)
    except ConfigError as exc:

        prev = previous_path(sv.params_file)
        if prev.exists():
            try:
                params = load_params_overlay(prev, base)
                log.error("%s; using the previous good parameters %s", exc, prev)
                return params
            except ConfigError:
                pass
        log.error("%s; using the config's values", exc)
        return base


def build_service(config, profile: str | None = None, laps: int | None = None, on_event=None, with_ground_station: bool = True,
                  with_web: bool = False) -> ServiceBundle:
    """The service and its parts; one per recordings directory (a second one raises AlreadyRunning, naming
    the holder) and, on the Pi, one per rig. with_web: serve the status page when service.web.enabled
    (`run` does; `home` and the tools do not). A recordings_dir that cannot be created or written (read-only,
    full, a file in the way) is refused here, in one line naming it, before anything starts."""

    check_writable_directory(config.recordings_dir, "the service's recordings (recordings_dir)")
    lock = recordings_lock(config.recordings_dir)
    try:
        bundle = _build_service(config, profile, laps, on_event, with_ground_station, lock)
    except BaseException:
        lock.release()
        raise
    if with_web and config.service.web.enabled:
        from companion.service.web.server import attach_status_page  # lazy: aiohttp costs 14 MB of RSS, loaded only with the page on

        try:
            svc = bundle.service
            bundle.web = attach_status_page(svc.view, svc.web_command, svc.add_poller, svc.clock.monotonic_s(), config.service.web,
                                            str(config.source))
        except BaseException:
            bundle.close()
            raise
    return bundle


def _build_service(config, profile, laps, on_event, with_ground_station, lock) -> ServiceBundle:
    sv = config.service

    cut_short = latest_running(config.recordings_dir)
    restore = _physical_indices(config.recordings_dir, cut_short)
    truth = None
    observers: tuple[Callable[[Any], None], ...] = ()
    if config.simulation is not None:
        from sim.vehicle_heading import BaseHeading, sitl_truth_listener  # lazy: the simulator loads only when the config asks for it

        truth = BaseHeading(config.simulation.true_heading_deg)
        if sv.link != "sim":
            observers = (sitl_truth_listener(truth, sv.mount_yaw_offset_deg),)
    rig = open_configured_rig(config, profile, restore, base_heading=truth)
    params = params_from_config(config)
    if laps is not None:

        params = replace(params, laps=int(laps))
    try:
        link, autopilot, gcs, pollers = open_link(config, rig.clock, truth, with_ground_station)
    except ConfigError:
        rig.close()
        raise
    service = start_service(config, params, link, rig, pollers, on_event, observers)
    return ServiceBundle(service, rig, link, autopilot, gcs, lock)


def start_service(config, params: ServiceParams, link, rig: ConfiguredRig, pollers=(), on_event=None, observers=()) -> NorthFinderService:
    """The service over an opened link and rig, offered the run cut short under its recordings directory
    (also what a restarted service does after a crash: tests/service/test_crash_sweep.py)."""

    service = NorthFinderService(config, config.service, params, link, rig.clock, rig, load_accel_calibration(config.accel_calibration),
                                 config.recordings_dir, pollers, on_event, observers)
    cut_short = latest_running(config.recordings_dir)
    if cut_short is not None:
        service.offer_resume(*cut_short)
    return service


def _physical_indices(recordings_dir, cut_short) -> tuple[int, int, int] | None:
    """Where a simulated rig's stages physically are when the service starts again (a real turntable
    simply stayed there): roll and pitch from a cut-short run's journal, yaw from the stage file; a yaw
    move cut short stopped half-way."""

    roll = pitch = 0
    yaw = None
    if cut_short is not None:
        e = cut_short[1]
        roll, pitch, yaw = e.roll_index, e.pitch_index, e.yaw_index
    intent = read_stage_intent(recordings_dir)
    if intent is not None:
        index, moving_to = intent
        yaw = index if moving_to is None else (index + moving_to) // 2
    if cut_short is None and intent is None:
        return None
    return roll, pitch, yaw if yaw is not None else 0


def open_link(config, clock, truth=None, with_ground_station: bool = True):
    """(link, simulated autopilot or None, simulated ground station or None, pollers) for service.link;
    truth: the simulated rig's BaseHeading, which the simulated autopilot turns (one body)."""
    sv = config.service
    autopilot: "SimAutopilot | None" = None
    gcs: "SimGroundStation | None" = None
    pollers: tuple[Callable[[float], None], ...] = ()
    try:
        if sv.link == "sim":
            from sim.autopilot import DEFAULT_PARAMS, SimAutopilot  # lazy: the simulator loads only when the config asks for it
            from sim.ground_station import SimGroundStation

            link = MavlinkLink("udpin:127.0.0.1:0", 1, sv.component_id, sv.signing_key, clock=clock)
            sa = config.simulated_autopilot
            if truth is None:
                from sim.vehicle_heading import BaseHeading  # lazy: the simulator loads only when the config asks for it

                truth = BaseHeading(0.0)
            if autopilot_for(sv.autopilot).kind is AutopilotKind.PX4:  # the simulated autopilot of that firmware
                from sim.px4_autopilot import PX4_FACTORY_PARAMS, SimPx4Autopilot  # lazy, as above

                autopilot = SimPx4Autopilot(clock, f"udpout:127.0.0.1:{link.bound_port}", truth, sv.mount_yaw_offset_deg,
                                            params=dict(PX4_FACTORY_PARAMS) if sa.params == "factory" else None, signing_key=sv.signing_key,
                                            origin_latitude_deg=sa.origin_latitude_deg, events=sa.events)
            else:
                autopilot = SimAutopilot(clock, f"udpout:127.0.0.1:{link.bound_port}", truth, sv.mount_yaw_offset_deg,
                                         params=dict(DEFAULT_PARAMS) if sa.params == "factory" else None, signing_key=sv.signing_key,
                                         origin_latitude_deg=sa.origin_latitude_deg, events=sa.events)
            pollers = (autopilot.poll,)
            if with_ground_station:
                gcs = SimGroundStation(f"udpout:127.0.0.1:{autopilot.gcs_port}", signing_key=sv.signing_key)
                pollers = (autopilot.poll, _scripted_gcs(gcs, clock.monotonic_s(), sa))
        else:
            link = MavlinkLink(sv.link, 1, sv.component_id, sv.signing_key, baud=sv.baud, clock=clock)
    except (OSError, ImportError) as exc:
        raise ConfigError(f"{config.source}: service.link {sv.link!r}: {exc}") from exc
    return link, autopilot, gcs, pollers


def _scripted_gcs(gcs, t0: float, sa):
    """The ground station's poll, which also sends the configured start command once at gcs_start_at_s."""
    state = {"sent": sa.gcs_start_at_s is None}

    def poll(now: float) -> None:
        gcs.poll(now)
        if not state["sent"] and now - t0 >= sa.gcs_start_at_s:
            state["sent"] = True
            gcs.start(*sa.gcs_start_params)

    return poll
