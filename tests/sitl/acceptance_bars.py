"""The acceptance's bars, the same for every autopilot (issues 18 and 28): each test module of an autopilot
(test_ardusub_sitl.py, test_px4_sitl.py) defines the `figures` fixture (one acceptance.py run against its
SITL) and imports these tests, then adds what only its firmware shows. Not collected on its own (no test_
prefix): without a `figures` fixture the tests have nothing to judge."""

import json
import os

import acceptance

from companion.domain import live_settings
from companion.mavlink import enums as mavlink

QGC_ACK_TIMEOUT_S = 1.2
"""QGroundControl gives up on a command after 1.2 s without an ack (MavCommandQueue::_ackTimeoutMSecs)."""


def run_acceptance(out, *args) -> dict:
    """One acceptance.py run into `out` (NF_SITL_CARRY_S: how long the carry is watched, default 300 s): its figures."""
    acceptance.main(["--out", str(out), *args, "--carry-s", os.environ.get("NF_SITL_CARRY_S", "300")])
    return json.loads((out / "figures.json").read_text())


def test_setup_autopilot_finds_and_sets_what_injection_needs_across_a_restart(figures):
    assert figures["setup_autopilot_rc"] == 0 and figures["setup_autopilot_after_restart_rc"] == 0


def test_homing_with_the_switch_is_commanded_through_the_autopilot_and_mavproxy(figures):
    h = figures["homing"]
    assert h["in_progress_ack"] and h["accepted_after_s"] < 60.0 and h["homing_text"]
    assert {6, 7, 0} <= set(h["nf_states_seen"])


def test_a_reason_longer_than_one_statustext_arrives_whole_through_the_autopilot_and_mavproxy(figures):
    t = figures["long_statustext"]
    assert t["text"] == "NF: start: laps (param1) 5000 must be a whole number in 1..1000 or 0"
    assert t["bytes"] > 50 and t["chunks_at_gcs"] >= 2


def test_qgc_broadcast_parameter_list_reaches_the_service_through_the_autopilot(figures):
    """QGroundControl asks every component at once (PARAM_REQUEST_LIST to component 0); the autopilot's
    routing forwards it, and the ground station gets each NF_* once, with its index and the count."""
    p = figures["param_list_broadcast"]
    assert p["names"] == sorted(s.param for s in live_settings.LIVE_SETTINGS)
    assert p["indices"] == list(range(len(live_settings.LIVE_SETTINGS))) and p["counts"] == [len(live_settings.LIVE_SETTINGS)]
    assert p["autopilot_params"] > 100


def test_start_cancel_and_status_cross_the_autopilot_and_mavproxy(figures):
    """Started by the shipped QGC action "Start, 1 deg target", cancelled by its "Cancel"."""
    assert figures["cancel"]["actions"] == ["Cancel", "Start north-finding", "Start, 1 deg target"]
    assert figures["cancel"]["cancel_ack_result"] == mavlink.MAV_RESULT_ACCEPTED and figures["cancel"]["cancelled_ack_s"] < 2.0
    saw = figures["gcs_saw"]
    assert {"NF_STATE", "NF_PROG", "NF_QUAL", "NF_HDG", "NF_SIG", "NF_EKF_ERR"} <= set(saw["named_values"])
    assert "NF: acquiring" in saw["state_texts"] and "NF: injecting" in saw["state_texts"]


def test_first_alignment_reaches_the_ekf_within_a_second_and_acks_within_qgcs_timeout(figures):
    f = figures["first_alignment"]
    assert f["time_to_1deg_s"] is not None and f["time_to_1deg_s"] < 1.0
    assert f["progress_monotone"] and f["progress_first_last"][1] == 99 and f["progress_acks"] > 100
    assert f["progress_max_gap_s"] is not None and f["progress_max_gap_s"] < QGC_ACK_TIMEOUT_S


def test_the_carried_heading_holds_on_the_static_vehicle_and_its_sigma_is_honest(figures):
    """Ours within 3 sigma of the truth all through the carry, and the EKF's yaw with ours: within 1 deg (the
    first alignment's bar; 0.24-0.34 deg measured on both firmwares), not just within the 3 sigma."""
    c = figures["carry"]
    assert c["max_abs_ekf_minus_ours_deg"] < 1.0 and c["max_abs_ekf_minus_ours_over_sigma"] < 3.0 and c["max_abs_ours_minus_truth_over_sigma"] < 3.0
    assert c["sigma_end_deg"] >= c["sigma_start_deg"]


def test_a_90_deg_realignment_takes_within_5_s_without_overshoot(figures):
    r = figures["realignment"]
    assert abs(r["change_deg"]) > 80.0
    assert r["time_to_1deg_s"] is not None and r["time_to_1deg_s"] < 5.0 and r["overshoot_deg"] < 2.0


def test_sigterm_stops_cleanly_and_says_the_yaw_is_unaided(figures):
    s = figures["sigterm"]
    assert s["rc"] == 143 and set(s["journals"].values()) <= {"done", "failed"}
    assert any("unaided" in t for t in s["texts"])


__all__ = [name for name in dir() if name.startswith("test_")]
"""What a firmware's test module takes with `from acceptance_bars import *`: the tests, nothing else."""
