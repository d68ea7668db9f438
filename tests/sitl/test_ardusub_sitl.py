"""Acceptance against a real ArduSub SITL (issue 18's bar), skipped unless NF_ARDUSUB points at an ardusub
binary (tests/sitl/README.md). About 20 minutes of wall time: SITL, MAVProxy and the service run in wall
time. NF_SITL_CARRY_S sets how long the carried heading is watched (default 300 s; docs/service.md has
the figures of a 3600 s run). The bars every autopilot meets are acceptance_bars.py's; here what only
ArduSub shows."""

import pytest

import acceptance
import harness
from acceptance_bars import (  # noqa: F401  (collected here: the bars every autopilot meets)
    run_acceptance,
    test_a_90_deg_realignment_takes_within_5_s_without_overshoot,
    test_a_reason_longer_than_one_statustext_arrives_whole_through_the_autopilot_and_mavproxy,
    test_first_alignment_reaches_the_ekf_within_a_second_and_acks_within_qgcs_timeout,
    test_homing_with_the_switch_is_commanded_through_the_autopilot_and_mavproxy,
    test_qgc_broadcast_parameter_list_reaches_the_service_through_the_autopilot,
    test_setup_autopilot_finds_and_sets_what_injection_needs_across_a_restart,
    test_sigterm_stops_cleanly_and_says_the_yaw_is_unaided,
    test_start_cancel_and_status_cross_the_autopilot_and_mavproxy,
    test_the_carried_heading_holds_on_the_static_vehicle_and_its_sigma_is_honest,
)

pytestmark = [pytest.mark.sitl, pytest.mark.skipif(harness.ardusub_binary() is None, reason="NF_ARDUSUB is not set")]


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    return run_acceptance(acceptance, tmp_path_factory.mktemp("sitl"))


def test_ekf3_says_it_aligned_its_yaw_to_our_first_heading(figures):
    """EKF3 announces the external-nav yaw it took ("yaw aligned" STATUSTEXT); EKF2 of PX4 says nothing."""
    assert figures["first_alignment"]["aligned_text"]


def test_ekf3_s_yaw_rate_stays_quiet_through_the_carry(figures):
    """ArduSub SITL's vehicle stands still; PX4's SIH adds about 0.8 deg/s of rate noise (not a bar there)."""
    assert figures["carry"]["max_abs_ekf_rate_dps"] < 0.05
