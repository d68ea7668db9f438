"""Shared fixtures: simulated recordings with known truth, built once per test session."""

import shutil
from pathlib import Path

import pytest
from hypothesis import settings

from companion.procedure.schedule import paper_schedule
from sim.rig import simulate_recording
from sim.scenario import SimScenario

# No wall-clock deadline for property tests: on a loaded 2-core CI machine a 6 ms example can take 500 ms
# (seen), and the examples are bounded by their count anyway.
settings.register_profile("north-finder", deadline=None)
settings.load_profile("north-finder")

DATA = Path(__file__).resolve().parent / "data"
GOLDEN = DATA / "golden-recording"


@pytest.fixture
def golden_copy(tmp_path) -> Path:
    """A writable copy of the golden recording."""
    dst = tmp_path / "golden"
    shutil.copytree(GOLDEN, dst)
    return dst


@pytest.fixture(scope="session")
def short_sim_recording(tmp_path_factory) -> Path:
    """Two laps of the tactical profile, 5 s dwells at 20 Hz."""
    out = tmp_path_factory.mktemp("rec") / "short"
    scenario = SimScenario(latitude_deg=35.26, true_heading_deg=101.25, profile="tactical-mems", seed=11, sample_rate_hz=20.0)
    simulate_recording(scenario, 2, out, paper_schedule(5.0))
    return out
