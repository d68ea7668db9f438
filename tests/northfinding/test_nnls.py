import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls as scipy_nnls

from companion.northfinding.nnls import nnls


@settings(max_examples=60, deadline=None)
@given(m=st.integers(1, 40), n=st.integers(1, 12), seed=st.integers(0, 2**31))
def test_matches_scipy(m, n, seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(m, n))
    b = rng.normal(size=m)
    x, r = nnls(a, b)
    y, s = scipy_nnls(a, b)
    assert np.all(x >= 0)
    assert r <= s + 1e-9 * (1 + s)
    if m >= n:
        np.testing.assert_allclose(x, y, atol=1e-7)


def test_exact_non_negative_solution_is_recovered():
    rng = np.random.default_rng(1)
    a = rng.uniform(size=(20, 5))
    x0 = np.array([0.0, 1.0, 0.5, 0.0, 2.0])
    x, r = nnls(a, a @ x0)
    np.testing.assert_allclose(x, x0, atol=1e-10) and r < 1e-10
