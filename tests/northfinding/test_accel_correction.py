import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.storage.calibration_file import load_accel_calibration
from companion.northfinding.accel_correction import (
    IDENTITY_ACCEL_MODEL,
    STANDARD_GRAVITY_MPS2,
    AccelTemperatureModel,
    correct_acceleration_g,
)


def test_table1_is_the_shipped_default():
    m = load_accel_calibration()
    assert m.offset_intercept_g == (0.074, 0.018, 0.068)
    assert m.scale_intercept == (1.01, 1.02, 1.00)
    assert m.offset_slope_g_per_c[1] == pytest.approx(4.56e-5)


@given(
    st.floats(-20, 60),
    st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),
)
def test_eq3_inverts_the_offset_and_scale_model(temp_c, true_g):
    m = load_accel_calibration()
    raw_g = m.offset_g(temp_c) + m.scale(temp_c) * np.asarray(true_g)
    out = correct_acceleration_g(raw_g[None, :] * STANDARD_GRAVITY_MPS2, np.array([temp_c]), m)
    np.testing.assert_allclose(out[0], true_g, atol=1e-12)


def test_temperature_terms_are_linear():
    m = AccelTemperatureModel((1e-3, 0, 0), (0.1, 0, 0), (1e-4, 0, 0), (1.0, 1.0, 1.0))
    np.testing.assert_allclose(m.offset_g(np.array([0.0, 10.0]))[:, 0], [0.1, 0.11])
    np.testing.assert_allclose(m.scale(np.array([0.0, 10.0]))[:, 0], [1.0, 1.001])


def test_identity_model_only_converts_units():
    out = correct_acceleration_g([[0, 0, STANDARD_GRAVITY_MPS2]], [25.0], IDENTITY_ACCEL_MODEL)
    np.testing.assert_allclose(out, [[0, 0, 1.0]])


def test_bad_model_values_are_named():
    with pytest.raises(ValueError, match="scale_intercept"):
        AccelTemperatureModel((0,) * 3, (0,) * 3, (0,) * 3, (1.0, np.nan, 1.0))
