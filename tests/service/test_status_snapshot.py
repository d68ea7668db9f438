"""The status page's per-position rates (status_snapshot.LapRates): each lap's bias removed, averaged per
heading, so on noise-free rates they are the Earth-rate cosine the page draws; and the history is bounded."""

import math
from types import SimpleNamespace

import pytest

from companion.service.status_snapshot import HISTORY_POINTS, LapRates, StatusSnapshots

A = 3.4e-3
H = 101.25
YAWS = (0.0, 180.0, 90.0, 270.0, 45.0, 225.0, 135.0, 315.0)


def _dwells(laps: int, drift_dps_per_lap: float = 1e-3):
    """Noise-free level gyro rates at heading H + yaw, a bias that changes from lap to lap."""
    out = []
    for lap in range(laps):
        bx, by = 0.02 + drift_dps_per_lap * lap, -0.01 - drift_dps_per_lap * lap
        for position, yaw in enumerate(YAWS):
            psi = math.radians(H + yaw)
            out.append(SimpleNamespace(lap=lap, position=position, yaw_deg=yaw, gyro_mean_dps=(bx + A * math.cos(psi), by - A * math.sin(psi), -0.002)))
    return out


def test_completed_laps_give_the_earth_rate_cosine_with_each_laps_bias_removed():
    r = LapRates()
    dwells = _dwells(4)
    r.update(dwells[:20])
    r.update(dwells[:20])
    r.update(dwells)
    d = r.as_dict()
    assert d["laps_averaged"] == 3, "the running lap is shown apart until the next lap starts"
    assert len(d["current_lap"]) == len(YAWS)
    assert [p[0] for p in d["mean"]] == sorted(YAWS)
    for yaw, gx, gy in d["mean"] + d["current_lap"]:
        psi = math.radians(H + yaw)
        assert gx == pytest.approx(A * math.cos(psi), abs=1e-12) and gy == pytest.approx(-A * math.sin(psi), abs=1e-12)


def test_a_non_finite_dwell_mean_is_left_out():
    dwells = _dwells(2)
    dwells[3] = SimpleNamespace(lap=0, position=3, yaw_deg=270.0, gyro_mean_dps=(math.inf, 0.0, 0.0))
    r = LapRates()
    r.update(dwells)
    assert 270.0 not in [p[0] for p in r.as_dict()["mean"]]


def test_the_heading_history_is_bounded_per_run():
    decisions = []
    run = SimpleNamespace(collector=SimpleNamespace(dwells=[]), stop=SimpleNamespace(last=None))
    snaps = StatusSnapshots(SimpleNamespace(current_run=run))
    for lap in range(1, HISTORY_POINTS + 50):
        run.stop.last = SimpleNamespace(laps_done=lap, elapsed_s=60.0 * lap, heading_deg=100.0, sigma_deg=1.0 / lap, quality="ok")
        decisions.append(run.stop.last)
        snaps._follow_run()
    assert len(snaps._history) == HISTORY_POINTS and snaps._history[-1]["lap"] == HISTORY_POINTS + 49
    snaps.s.current_run = SimpleNamespace(collector=SimpleNamespace(dwells=[]), stop=SimpleNamespace(last=None))
    snaps._follow_run()
    assert len(snaps._history) == 0, "a new run starts a new history"


def test_a_count_of_laps_is_said_in_the_singular_for_one():
    from companion.service.status_snapshot import laps_text

    assert [laps_text(n) for n in (0, 1, 2)] == ["0 laps", "1 lap", "2 laps"]
