"""The Allan figures read by `north-finder allan` recover each simulated profile's noise."""

from dataclasses import replace

import numpy as np
import pytest

from companion.northfinding.allan_deviation import allan_figures, pooled_allan
from sim.noise_profile import load_noise_profile
from sim.scenario import SimScenario
from sim.world import SimWorld


@pytest.mark.parametrize("name", ["paper-mpu9250", "datasheet-mpu9250", "tactical-mems"])
def test_figures_match_the_profile(name):
    full = load_noise_profile(name)
    profile = replace(full, gyro=replace(full.gyro, outlier_probability=0.0))
    world = SimWorld(SimScenario(latitude_deg=35.26, true_heading_deg=90.0, profile=name, seed=8, sample_rate_hz=10.0), profile)
    block = world.acquire(10 * 4 * 3600, 10.0)
    f = allan_figures(pooled_allan([block.gyro_dps[:, 0]], 10.0))
    g = profile.gyro
    assert f.white_noise_tau_s == 1.0
    assert f.white_noise == pytest.approx(np.hypot(g.white_noise_dps_rthz[0], g.bias_instability_dps[0]), rel=0.05)
    corner = (g.white_noise_dps_rthz[0] / g.bias_instability_dps[0]) ** 2
    if corner < 300:
        assert f.bias_instability == pytest.approx(g.bias_instability_dps[0], rel=0.35)
    fa = allan_figures(pooled_allan([block.accel_mps2[:, 0]], 10.0))
    assert fa.white_noise == pytest.approx(np.hypot(profile.accel.white_noise_mps2_rthz[0], profile.accel.bias_instability_mps2[0]), rel=0.05)


def test_segments_are_pooled_without_crossing_gaps():
    rng = np.random.default_rng(0)
    segs = [rng.normal(k * 100.0, 1.0, 400) for k in range(10)]
    c = pooled_allan(segs, 10.0)
    assert c.adev[0] == pytest.approx(1.0, rel=0.05)
    assert c.adev.max() < 1.5


def test_rate_random_walk_is_read_when_the_curve_rises():
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.normal(0, 0.01, 200000)) + rng.normal(0, 0.01, 200000)
    f = allan_figures(pooled_allan([x], 1.0))
    assert f.rate_random_walk == pytest.approx(0.01, rel=0.3)


