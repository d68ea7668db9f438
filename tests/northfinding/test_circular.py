import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.northfinding.circular import (
    circular_mean_deg,
    circular_std_deg,
    wrap_180,
    wrap_360,
)

angles = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)


@given(angles)
def test_wrap_360_range_and_equivalence(a):
    w = wrap_360(a)
    assert 0.0 <= w < 360.0
    assert np.cos(np.radians(w - a)) == pytest.approx(1.0, abs=1e-9)


@given(angles)
def test_wrap_180_range(a):
    assert -180.0 <= wrap_180(a) < 180.0


def test_circular_mean_across_north():
    assert circular_mean_deg([359.0, 1.0]) == pytest.approx(0.0, abs=1e-9) or circular_mean_deg([359.0, 1.0]) == pytest.approx(360.0)
    assert circular_mean_deg([350.0, 20.0]) == pytest.approx(5.0)


@given(st.floats(min_value=0, max_value=360, exclude_max=True), st.floats(min_value=0.1, max_value=60))
def test_circular_mean_of_symmetric_pair_is_centre(centre, half):
    m = circular_mean_deg([centre - half, centre + half])
    assert abs(wrap_180(m - centre)) < 1e-7


def test_circular_mean_ignores_nan_and_refuses_empty():
    assert circular_mean_deg([10.0, np.nan, 20.0]) == pytest.approx(15.0)
    with pytest.raises(ValueError):
        circular_mean_deg([np.nan])
    with pytest.raises(ValueError):
        circular_mean_deg([0.0, 180.0])


def test_circular_std_small_spread_matches_linear_std():
    rng = np.random.default_rng(0)
    a = 359.0 + rng.normal(0, 1.0, 10000)
    assert circular_std_deg(a) == pytest.approx(np.std(a), rel=0.01)
