"""Acceptance against a real PX4 SITL (issue 28; SIH quadrotor on the ground, disarmed), skipped unless
NF_PX4 points at a px4 binary (tests/sitl/PX4.md). The same phases as test_ardusub_sitl.py through
acceptance.py --autopilot px4; NF_SITL_CARRY_S sets how long the carried heading is watched (default
300 s)."""

import json
import os

import pytest

import acceptance
import px4_harness

from companion.domain import live_settings
from companion.mavlink import enums as mavlink

pytestmark = [pytest.mark.sitl, pytest.mark.slow, pytest.mark.skipif(px4_harness.px4_binary() is None, reason="NF_PX4 is not set")]


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("px4")
    acceptance.main(["--out", str(out), "--autopilot", "px4", "--carry-s", os.environ.get("NF_SITL_CARRY_S", "300")])
    return json.loads((out / "figures.json").read_text())


def test_setup_autopilot_finds_and_sets_ekf2s_vision_yaw_parameters(figures):
    assert figures["setup_autopilot_rc"] == 0 and figures["setup_autopilot_after_restart_rc"] == 0


def test_qgc_broadcast_parameter_list_reaches_the_service_through_px4(figures):
    p = figures["param_list_broadcast"]
    assert p["names"] == sorted(s.param for s in live_settings.LIVE_SETTINGS)
    assert p["indices"] == list(range(len(live_settings.LIVE_SETTINGS))) and p["counts"] == [len(live_settings.LIVE_SETTINGS)]
    assert p["autopilot_params"] > 100


def test_start_cancel_and_status_cross_px4_and_mavproxy(figures):
    assert figures["cancel"]["actions"] == ["Cancel", "Start north-finding", "Start, 1 deg target"]
    assert figures["cancel"]["cancel_ack_result"] == mavlink.MAV_RESULT_ACCEPTED and figures["cancel"]["cancelled_ack_s"] < 2.0
    saw = figures["gcs_saw"]
    assert {"NF_STATE", "NF_PROG", "NF_QUAL", "NF_HDG", "NF_SIG", "NF_EKF_ERR"} <= set(saw["named_values"])
    assert "NF: acquiring" in saw["state_texts"] and "NF: injecting" in saw["state_texts"]


def test_first_alignment_reaches_ekf2_within_a_second(figures):
    f = figures["first_alignment"]
    assert f["time_to_1deg_s"] is not None and f["time_to_1deg_s"] < 1.0
    assert f["progress_monotone"] and f["progress_first_last"][1] == 99
    assert f["progress_max_gap_s"] is not None and f["progress_max_gap_s"] < 1.2      # within QGC's ack timeout


def test_the_carried_heading_holds_on_the_static_vehicle(figures):
    c = figures["carry"]
    assert c["max_abs_ekf_minus_ours_over_sigma"] < 3.0 and c["max_abs_ours_minus_truth_over_sigma"] < 3.0
    assert c["sigma_end_deg"] >= c["sigma_start_deg"]


def test_a_90_deg_realignment_takes_within_5_s_without_overshoot(figures):
    r = figures["realignment"]
    assert abs(r["change_deg"]) > 80.0
    assert r["time_to_1deg_s"] is not None and r["time_to_1deg_s"] < 5.0 and r["overshoot_deg"] < 2.0


def test_sigterm_stops_cleanly(figures):
    s = figures["sigterm"]
    assert s["rc"] == 143 and set(s["journals"].values()) <= {"done", "failed"}
