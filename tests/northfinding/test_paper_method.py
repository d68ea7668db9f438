"""The paper's method end to end on simulated recordings with known truth."""


import numpy as np
import pytest

from companion.storage.calibration_file import load_accel_calibration
from companion.domain.exceptions import MethodInputError
from companion.northfinding.circular import wrap_180
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.methods import estimate_heading
from companion.northfinding.paper_method import RESOLUTION_DEG, estimate_paper, fit_bias_deg
from companion.northfinding.phase_fit import lap_initial_azimuth, lap_initial_azimuth_batch
from companion.northfinding.position_pipeline import PaperPipelineParams
from companion.procedure.schedule import Schedule, paper_schedule
from companion.storage.recording import read_recording
from companion.northfinding.dwell_stats import summarise_dwells
from sim.rig import simulate_recording
from sim.scenario import SimScenario

LAT = 35.26
A = horizontal_earth_rate_dps(LAT)
IDX = np.arange(17)
YAW = IDX * 22.5


def _record(tmp_path, heading, profile="ideal", laps=2, dwell=5.0, seed=1, rate=20.0, **kw):
    sc = SimScenario(latitude_deg=LAT, true_heading_deg=heading, profile=profile, seed=seed, sample_rate_hz=rate, **kw)
    run = simulate_recording(sc, laps, tmp_path / f"r{heading}-{profile}-{seed}", paper_schedule(dwell))
    return read_recording(run.directory)


@pytest.mark.parametrize("heading", [0.3, 101.25, 180.0, 275.0, 359.8])
def test_ideal_gyro_only_recovers_the_truth(tmp_path, heading):
    rec = _record(tmp_path, heading)
    params = PaperPipelineParams(fusion_weights=(1.0, 0.0, 0.0, 0.0))
    res = estimate_paper(summarise_dwells(rec.dwells(), load_accel_calibration(), params), LAT, load_accel_calibration(), params)
    assert abs(wrap_180(res.heading_deg - rec.meta.truth_heading_deg)) < 1e-3
    assert 0.0 <= res.heading_deg < 360.0
    assert res.positions_missing == ()


@pytest.mark.parametrize("heading", [101.25, 33.0, 230.0])
def test_ideal_paper_weights_show_exactly_the_predicted_fit_bias(tmp_path, heading):
    """docs/method.md 'Caution (fit)': the fused amplitude is 0.6 A, which biases the 9-point half-lap fit."""
    rec = _record(tmp_path, heading)
    res = estimate_paper(summarise_dwells(rec.dwells(), load_accel_calibration(), PaperPipelineParams()), LAT, load_accel_calibration())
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
    res = estimate_paper(summarise_dwells(rec.dwells(), load_accel_calibration(), PaperPipelineParams()), LAT, load_accel_calibration())
    truth = rec.meta.truth_heading_deg
    bias = wrap_180(lap_initial_azimuth(IDX, YAW, 0.6 * A * np.cos(np.radians(YAW + truth)), A).azimuth_deg - truth)
    sigma = _predicted_sigma_deg(res, truth, laps)
    error = wrap_180(res.heading_deg - truth)
    assert abs(error - bias) < 4.0 * sigma, f"error {error:.2f}, fit bias {bias:.2f}, sigma {sigma:.2f}"
    assert res.sigma_deg is not None and 0.0 < res.sigma_deg < 90.0
    assert res.laps_used == laps and len(res.per_lap_heading_deg) == laps


def test_partial_lap_is_used_and_reported(tmp_path):
    rec = _record(tmp_path, 101.25)
    dwells = rec.dwells()[:29]
    gyro_only = PaperPipelineParams(fusion_weights=(1.0, 0, 0, 0))
    res = estimate_paper(summarise_dwells(dwells, load_accel_calibration(), gyro_only), LAT, load_accel_calibration(), gyro_only)
    assert abs(wrap_180(res.heading_deg - rec.meta.truth_heading_deg)) < 1e-3
    assert any("partial laps" in n for n in res.notes)


def test_other_schedules_are_refused_with_a_clear_message(tmp_path):
    sc = SimScenario(latitude_deg=LAT, true_heading_deg=10.0, profile="ideal", seed=1, sample_rate_hz=20.0)
    run = simulate_recording(sc, 1, tmp_path / "r", Schedule((0.0, 180.0, 90.0, 270.0), 2.0, "pairs"))
    with pytest.raises(MethodInputError, match="needs the paper's schedule.*position 1 is at yaw 180"):
        estimate_paper(summarise_dwells(read_recording(run.directory).dwells(), load_accel_calibration(), PaperPipelineParams()), LAT, load_accel_calibration())


