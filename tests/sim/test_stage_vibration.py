"""The stage's vibration while the yaw stepper turns (sim/stage_vibration.py, SimWorld.stage_vibration_dps):
tones at the electrical frequency's harmonics through the gyro's signal chain, aliased to the recorded rate."""

from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from companion.hardware.icm42688p import AAF_ROWS, Icm42688pSettings
from companion.procedure.carousel import CAROUSEL_GEAR_RATIO
from sim.noise_profile import load_noise_profile
from sim.scenario import SimScenario
from sim.stage_vibration import GyroSignalChain, StageVibration, aliased_hz, butterworth_response, tone_readings_dps
from sim.world import SimWorld

ICM_CHAIN = GyroSignalChain(odr_hz=1000.0, aaf_bandwidth_hz=213.0, aaf_order=2, ui_bandwidth_hz=250.0, ui_order=2, fifo_mean=True)
STEPS_PER_TURN = 2048 * CAROUSEL_GEAR_RATIO / 64.0


def _step_rate_hz(rpm: float) -> float:
    return rpm / 60.0 * STEPS_PER_TURN


def test_the_step_tone_appears_at_its_aliased_frequency_with_the_chains_attenuation():
    """10 rpm: 339.65 full steps/s; harmonic 4 of the electrical frequency is the step frequency, which at
    100 Hz appears at 39.65 Hz, with amplitude A |G(339.65 Hz)| (2nd-order 213 Hz and 250 Hz Butterworth,
    mean of 10 ODR samples: 0.366 x 0.476 x 0.109)."""
    rate = _step_rate_hz(10.0)
    assert rate == pytest.approx(339.65, abs=0.01)
    spec = StageVibration(((0.0, 0.0, 0.0),) * 3 + ((1.0, 0.0, 0.0),))
    fs, n = 100.0, 20000
    t = np.arange(1, n + 1) / fs
    x = tone_readings_dps(t, 0.0, 0.0, rate, 1, spec, np.zeros((4, 3)), ICM_CHAIN, fs)[:, 0]
    spectrum = np.abs(np.fft.rfft(x * np.hanning(n))) * 2.0 / np.sum(np.hanning(n))
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    assert freqs[np.argmax(spectrum)] == pytest.approx(39.65, abs=0.01)
    assert float(aliased_hz(rate, fs)) == pytest.approx(39.65, abs=0.01)
    expected = 1.0 / np.sqrt(1 + (rate / 213.0) ** 4) / np.sqrt(1 + (rate / 250.0) ** 4) * abs(np.sin(np.pi * rate / 100.0) / (10 * np.sin(np.pi * rate / 1000.0)))
    assert expected == pytest.approx(0.0190, abs=2e-4)
    assert np.max(np.abs(x)) == pytest.approx(expected, rel=1e-3)


def test_the_chains_gain_matches_a_time_domain_simulation_of_the_filters_odr_and_fifo_mean():
    """Independent truth: the tone through scipy's analog Butterworth filters (lsim at 64 kHz), sampled at
    the ODR, each recorded sample the mean of the last 10 ODR samples."""
    f, fs = 84.9, 100.0
    dense = 64000.0
    td = np.arange(0, 2.0, 1.0 / dense)
    u = np.cos(2 * np.pi * f * td + 0.3)
    y = u
    for fc in (213.0, 250.0):
        b, a = signal.butter(2, 2 * np.pi * fc, analog=True)
        _, y, _ = signal.lsim((b, a), y, td)
    odr_idx = np.arange(64, td.size, 64)  # every 1 ms
    odr = y[odr_idx]
    means = np.array([odr[k - 9: k + 1].mean() for k in range(9, odr.size, 10)])
    t_rec = td[odr_idx[9::10]]
    ours = tone_readings_dps(t_rec, 0.0, 0.0, 4.0 * f, 1, StageVibration(((1.0, 0.0, 0.0),)), np.array([[0.3, 0.0, 0.0]]), ICM_CHAIN, fs)[:, 0]
    settled = t_rec > 0.2
    assert np.max(np.abs(ours[settled] - means[settled])) < 1e-4
    assert np.max(np.abs(ours[settled])) > 0.1  # the comparison is not of two near-zero signals


