import numpy as np
import pytest

from companion.storage.calibration_file import load_accel_calibration
from companion.domain.exceptions import TurntableError
from companion.procedure.leveling import level_turntable
from companion.domain.ports import ImuBlock
from companion.procedure.turntable import Turntable
from sim.clock import VirtualClock
from sim.rig import build_sim_rig
from sim.scenario import SimScenario
from sim.vehicle_motion import VehicleMotionSpec


def _rig(**kw):
    base = dict(latitude_deg=35.26, true_heading_deg=50.0, profile="datasheet-mpu9250", seed=3, sample_rate_hz=50.0)
    base.update(kw)
    return build_sim_rig(SimScenario(**base), settle_s=0.5)


@pytest.mark.parametrize("tilt", [(0.0, 0.0), (4.0, -3.0), (-10.0, 12.0), (0.5, 0.2)])
def test_leveling_reaches_one_step_from_any_base_tilt(tilt):
    rig = _rig(base_tilt_deg=tilt)
    res = level_turntable(rig.turntable, rig.imu, load_accel_calibration())
    step = 360.0 / 512
    assert abs(res.roll_deg) < step and abs(res.pitch_deg) < step
    assert res.iterations <= 4


def test_leveling_fails_clearly_beyond_the_step_limit():
    rig = _rig(base_tilt_deg=(40.0, 0.0))
    with pytest.raises(TurntableError, match="base tilted beyond range"):
        level_turntable(rig.turntable, rig.imu, load_accel_calibration(), max_steps_per_axis=32)


def test_leveling_refuses_a_sensor_that_does_not_read_gravity():
    class DeadImu:
        sample_rate_hz = 10.0

        def acquire(self, n):
            z = np.zeros((n, 3))
            return ImuBlock(np.arange(n) / 10.0, z, z + 1e-3, np.full(n, 25.0))

    rig = _rig()
    with pytest.raises(TurntableError, match="not 1 g"):
        level_turntable(rig.turntable, DeadImu(), load_accel_calibration())


def test_leveling_refuses_a_vehicle_that_is_heaving():
    rig = _rig(vehicle=VehicleMotionSpec(heave_amplitude_m=3.0, bobbing_period_s=2.0))
    with pytest.raises(TurntableError, match="accelerating"):
        level_turntable(rig.turntable, rig.imu, load_accel_calibration(), samples=20)


class CountingStepper:
    steps_per_rev = 2048
    step_period_s = 0.01

    def __init__(self):
        self.moves = []
        self.released = 0
        self._on = False

    def move(self, steps):
        self.moves.append(steps)
        self._on = True

    def release(self):
        self.released += 1
        self._on = False

    @property
    def energised(self):
        return self._on


def test_turntable_approaches_every_yaw_from_below_and_releases_coils():
    roll, pitch, yaw = CountingStepper(), CountingStepper(), CountingStepper()
    tt = Turntable(roll, pitch, yaw, VirtualClock(), release_coils_when_dwelling=True, approach_steps=16, settle_s=0.0)
    tt.move_yaw_to(45.0)
    tt.move_yaw_to(22.5)
    tt.move_yaw_to(0.0)
    assert yaw.moves == [256, -128 - 16, 16, -128 - 16, 16]
    assert tt.yaw_index == 0 and not yaw.energised


def test_turntable_keeps_coils_when_told():
    roll, pitch, yaw = CountingStepper(), CountingStepper(), CountingStepper()
    tt = Turntable(roll, pitch, yaw, VirtualClock(), release_coils_when_dwelling=False, settle_s=0.0)
    tt.move_yaw_to(22.5)
    assert yaw.energised and yaw.released == 0


def test_a_yaw_goes_to_the_nearest_step_and_the_stage_says_its_angle():
    """A 63.684:1 stage (2037.886 steps per turn): 22.5 deg is step 127, at 22.43 deg."""
    yaw = CountingStepper()
    yaw.steps_per_rev = 2048 * 63.68395 / 64
    tt = Turntable(CountingStepper(), CountingStepper(), yaw, VirtualClock(), settle_s=0.0)
    tt.move_yaw_to(22.5)
    assert tt.yaw_index == 127 and tt.yaw_deg == pytest.approx(127 * 360 / 2037.8864, abs=1e-6)
    tt.move_yaw_to(360.0)
    assert tt.yaw_index == 2038
    with pytest.raises(TurntableError, match="outside 0 .. 720 deg"):
        tt.move_yaw_to(-0.1)