def test_result_json_form(tmp_path):
    rec = _record(tmp_path, 101.25)
    d = estimate_paper(summarise_dwells(rec.dwells(), load_accel_calibration(), PaperPipelineParams()), LAT, load_accel_calibration()).to_dict()
    for key in ("heading_deg", "laps", "per_lap_heading_deg", "method", "sigma_deg", "positions_missing"):
        assert key in d
    assert d["method"] == "paper" and 0.0 < d["sigma_deg"] < 5.0


def test_on_the_noise_free_profile_the_error_is_the_fit_bias_and_sigma_says_so(tmp_path):
    """`simulate --profile ideal` then `replay --method paper`: -0.654 deg at 101.25, every stage exact (the
    Eq. 12 values are 0.6 A cos(psi + H) to 1e-11 deg/s): the fixed-amplitude Eq. 2 fit of the 9-point half.
    Identical laps, so the lap scatter is 0; sigma is the fit bias and the resolution in quadrature."""
    rec = _record(tmp_path, 101.25)
    res = estimate_paper(summarise_dwells(rec.dwells(), load_accel_calibration(), PaperPipelineParams()), LAT, load_accel_calibration())
    truth = rec.meta.truth_heading_deg
    values = np.array([p.value_dps for p in res.positions if p.lap == 0])
    assert np.max(np.abs(values - 0.6 * A * np.cos(np.radians(YAW + truth)))) < 1e-11
    error = wrap_180(res.heading_deg - truth)
    assert error == pytest.approx(-0.654, abs=5e-4)
    assert res.sigma_deg == pytest.approx(np.hypot(error, RESOLUTION_DEG), abs=1e-3)
    assert any("fit bias at this heading -0.654" in n for n in res.notes)


def test_identical_laps_without_fit_bias_give_the_resolution_floor_not_zero(tmp_path):
    """Gyro-only weights: no fit bias, identical noise-free laps, no scatter: sigma is the stated floor."""
    rec = _record(tmp_path, 33.0)
    gyro_only = PaperPipelineParams(fusion_weights=(1.0, 0, 0, 0))
    res = estimate_paper(summarise_dwells(rec.dwells(), load_accel_calibration(), gyro_only), LAT, load_accel_calibration(), gyro_only)
    assert abs(wrap_180(res.heading_deg - rec.meta.truth_heading_deg)) < 3e-3
    assert res.sigma_deg == pytest.approx(RESOLUTION_DEG, rel=1e-3)


def test_the_resolution_floor_covers_curve_fits_tolerance():
    """RESOLUTION_DEG: curve_fit's Eq. 2 phase against the exact least-squares minimum (Newton,
    fit_phase_deg_batch) on noise-free fused laps at every 2 deg of heading: under 0.003 deg."""
    headings = np.arange(0.0, 360.0, 2.0)
    laps = 0.6 * A * np.cos(np.radians(YAW[None, :] + headings[:, None]))
    exact = lap_initial_azimuth_batch(laps, A)
    worst = max(abs(wrap_180(lap_initial_azimuth(IDX, YAW, row, A).azimuth_deg - e)) for row, e in zip(laps, exact))
    assert worst < 0.003 < RESOLUTION_DEG


def test_the_fit_bias_is_the_one_measured_on_noise_free_laps():
    for heading in (0.0, 33.0, 101.25, 230.0):
        used = np.ones(17, bool)
        used[[3, 12]] = False
        x = np.where(used, 0.6 * A * np.cos(np.radians(YAW + heading)), np.nan)
        measured = wrap_180(lap_initial_azimuth_batch(x[None, :], A)[0] - heading)
        assert fit_bias_deg(heading, used, A, PaperPipelineParams()) == pytest.approx(measured, abs=1e-9)


def test_one_lap_gives_no_heading_and_says_why(tmp_path):
    rec = _record(tmp_path, 101.25, laps=1)
    with pytest.raises(MethodInputError, match="scatter between laps: 1 of 1 lap.s. gave an estimate, it needs 2 or more"):
        estimate_paper(summarise_dwells(rec.dwells(), load_accel_calibration(), PaperPipelineParams()), LAT, load_accel_calibration())


def test_no_heading_when_no_lap_gives_one_even_if_their_median_would(tmp_path):
    """A cut or patchy recording: each lap has 2 positions per half (fewer than 3), the per-position median
    over laps 4; it used to give a heading from "0 laps used" (33.26 deg for a truth of 123)."""
    rec = _record(tmp_path, 123.0)
    keep = {0: {0, 1, 8, 9}, 1: {2, 3, 10, 11}}
    dwells = [d for d in rec.dwells() if d.position in keep[d.lap]]
    with pytest.raises(MethodInputError, match="no lap has enough usable positions for the Eq. 2 fit"):
        estimate_paper(summarise_dwells(dwells, load_accel_calibration(), PaperPipelineParams()), LAT, load_accel_calibration())
    with pytest.raises(MethodInputError, match="no lap has enough usable positions"):
        estimate_heading("paper", summarise_dwells(dwells, load_accel_calibration(), PaperPipelineParams()), LAT, load_accel_calibration())
