"""The simulated signals honour their noise profile: Allan deviation of long static records (allantools).

Rare outlier spikes are switched off here (they are tested on their own): the Allan figures describe
the noise processes, and a 2 deg/s spike every few thousand samples dominates a short-tau Allan point.
"""

from dataclasses import replace

import allantools
import numpy as np
import pytest

from sim.bias_instability import flat_floor_sum, gauss_markov_avar
from sim.noise_profile import load_noise_profile
from sim.scenario import SimScenario
from sim.world import SimWorld

RATE_HZ = 5.0
HOURS = 8.0


def theory_adev(tau, white, floor, rrw):
    s = flat_floor_sum(floor, rrw)
    avar = white**2 / tau + rrw**2 * tau / 3.0
    for tc, sg in zip(s.tau_c_s, s.sigma):
        avar = avar + gauss_markov_avar(tau, sg, tc)
    return np.sqrt(avar)


@pytest.fixture(scope="module", params=["paper-mpu9250", "datasheet-mpu9250", "tactical-mems"])
def static_record(request):
    name = request.param
    full = load_noise_profile(name)
    profile = replace(full, gyro=replace(full.gyro, outlier_probability=0.0))
    world = SimWorld(SimScenario(latitude_deg=35.26, true_heading_deg=90.0, profile=name, seed=5, sample_rate_hz=RATE_HZ), profile)
    block = world.acquire(int(HOURS * 3600 * RATE_HZ), RATE_HZ)
    return profile, block


def _adev(x, taus):
    t, ad, _, _ = allantools.oadev(x, rate=RATE_HZ, data_type="freq", taus=taus)
    return t, ad


@pytest.mark.parametrize("axis", [0, 1])
def test_gyro_allan_curve_matches_the_profile(static_record, axis):
    profile, block = static_record
    g = profile.gyro
    x = block.gyro_dps[:, axis]
    taus = np.array([1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0])
    t, ad = _adev(x, taus)
    want = theory_adev(t, g.white_noise_dps_rthz[axis], g.bias_instability_dps[axis], g.rate_random_walk_dps_rts[axis])
    n = x.size / RATE_HZ
    for tau, got, exp in zip(t, ad, want):
        edf = max(n / tau - 1.0, 1.0)
        tol = 0.03 + 3.0 / np.sqrt(edf)
        assert got == pytest.approx(exp, rel=tol), f"{profile.name} axis {axis} tau {tau}: {got:.3e} vs {exp:.3e}"
    assert ad[0] == pytest.approx(np.hypot(g.white_noise_dps_rthz[axis], g.bias_instability_dps[axis]), rel=0.1)


def test_gyro_bias_instability_floor_is_the_profiles(static_record):
    profile, block = static_record
    g = profile.gyro
    white, floor = g.white_noise_dps_rthz[0], g.bias_instability_dps[0]
    corner = (white / floor) ** 2
    t, ad = _adev(block.gyro_dps[:, 0], np.logspace(0, 3.4, 18))
    beyond = t >= 4.0 * corner
    if not beyond.any():
        pytest.skip("white noise hides the floor within this record")
    measured_floor = np.sqrt(np.maximum(ad[beyond] ** 2 - white**2 / t[beyond], 0.0)).min()
    assert measured_floor == pytest.approx(floor, rel=0.3)


def test_accel_white_noise_matches_the_profile(static_record):
    profile, block = static_record
    t, ad = _adev(block.accel_mps2[:, 0], np.array([1.0]))
    a = profile.accel
    assert ad[0] == pytest.approx(np.hypot(a.white_noise_mps2_rthz[0], a.bias_instability_mps2[0]), rel=0.1)
