"""Our estimator ("kalman", the one the service injects) pinned: on the golden recording, and in a seeded
Monte-Carlo against the Cramér-Rao bound with limits on how well its sigma is calibrated.

Expected values: tests/data/golden-kalman.json and monte-carlo-kalman.json, rebuilt by
`python3 tests/data/build_regression.py` when the estimator changes on purpose.
"""

import importlib.util
import json

import numpy as np
import pytest
from tests_support import DATA

_spec = importlib.util.spec_from_file_location("build_regression", DATA / "build_regression.py")
build = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(build)

# Design limits, whatever the stored figures: the RMS error at most 1.6 x the white-noise bound after
# every lap (bias instability and the drift model cost something; 24 runs measure the RMS to about
# +-15 %); the mean (error / sigma)^2 is 1 for an honest sigma, 0.25 for one twice too large, 4 for half.
LIMITS = {
    "rms_over_bound_max": 1.6,
    "coverage_1_sigma": (0.45, 0.92),
    "coverage_2_sigma_min": 0.8,
    "normalised_squared_error": (0.4, 2.5),
}


def test_kalman_on_the_golden_recording_gives_the_stored_heading_and_sigma():
    got, want = build.golden_kalman(), json.loads(build.GOLDEN_KALMAN.read_text())
    assert got["laps"] == want["laps"]
    assert got["heading_deg"] == pytest.approx(want["heading_deg"], abs=1e-6)
    assert got["sigma_deg"] == pytest.approx(want["sigma_deg"], rel=1e-6)
    np.testing.assert_allclose(got["heading_after_lap_deg"], want["heading_after_lap_deg"], atol=1e-6)
    np.testing.assert_allclose(got["sigma_after_lap_deg"], want["sigma_after_lap_deg"], rtol=1e-6)


@pytest.fixture(scope="module")
def monte_carlo():
    return build.kalman_monte_carlo()


def test_the_seeded_monte_carlo_gives_the_stored_figures(monte_carlo):
    want = json.loads(build.MONTE_CARLO.read_text())
    assert {k: monte_carlo[k] for k in ("runs", "laps", "first_seed")} == {k: want[k] for k in ("runs", "laps", "first_seed")}
    for key in ("rms_error_deg", "mean_sigma_deg", "white_noise_bound_deg"):
        np.testing.assert_allclose(monte_carlo[key], want[key], rtol=1e-5, err_msg=key)
    for key in ("coverage_1_sigma", "coverage_2_sigma"):
        assert monte_carlo[key] == want[key], key


def test_the_error_stays_near_the_cramer_rao_bound_and_the_sigma_is_calibrated(monte_carlo):
    assert max(monte_carlo["rms_over_bound"]) <= LIMITS["rms_over_bound_max"]
    low, high = LIMITS["coverage_1_sigma"]
    assert all(low <= c <= high for c in monte_carlo["coverage_1_sigma"]), monte_carlo["coverage_1_sigma"]
    assert min(monte_carlo["coverage_2_sigma"]) >= LIMITS["coverage_2_sigma_min"]
    low, high = LIMITS["normalised_squared_error"]
    assert low <= monte_carlo["mean_normalised_squared_error"] <= high
