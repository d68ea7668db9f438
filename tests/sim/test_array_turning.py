"""A gyro array while the yaw stage turns: every chip sees the table's rate, on the simulated rig
(sim/emulated_gyro_array.py SimArrayImu.acquire_turning) and on the emulated rig's further chips
(ChipPhysicsSource, through the board's PhysicsSource.motion)."""

import sys
from pathlib import Path

import numpy as np

from sim.emulated_gyro_array import SimArrayImu
from sim.emulated_rig import build_emulated_rig
from sim.scenario import SimScenario
from sim.world import SimWorld

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "hardware"))
from hw_support import rig_settings  # noqa: E402

RATE_HZ = 20.0
PERIOD_S = 60.0 / (8.0 * 2048)  # 8 rpm on 2048 steps a turn
RATE_DPS = 360.0 / 2048 / PERIOD_S  # 48 deg/s
N = 40


def scenario(profile="icm42688p"):
    return SimScenario(latitude_deg=35.26, true_heading_deg=30.0, profile=profile, seed=5, sample_rate_hz=RATE_HZ)


def test_every_chip_of_the_simulated_array_reads_the_table_rate_while_it_turns():
    world = SimWorld(scenario())
    imu = SimArrayImu(world, 4)
    block, issued = imu.acquire_turning(N, None, 512, PERIOD_S)
    assert imu.gyro_count == 4 and block.array_gyro_dps.shape == (N, 4, 3)
    np.testing.assert_array_equal(block.array_gyro_dps[:, 0, :], block.gyro_dps)
    assert world.yaw.motor_steps == 512 and issued[-1] == 512
    moving = issued < 512
    z = block.array_gyro_dps[moving, :, 2].mean(axis=0)
    # the profile's scale factor (<= 0.5 %) and turn-on bias (<= 0.5 deg/s) on the shared 48 deg/s
    assert np.all(np.abs(z - RATE_DPS) < 0.005 * RATE_DPS + 0.6), z
    still = imu.acquire(N)  # the stage stands again: no chip reads the table rate
    assert np.all(np.abs(still.array_gyro_dps[:, :, 2].mean(axis=0)) < 0.6)


def test_a_noise_free_array_reads_the_same_motion_on_every_chip():
    world = SimWorld(scenario("ideal"))
    imu = SimArrayImu(world, 3)
    block, issued = imu.acquire_turning(N, None, -512, PERIOD_S)
    np.testing.assert_allclose(block.array_gyro_dps[:, 1, :], block.gyro_dps, atol=1e-9)
    np.testing.assert_allclose(block.array_gyro_dps[:, 2, :], block.gyro_dps, atol=1e-9)
    turning = issued > -512  # the 512 steps take 1.875 s of the 2 s
    assert abs(block.gyro_dps[turning, 2].mean() + RATE_DPS) < 0.01 * RATE_DPS


def test_the_emulated_arrays_further_chips_see_the_turn_that_chip_0_sees():
    gyros = [{"part": "icm42688p", "transport": "spi", "spi_bus": 0, "spi_device": d} for d in (1, 2, 3, 4)]
    em = build_emulated_rig(scenario(), rig_settings(sample_rate_hz=RATE_HZ, gyros=gyros))
    block, issued = em.rig.imu.acquire_turning(N, em.rig.steppers[2], 512, PERIOD_S)
    moving = issued < 512
    moving[0] = False  # the emulation reads the first sample after a pause as still (PhysicsSource)
    z = block.array_gyro_dps[moving, :, 2].mean(axis=0)
    assert np.all(np.abs(z - RATE_DPS) < 0.005 * RATE_DPS + 0.6), z
    assert np.ptp(z) < 1.5  # one shared motion: the chips differ by their own constants only


def test_the_further_chips_of_the_simulated_array_shake_with_the_stage():
    """The stage's vibration (sim/stage_vibration.py) is one stage's: chip 0 and every further chip carry the
    same shake while it turns. Measured as the difference of two runs of one seed with and without it (no
    quantisation, so the difference is the shake alone)."""
    from dataclasses import replace

    from sim.noise_profile import load_noise_profile

    base = load_noise_profile("icm42688p")
    g = replace(base.gyro, lsb_per_dps=None)
    still_stage = replace(g.stage_vibration, broadband_dps_rthz=0.0,
                          electrical_harmonics_dps=tuple((0.0, 0.0, 0.0) for _ in g.stage_vibration.electrical_harmonics_dps))

    def turning(gyro):
        imu = SimArrayImu(SimWorld(scenario(), profile=replace(base, gyro=gyro)), 3)
        block, _ = imu.acquire_turning(N, None, 512, PERIOD_S)
        return block.array_gyro_dps

    shake = turning(g) - turning(replace(g, stage_vibration=still_stage))
    assert np.abs(shake[:, 0, :]).max() > 1e-3  # the profile shakes the stage
    np.testing.assert_allclose(shake[:, 1, :], shake[:, 0, :], atol=1e-9)
    np.testing.assert_allclose(shake[:, 2, :], shake[:, 0, :], atol=1e-9)
