"""Our model of EKF3's external-nav yaw (sim/ekf3_yaw.py) shows what ArduSub SITL showed."""

import math

import pytest

from companion.northfinding.circular import wrap_180
from sim.ekf3_yaw import SLEW_LIMIT_DPS, Ekf3Yaw, ext_nav_yaw_noise_rad

DT = 0.1


def track(ekf: Ekf3Yaw, measured_deg: float, seconds: float, raw_rate_dps: float = 0.0):
    out = []
    for k in range(int(round(seconds / DT))):
        ekf.predict(raw_rate_dps, DT)
        ekf.see_yaw_source(6.0)
        ekf.fuse(measured_deg)
        out.append(((k + 1) * DT, ekf.yaw_deg, ekf.reported_rate_dps(raw_rate_dps)))
    return out


def aligned_at(yaw_deg: float) -> Ekf3Yaw:
    ekf = Ekf3Yaw()
    ekf.see_yaw_source(6.0)
    assert ekf.fuse(yaw_deg)
    return ekf


def test_the_first_sample_snaps_and_a_steady_yaw_leaves_no_rate():
    ekf = aligned_at(101.0)
    pts = track(ekf, 101.0, 60.0)
    assert all(abs(y - 101.0) < 1e-9 and r == 0.0 for _, y, r in pts)


def test_a_changed_yaw_slews_overshoots_and_the_static_vehicle_reports_a_yaw_rate():
    ekf = aligned_at(100.0)
    pts = track(ekf, 190.0, 120.0)
    rates = [r for _, _, r in pts]
    peak_t, peak = max(((t, wrap_180(y - 190.0)) for t, y, _ in pts), key=lambda p: p[1])
    assert max(abs(r) for r in rates) > 1.5
    assert 10.0 < peak < 25.0 and 30.0 < peak_t < 60.0
    first_in = next(t for t, y, _ in pts if abs(wrap_180(y - 190.0)) < 1.0)
    assert first_in > 90.0 / SLEW_LIMIT_DPS


def test_a_source_set_switch_resets_only_when_the_yaw_source_type_changes():
    ekf = aligned_at(10.0)
    ekf.see_yaw_source(6.0)
    assert not ekf.fuse(100.0)
    ekf.see_yaw_source(0.0)
    ekf.see_yaw_source(6.0)
    assert ekf.fuse(100.0) and ekf.yaw_deg == 100.0


def test_switching_away_and_back_between_two_updates_resets_nothing():
    ekf = aligned_at(10.0)
    ekf.see_yaw_source(6.0)
    assert not ekf.fuse(100.0)
    assert ekf.yaw_deg == 10.0


def test_yaw_noise_follows_ardupilot():
    cov = [0.0] * 21
    cov[20] = math.radians(1.0) ** 2
    assert ext_nav_yaw_noise_rad(cov, 0.05) == pytest.approx(math.radians(5.0))
    cov[15] = cov[18] = cov[20] = math.radians(10.0) ** 2
    assert ext_nav_yaw_noise_rad(cov, 0.05) == pytest.approx(math.sqrt(3) * math.radians(10.0))
    assert ext_nav_yaw_noise_rad([float("nan")] * 21, 0.2) == pytest.approx(math.radians(11.459), rel=1e-3)
