"""The simulator's Gauss-Markov recursion without scipy.signal: the same numbers as lfilter, to the bit."""

import numpy as np
import pytest
from scipy.signal import lfilter

from sim.sensor_noise import _first_order_recursion


@pytest.mark.parametrize("n, tau_s", [(1, 1.0), (65, 3.7), (6000, 1000.0), (6000, 0.5)])
def test_first_order_recursion_is_lfilter_to_the_bit(n, tau_s):
    rng = np.random.default_rng(n)
    drive, phi, x0 = rng.standard_normal(n), float(np.exp(-0.01 / tau_s)), float(rng.standard_normal())
    expected, _ = lfilter([1.0], [1.0, -phi], drive, zi=[x0])
    assert np.array_equal(_first_order_recursion(drive, phi, x0), expected)
