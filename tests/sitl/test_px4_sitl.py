"""Acceptance against a real PX4 SITL (issue 28; SIH quadrotor on the ground, disarmed), skipped unless
NF_PX4 points at a px4 binary (tests/sitl/PX4.md). The bars of the ArduSub suite (acceptance_bars.py)
through acceptance.py --autopilot px4; NF_SITL_CARRY_S sets how long the carried heading is watched
(default 300 s)."""

import pytest

import px4_harness
from acceptance_bars import *  # noqa: F403  (the bars every autopilot meets, collected here)
from acceptance_bars import run_acceptance

pytestmark = [pytest.mark.sitl, pytest.mark.slow, pytest.mark.skipif(px4_harness.px4_binary() is None, reason="NF_PX4 is not set")]


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    return run_acceptance(tmp_path_factory.mktemp("px4"), "--autopilot", "px4")