def test_a_reversal_keeps_the_frequency_and_the_amplitude():
    spec = StageVibration(((0.0, 1.0, 0.0),))
    t = np.arange(1, 5001) / 100.0
    fwd = tone_readings_dps(t, 0.0, 0.0, 300.0, 1, spec, np.zeros((1, 3)), ICM_CHAIN, 100.0)[:, 1]
    back = tone_readings_dps(t, 0.0, 0.0, 300.0, -1, spec, np.zeros((1, 3)), ICM_CHAIN, 100.0)[:, 1]
    assert np.max(np.abs(fwd)) == pytest.approx(np.max(np.abs(back)), rel=1e-3)
    spectra = [np.abs(np.fft.rfft(x)) for x in (fwd, back)]
    assert np.argmax(spectra[0]) == np.argmax(spectra[1])


def test_butterworth_is_3_db_down_at_its_bandwidth():
    for order in (1, 2, 3):
        assert abs(complex(butterworth_response(200.0, 200.0, order))) == pytest.approx(1 / np.sqrt(2), rel=1e-9)


def test_the_icm42688p_profile_states_its_drivers_default_chain():
    chain = load_noise_profile("icm42688p").gyro.signal_chain
    s = Icm42688pSettings()
    assert chain is not None
    assert chain.odr_hz == s.output_rate_hz
    assert chain.aaf_bandwidth_hz == AAF_ROWS[s.aaf_delt][0]
    assert chain.ui_bandwidth_hz == s.ui_filter_bandwidth_hz
    assert chain.ui_order == s.ui_filter_order + 1
    assert chain.fifo_mean == (s.read_mode == "fifo")


def _world(profile) -> SimWorld:
    sc = SimScenario(latitude_deg=35.26, true_heading_deg=20.0, profile="ideal", seed=3, sample_rate_hz=100.0, yaw_gear_ratio=CAROUSEL_GEAR_RATIO)
    return SimWorld(sc, profile)


def test_the_world_adds_the_stages_tones_only_while_it_turns():
    ideal = load_noise_profile("ideal")
    shaken = replace(ideal, gyro=replace(ideal.gyro, stage_vibration=StageVibration(((0.0,) * 3,) * 3 + ((0.5, 0.0, 0.0),)), signal_chain=ICM_CHAIN))
    quiet_w, shaken_w = _world(ideal), _world(shaken)
    period = 1.0 / _step_rate_hz(10.0)
    n = 600
    diffs = []
    for w in (quiet_w, shaken_w):
        block, _ = w.acquire_turning(n, 100.0, int(round(n / 100.0 / period)), period)
        diffs.append(block.gyro_dps[:, 0])
    d = diffs[1] - diffs[0]
    assert np.max(np.abs(d)) == pytest.approx(0.5 * 0.0190, rel=0.01)
    spectrum = np.abs(np.fft.rfft(d))
    assert np.fft.rfftfreq(n, 0.01)[np.argmax(spectrum)] == pytest.approx(39.65, abs=0.2)
    still = [w.acquire(200, 100.0).gyro_dps[:, 0] for w in (quiet_w, shaken_w)]
    assert np.array_equal(still[0], still[1])


def test_the_broadband_term_is_a_density_per_sample_sd_d_over_sqrt_dt():
    ideal = load_noise_profile("ideal")
    shaken = replace(ideal, gyro=replace(ideal.gyro, stage_vibration=StageVibration((), 2.0e-3)))
    w = _world(shaken)
    period = 1.0 / _step_rate_hz(10.0)
    block, _ = w.acquire_turning(20000, 100.0, int(round(200.0 / period)), period)
    assert np.std(block.gyro_dps[:, 0]) == pytest.approx(2.0e-3 / np.sqrt(0.01), rel=0.03)