def _allantools_pooled(segments, rate_hz):
    """The pooled curve as the package computed it with allantools.oadev (the reference)."""
    allantools = pytest.importorskip("allantools")
    segments = [np.asarray(s, dtype=float) for s in segments if len(s) >= 8]
    longest = max(s.size for s in segments)
    m = np.unique(np.concatenate([2 ** np.arange(0, int(np.log2(longest // 8)) + 1), [max(1, round(rate_hz))]]))
    taus = m[m <= longest // 8] / rate_hz
    num, den = np.zeros(taus.size), np.zeros(taus.size)
    for s in segments:
        usable = taus[taus * rate_hz <= s.size // 8]
        if usable.size == 0:
            continue
        t, ad, _, n = allantools.oadev(s, rate=rate_hz, data_type="freq", taus=usable)
        idx = np.searchsorted(taus, t - 1e-12)
        np.add.at(num, idx, np.asarray(ad) ** 2 * np.asarray(n))
        np.add.at(den, idx, np.asarray(n))
    ok = den > 0
    return taus[ok], np.sqrt(num[ok] / den[ok]), den[ok]


@pytest.mark.parametrize("rate_hz, lengths", [(100.0, [2500] * 17 + [2499, 40, 7, 9000]), (10.0, [144000]), (3.7, [100, 33, 2000])])
def test_dwell_by_dwell_sums_equal_allantools_pooled(rate_hz, lengths):
    rng = np.random.default_rng(len(lengths))
    segs = [3e-3 + 0.5 * k + np.cumsum(rng.normal(0, 1e-4, n)) + rng.normal(0, 0.02, n) for k, n in enumerate(lengths)]
    tau, adev, n = _allantools_pooled(segs, rate_hz)
    c = pooled_allan(segs, rate_hz)
    np.testing.assert_allclose(c.tau_s, tau, rtol=1e-12)
    np.testing.assert_allclose(c.adev, adev, rtol=1e-9)
    np.testing.assert_array_equal(c.n_terms, n)


def _white_floor_and_random_walk(white, floor, rrw, n, rate_hz, seed):
    """White noise N, a flat Allan floor (a Gauss-Markov sum, flat from 1 s to 1e5 s) and an independent
    rate random walk K: the Allan variance is N^2 / tau + floor^2 + K^2 tau / 3, the model the fit assumes."""
    from sim.sensor_noise import SensorNoise

    rng = np.random.default_rng(seed)
    x = SensorNoise([white], [floor], [0.0], 0.0, rng).sample(0.0, n, 1.0 / rate_hz)[:, 0]
    return x + np.cumsum(rng.normal(0.0, rrw / np.sqrt(rate_hz), n))


def test_rate_random_walk_is_fitted_with_the_floor_taken_out():
    """Issue 27 item 11: 6 h at 10 Hz of N = 0.01 deg/s/sqrt(Hz), floor 2e-3 deg/s, K = 1e-4 deg/s/sqrt(s)
    (drift onset 3 floor^2 / K^2 = 1200 s, the curve ends at 1638 s): over 8 seeds the fitted K is
    within 3 of its own sigmas of the truth (or unresolved: None), its mean within 15 % of K, N and the
    floor within 3 %; the old reading at the longest tau, sigma sqrt(3 / tau), is about 1.3x too high."""
    from companion.northfinding.allan_model import fit_allan_model

    white, floor, rrw, rate = 0.01, 2e-3, 1e-4, 10.0
    fitted, old, whites, floors = [], [], [], []
    for seed in range(8):
        c = pooled_allan([_white_floor_and_random_walk(white, floor, rrw, 6 * 3600 * 10, rate, seed)], rate)
        f = allan_figures(c)
        fit = fit_allan_model(c.tau_s, c.adev, c.n_terms)
        assert fit is not None and fit.tau_lo_s == 1.0 and fit.tau_hi_s == pytest.approx(1638.4)
        whites.append(fit.white)
        floors.append(fit.floor)
        old.append(float(c.adev[-1] * np.sqrt(3.0 / c.tau_s[-1])))
        if f.rate_random_walk is None:
            fitted.append(0.0)
            continue
        assert f.rate_random_walk == fit.rate_random_walk and f.rate_random_walk_sigma == fit.rate_random_walk_sigma
        assert abs(f.rate_random_walk - rrw) < 3.0 * f.rate_random_walk_sigma, f"seed {seed}"
        fitted.append(f.rate_random_walk)
    assert np.mean(fitted) == pytest.approx(rrw, rel=0.15)
    assert np.mean(old) / rrw > 1.25
    assert np.mean(whites) == pytest.approx(white, rel=0.03) and np.mean(floors) == pytest.approx(floor, rel=0.03)


def test_the_allan_model_fit_recovers_exact_model_curves():
    """On a noise-free model curve the fit returns the model's N, floor and K (to 1e-6) and a finite sigma."""
    from companion.northfinding.allan_model import allan_variance_model, fit_allan_model

    tau = 2.0 ** np.arange(0, 14) / 10.0
    terms = 216000 + 1 - 2 * tau * 10.0
    fit = fit_allan_model(tau, np.sqrt(allan_variance_model(tau, 0.01, 2e-3, 1e-4)), terms)
    assert fit is not None
    assert (fit.white, fit.floor, fit.rate_random_walk) == pytest.approx((0.01, 2e-3, 1e-4), rel=1e-6)
    assert 0.0 < fit.rate_random_walk_sigma < 1e-4 and fit.bias_instability_ieee == pytest.approx(2e-3 / 0.664, rel=2e-3)
    assert fit_allan_model(tau[:3], np.ones(3), terms[:3]) is None  # no tau >= 1 s: nothing to fit


@pytest.mark.parametrize("value", [0.0, 3.0])
def test_a_constant_signal_has_no_rate_random_walk_and_no_warning(value):
    """A stuck sensor's curve is zero: the fit has nothing to fit, says None, and numpy warns of nothing."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = allan_figures(pooled_allan([np.full(5000, value)], 10.0))
    assert f.rate_random_walk is None and f.rate_random_walk_sigma is None and f.white_noise == 0.0
