import numpy as np
import pytest

from companion.northfinding.cramer_rao import white_noise_bound_deg
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.gls_bound import dwell_mean_covariance, heading_bound_deg
from sim.sensor_noise import SensorNoise

A = horizontal_earth_rate_dps(35.26)


def test_white_noise_only_equals_the_analytic_bound():
    yaw = np.tile(np.arange(16) * 22.5, 3)
    start = np.arange(48) * 30.0
    got = heading_bound_deg(yaw, start, start + 25.0, 101.25, A, ((0.01, 0, 0), (0.01, 0, 0)))
    assert got == pytest.approx(white_noise_bound_deg(0.01, A, 48 * 25.0, axes=2), rel=1e-6)


def test_dwell_mean_covariance_matches_simulated_noise():
    """The closed forms against the simulator's own noise processes (white + floor + random walk)."""
    white, floor, rrw = 0.01, 2e-3, 5e-5
    start = np.array([0.0, 30.0, 60.0, 200.0])
    end = start + 20.0
    rate = 10.0
    runs = 1500
    means = np.empty((runs, start.size))
    for r in range(runs):
        noise = SensorNoise([white], [floor], [rrw], 0.0, np.random.default_rng(r))
        for i, (a, b) in enumerate(zip(start, end)):
            x = noise.sample(a + 0.5 / rate, int((b - a) * rate), 1.0 / rate)[:, 0]
            means[r, i] = x.mean()
    d = means - means[:, :1]
    emp = np.cov(d, rowvar=False)
    c = dwell_mean_covariance(start, end, white, floor, rrw)
    m = np.eye(4) - np.eye(4)[:, :1]
    theory = m.T @ c @ m
    np.testing.assert_allclose(np.diag(emp)[1:], np.diag(theory)[1:], rtol=0.12)


def test_drift_makes_the_bound_larger_and_temperature_is_a_nuisance():
    yaw = np.tile(np.arange(17) * 22.5, 4)
    start = np.arange(68) * 27.0
    end = start + 25.0
    white = heading_bound_deg(yaw, start, end, 101.25, A, ((0.01, 0, 0), (0.01, 0, 0)))
    full = heading_bound_deg(yaw, start, end, 101.25, A, ((0.01, 2.2e-3, 7.4e-5), (0.01, 2.2e-3, 7.4e-5)))
    temp = heading_bound_deg(yaw, start, end, 101.25, A, ((0.01, 2.2e-3, 7.4e-5), (0.01, 2.2e-3, 7.4e-5)), 20.0 + start / 3600.0)
    assert white < full <= temp
