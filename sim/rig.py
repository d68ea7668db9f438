"""A complete simulated rig behind the procedure's ports, and a one-call simulated recording.

The Python API the service tests and the README's main job use: build_sim_rig(scenario) gives the
clock, IMU and steppers the procedure drives; simulate_recording() levels, records laps and returns the
recording directory, with the truth heading in its metadata.
"""

from dataclasses import dataclass
from typing import Callable

from companion.storage.calibration_file import load_accel_calibration
from companion.procedure.acquisition import PositionProgress
from companion.procedure.north_finding_run import AcquisitionRun, run_acquisition
from companion.storage.recording.writer import RecordingStore
from companion.procedure.schedule import Schedule, paper_schedule
from companion.procedure.turntable import RELEASE_COILS, SETTLE, YAW_APPROACH_STEPS, Turntable
from sim.noise_profile import NoiseProfile
from sim.scenario import SimScenario
from sim.vehicle_heading import BaseHeading
from sim.world import SimImu, SimWorld


@dataclass
class SimRig:
    world: SimWorld
    imu: SimImu
    turntable: Turntable

    @property
    def clock(self):
        return self.world.clock


def build_sim_rig(
    scenario: SimScenario, release_coils_when_dwelling: bool = RELEASE_COILS.default, settle_s: float = SETTLE.default,
    profile: NoiseProfile | None = None, base_heading: BaseHeading | None = None, yaw_approach_steps: int = YAW_APPROACH_STEPS.default,
) -> SimRig:
    """A rig on a new SimWorld; `profile` overrides the scenario's named noise profile (tests, sweeps);
    `base_heading` is the vehicle's truth when a simulated autopilot or SITL turns it."""
    world = SimWorld(scenario, profile, base_heading=base_heading)
    turntable = Turntable(world.roll, world.pitch, world.yaw, world.clock, release_coils_when_dwelling, approach_steps=yaw_approach_steps,
                          settle_s=settle_s)
    return SimRig(world=world, imu=SimImu(world), turntable=turntable)


def sim_sensors(scenario: SimScenario, profile: NoiseProfile) -> dict:
    """The recording's `sensors` metadata for a simulated rig: what a real rig would state of its parts."""
    return {"simulated": True, "profile": scenario.profile, "seed": scenario.seed,
            "gyro_g_sensitivity_dps_per_g": profile.gyro.g_sensitivity_sd_dps_per_g,
            "gyro_cross_axis_max": profile.gyro.misalignment_max_rad}


def simulate_recording(
    scenario: SimScenario,
    laps: int,
    out_dir,
    schedule: Schedule | None = None,
    compress: bool = False,
    release_coils_when_dwelling: bool = RELEASE_COILS.default,
    settle_s: float = SETTLE.default,
    on_position: Callable[[PositionProgress], None] | None = None,
) -> AcquisitionRun:
    """Level, then record `laps` laps of `schedule` (the paper's by default) into out_dir, truth included."""
    rig = build_sim_rig(scenario, release_coils_when_dwelling, settle_s)
    return run_acquisition(
        rig.turntable, rig.imu, rig.clock, load_accel_calibration(), schedule or paper_schedule(), laps, RecordingStore(out_dir, compress),
        latitude_deg=scenario.latitude_deg,
        sensors=sim_sensors(scenario, rig.world.profile),
        notes=f"simulated by north-finder: profile {scenario.profile}, seed {scenario.seed}",
        truth_heading_deg=rig.world.sensor_heading_deg,
        on_position=on_position,
    )
