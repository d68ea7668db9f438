import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.northfinding.ellipsoid_fit import ellipsoid_fit


def sphere_points(n_side=13):
    a = np.linspace(0, 2 * np.pi, n_side, endpoint=False)
    roll, pitch = np.meshgrid(a, a)
    roll, pitch = roll.ravel(), pitch.ravel()
    return np.column_stack([-np.sin(pitch), np.sin(roll) * np.cos(pitch), np.cos(roll) * np.cos(pitch)])


@settings(max_examples=40, deadline=None)
@given(
    centre=st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3),
    radii=st.lists(st.floats(0.9, 1.1), min_size=3, max_size=3),
    seed=st.integers(0, 2**31),
)
def test_recovers_centre_and_radii_from_noisy_sweep_points(centre, radii, seed):
    rng = np.random.default_rng(seed)
    pts = sphere_points() * radii + centre + rng.normal(0, 1e-4, (169, 3))
    fit = ellipsoid_fit(pts)
    np.testing.assert_allclose(fit.centre_g, centre, atol=1e-4)
    np.testing.assert_allclose(fit.radii_g, radii, atol=1e-4)
    assert fit.rms_residual < 1e-3 and fit.n_points == 169


def test_points_that_do_not_turn_every_axis_through_gravity_are_refused():
    pts = sphere_points()
    pts[:, 2] = 1.0
    with pytest.raises(ValueError, match="span"):
        ellipsoid_fit(pts)


@pytest.mark.parametrize("bad", [np.zeros((5, 3)), np.zeros((10, 2)), np.full((10, 3), np.nan)])
def test_bad_shapes_and_values_are_refused(bad):
    with pytest.raises(ValueError):
        ellipsoid_fit(bad)
