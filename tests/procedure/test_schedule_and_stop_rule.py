import numpy as np
import pytest

from companion.storage.calibration_file import load_accel_calibration
from companion.procedure.acquisition import DwellCollector, LapOptions, SummaryCollector, record_laps
from companion.procedure.leveling import level_turntable
from companion.procedure.schedule import ordered_schedule, paper_schedule
from companion.procedure.stop_rule import StopRule
from companion.northfinding.dwell_stats import summarise_dwells
from sim.rig import build_sim_rig
from sim.scenario import SimScenario


def test_ordered_schedule_dwell_follows_the_allan_corner():
    assert ordered_schedule(0.01, 2.22e-3).dwell_s == pytest.approx((0.01 / 2.22e-3) ** 2, abs=0.05)
    assert ordered_schedule(0.0025, 2.78e-4).dwell_s == 60.0
    assert ordered_schedule(0.001, 1e-2).dwell_s == 10.0
    s = ordered_schedule(0.01, 2.22e-3)
    assert s.yaw_deg == (0.0, 180.0, 90.0, 270.0, 45.0, 225.0, 135.0, 315.0) and s.nominal_step_deg == 45.0
    assert paper_schedule().nominal_step_deg == 22.5
    with pytest.raises(ValueError):
        ordered_schedule(0.0, 1e-3)


def _rig():
    sc = SimScenario(latitude_deg=35.26, true_heading_deg=60.0, profile="tactical-mems", seed=2, sample_rate_hz=20.0)
    rig = build_sim_rig(sc, settle_s=0.5)
    level_turntable(rig.turntable, rig.imu, load_accel_calibration())
    return rig


@pytest.mark.parametrize("target, limit, reason", [(3.0, None, "target sigma"), (None, 1500.0, "time limit"), (None, None, "lap limit")])
def test_stop_rule_says_what_ended_the_run(target, limit, reason):
    rig = _rig()
    col = SummaryCollector(load_accel_calibration(), None)
    rule = StopRule("kalman", 35.26, load_accel_calibration(), col, rig.clock, 12, target, limit, sensors={"gyro": "MPU-9250"})
    record_laps(rig.turntable, rig.imu, ordered_schedule(0.0025, 2.78e-4), 12, col, rig.clock.monotonic_s(), LapOptions(stop_after_lap=rule))
    assert rule.last.stop and reason in rule.last.reason
    laps_done = len({d.lap for d in col.dwells})
    assert laps_done == rule.last.laps_done
    if target is not None:
        assert rule.last.sigma_deg <= target and laps_done < 12


def test_tilt_cycle_tilts_laps_and_ends_level():
    rig = _rig()
    level = (rig.turntable.roll_index, rig.turntable.pitch_index)
    col = DwellCollector()
    sched = ordered_schedule(0.0025, 2.78e-4)
    seen = []

    def after(laps_done):
        seen.append((rig.turntable.roll_index - level[0], rig.turntable.pitch_index - level[1]))
        return False

    record_laps(rig.turntable, rig.imu, sched, 6, col, rig.clock.monotonic_s(), LapOptions(stop_after_lap=after))
    assert seen == [(0, 0), (4, 0), (0, 4), (-4, 0), (0, -4), (0, 0)]
    assert (rig.turntable.roll_index, rig.turntable.pitch_index) == level
    tilts = [np.degrees(np.arctan2(d.accel_mps2[:, 1].mean(), d.accel_mps2[:, 2].mean())) for d in col.dwells if d.position == 0]
    assert abs((tilts[1] - tilts[0]) - 4 * 360 / 512) < 0.2


@pytest.mark.parametrize("method", ["kalman", "paper"])
def test_a_summary_collector_keeps_no_samples_and_estimates_as_the_samples_do(method):
    from companion.northfinding.methods import estimate_heading
    from companion.northfinding.dwell_stats import DwellStats
    from companion.northfinding.position_pipeline import PaperPipelineParams
    from companion.procedure.acquisition import TeeWriter

    rig = _rig()
    accel = load_accel_calibration()
    pipeline = PaperPipelineParams() if method == "paper" else None
    raw, summaries = DwellCollector(), SummaryCollector(accel, pipeline)
    sched = paper_schedule(5.0) if method == "paper" else ordered_schedule(0.0025, 2.78e-4)
    record_laps(rig.turntable, rig.imu, sched, 2, TeeWriter(raw, summaries), rig.clock.monotonic_s())
    assert len(summaries.dwells) == len(raw.dwells) and all(isinstance(s, DwellStats) for s in summaries.dwells)
    assert not any(isinstance(v, np.ndarray) and v.size > 200 for s in summaries.dwells for v in s.__dict__.values())
    a = estimate_heading(method, summarise_dwells(raw.dwells, accel, pipeline), 35.26, accel, sensors={"gyro": "MPU-9250"})
    b = estimate_heading(method, summaries.dwells, 35.26, accel, sensors={"gyro": "MPU-9250"})
    if method == "kalman":
        assert a.to_dict() == b.to_dict()
    else:  # the paper's RKF runs vectorised over many dwells, one at a time here: the same to rounding (which
        # differs with the CPU's SIMD paths: 1.2e-9 relative on one machine, 0 on another)
        assert b.heading_deg == pytest.approx(a.heading_deg, rel=1e-7) and b.sigma_deg == pytest.approx(a.sigma_deg, rel=1e-7)
        assert [p.missing_reason for p in b.positions] == [p.missing_reason for p in a.positions]
        np.testing.assert_allclose([p.value_dps for p in b.positions], [p.value_dps for p in a.positions], rtol=1e-9)
