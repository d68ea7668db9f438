"""The paper's method end to end on simulated recordings with known truth."""


import numpy as np
import pytest

from companion.storage.calibration_file import load_accel_calibration
from companion.domain.exceptions import MethodInputError
from companion.northfinding.circular import wrap_180
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.paper_method import estimate_paper
from companion.northfinding.phase_fit import lap_initial_azimuth
from companion.northfinding.position_pipeline import PaperPipelineParams
from companion.procedure.schedule import Schedule, paper_schedule
from companion.storage.recording import read_recording
from sim.rig import simulate_recording
from sim.scenario import SimScenario

LAT = 35.26
A = horizontal_earth_rate_dps(LAT)
IDX = np.arange(17)
YAW = IDX * 22.5


def _record(tmp_path, heading, profile="ideal", laps=1, dwell=5.0, seed=1, rate=20.0, **kw):
    sc = SimScenario(latitude_deg=LAT, true_heading_deg=heading, profile=profile, seed=seed, sample_rate_hz=rate, **kw)
    run = simulate_recording(sc, laps, tmp_path / f"r{heading}-{profile}-{seed}", paper_schedule(dwell))
    return read_recording(run.directory)


@pytest.mark.parametrize("heading", [0.3, 101.25, 180.0, 275.0, 359.8])
def test_ideal_gyro_only_recovers_the_truth(tmp_path, heading):
    rec = _record(tmp_path, heading)
    params = PaperPipelineParams(fusion_weights=(1.0, 0.0, 0.0, 0.0))
    res = estimate_paper(rec.dwells(), LAT, load_accel_calibration(), params)
    assert abs(wrap_180(res.heading_deg - rec.meta.truth_heading_deg)) < 1e-3
    assert 0.0 <= res.heading_deg < 360.0
    assert res.positions_missing == ()


@pytest.mark.parametrize("heading", [101.25, 33.0, 230.0])
def test_ideal_paper_weights_show_exactly_the_predicted_fit_bias(tmp_path, heading):
    """METHOD.md 'Caution (fit)': the fused amplitude is 0.6 A, which biases the 9-point half-lap fit."""
    rec = _record(tmp_path, heading)
    res = estimate_paper(rec.dwells(), LAT, load_accel_calibration())
    truth = rec.meta.truth_heading_deg
    predicted = lap_initial_azimuth(IDX, YAW, 0.6 * A * np.cos(np.radians(YAW + truth)), A).azimuth_deg
    assert abs(wrap_180(res.heading_deg - predicted)) < 0.02
    assert abs(wrap_180(predicted - truth)) > 0.05


def _predicted_sigma_deg(res, truth, laps):
    """Heading s.d. implied by the recording's own per-position noise (residuals about the known truth),
    propagated through the linearised Eq. 2 half-lap fits and the per-position median over laps."""
    x = np.full((laps, 17), np.nan)
    for p in res.positions:
        x[p.lap, p.position] = p.value_dps
    model = 0.6 * A * np.cos(np.radians(YAW + truth))
    sigma_pos = np.nanstd(x - model)
    sens = A * np.sin(np.radians(YAW + truth))
    halves = [sigma_pos / np.sqrt(np.sum(sens[h] ** 2)) for h in (slice(0, 8), slice(8, 17))]
    sigma_lap = 0.5 * np.hypot(*halves)
    return np.degrees(sigma_lap * 1.2533 / np.sqrt(laps))


@pytest.mark.parametrize("heading, seed", [(101.25, 21), (8.0, 22), (300.0, 23)])
def test_noisy_recording_replays_within_the_noise_derived_tolerance(tmp_path, heading, seed):
    laps = 4
    rec = _record(tmp_path, heading, profile="tactical-mems", laps=laps, dwell=25.0, seed=seed, rate=50.0, base_tilt_deg=(1.5, -1.0))
    res = estimate_paper(rec.dwells(), LAT, load_accel_calibration())
    truth = rec.meta.truth_heading_deg
    bias = wrap_180(lap_initial_azimuth(IDX, YAW, 0.6 * A * np.cos(np.radians(YAW + truth)), A).azimuth_deg - truth)
    sigma = _predicted_sigma_deg(res, truth, laps)
    error = wrap_180(res.heading_deg - truth)
    assert abs(error - bias) < 4.0 * sigma, f"error {error:.2f}, fit bias {bias:.2f}, sigma {sigma:.2f}"
    assert res.sigma_deg is not None and 0.0 < res.sigma_deg < 90.0
    assert res.laps_used == laps and len(res.per_lap_heading_deg) == laps


def test_partial_lap_is_used_and_reported(tmp_path):
    rec = _record(tmp_path, 101.25)
    dwells = rec.dwells()[:12]
    res = estimate_paper(dwells, LAT, load_accel_calibration(), PaperPipelineParams(fusion_weights=(1.0, 0, 0, 0)))
    assert abs(wrap_180(res.heading_deg - rec.meta.truth_heading_deg)) < 1e-3
    assert any("partial laps" in n for n in res.notes)


def test_other_schedules_are_refused_with_a_clear_message(tmp_path):
    sc = SimScenario(latitude_deg=LAT, true_heading_deg=10.0, profile="ideal", seed=1, sample_rate_hz=20.0)
    run = simulate_recording(sc, 1, tmp_path / "r", Schedule((0.0, 180.0, 90.0, 270.0), 2.0, "pairs"))
    with pytest.raises(MethodInputError, match="needs the paper's schedule.*position 1 is at yaw 180"):
        estimate_paper(read_recording(run.directory).dwells(), LAT, load_accel_calibration())


def test_result_json_form(tmp_path):
    rec = _record(tmp_path, 101.25)
    d = estimate_paper(rec.dwells(), LAT, load_accel_calibration()).to_dict()
    for key in ("heading_deg", "laps", "per_lap_heading_deg", "method", "sigma_deg", "positions_missing"):
        assert key in d
    assert d["method"] == "paper" and d["sigma_deg"] is None
