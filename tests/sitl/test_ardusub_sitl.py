"""Acceptance against a real ArduSub SITL (issue 18's bar), skipped unless NF_ARDUSUB points at an ardusub
binary (tests/sitl/README.md). About 20 minutes of wall time: SITL, MAVProxy and the service run in wall
time. NF_SITL_CARRY_S sets how long the carried heading is watched (default 300 s; docs/service.md has
the figures of a 3600 s run). The bars every autopilot meets are acceptance_bars.py's; here what only
ArduSub shows."""

import pytest

import harness
from acceptance_bars import *  # noqa: F403  (the bars every autopilot meets, collected here)
from acceptance_bars import run_acceptance

pytestmark = [pytest.mark.sitl, pytest.mark.skipif(harness.ardusub_binary() is None, reason="NF_ARDUSUB is not set")]


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    return run_acceptance(tmp_path_factory.mktemp("sitl"))


def test_ekf3_says_it_aligned_its_yaw_to_our_first_heading(figures):
    """EKF3 announces the external-nav yaw it took ("yaw aligned" STATUSTEXT); EKF2 of PX4 says nothing."""
    assert figures["first_alignment"]["aligned_text"]


def test_ekf3_s_yaw_rate_stays_quiet_through_the_carry(figures):
    """ArduSub SITL's vehicle stands still; PX4's SIH adds about 0.8 deg/s of rate noise (not a bar there)."""
    assert figures["carry"]["max_abs_ekf_rate_dps"] < 0.05
