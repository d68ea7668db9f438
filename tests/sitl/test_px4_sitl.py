"""Acceptance against a real PX4 SITL (issue 28; SIH quadrotor on the ground, disarmed), skipped unless
NF_PX4 points at a px4 binary (tests/sitl/PX4.md). The bars of the ArduSub suite (acceptance_bars.py)
through acceptance.py --autopilot px4; NF_SITL_CARRY_S sets how long the carried heading is watched
(default 300 s)."""

import pytest

import acceptance
import px4_harness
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

pytestmark = [pytest.mark.sitl, pytest.mark.slow, pytest.mark.skipif(px4_harness.px4_binary() is None, reason="NF_PX4 is not set")]


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    return run_acceptance(acceptance, tmp_path_factory.mktemp("px4"), "--autopilot", "px4")

