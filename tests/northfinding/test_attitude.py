import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.northfinding.attitude import (
    euler_from_tilt_quaternion,
    tilt_from_acceleration,
    tilt_quaternion,
)


def gravity_in_sensor(roll_deg, pitch_deg):
    """+1 g on z when level; right-handed roll about x then pitch about y (z down)."""
    r, p = np.radians(roll_deg), np.radians(pitch_deg)
    return np.array([-np.sin(p), np.sin(r) * np.cos(p), np.cos(r) * np.cos(p)])


def rotate(q, v):
    q0, qv = q[0], q[1:]
    return v + 2 * np.cross(qv, np.cross(qv, v) + q0 * v)


def test_level_sensor_has_zero_tilt():
    phi, theta = tilt_from_acceleration([[0.0, 0.0, 1.0]])
    assert phi[0] == pytest.approx(0.0) and theta[0] == pytest.approx(0.0)


@pytest.mark.parametrize("roll", [-20.0, -0.7, 0.0, 3.0, 30.0])
def test_known_roll_gives_phi(roll):
    phi, theta = tilt_from_acceleration([gravity_in_sensor(roll, 0.0)])
    assert phi[0] == pytest.approx(roll, abs=1e-9)
    assert theta[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("pitch", [-25.0, -1.0, 0.5, 10.0])
def test_known_pitch_gives_theta_c_of_opposite_sign(pitch):
    """Eq. 8 as printed: theta_c = asin(alpha_x) (Eq. A4), the negative of the right-handed pitch."""
    phi, theta = tilt_from_acceleration([gravity_in_sensor(0.0, pitch)])
    assert theta[0] == pytest.approx(-pitch, abs=1e-9)
    assert theta[0] == pytest.approx(np.degrees(np.arcsin(gravity_in_sensor(0.0, pitch)[0])), abs=1e-9)


unit_tilts = st.tuples(st.floats(-60, 60), st.floats(-60, 60))


@given(unit_tilts, st.floats(0.1, 20))
def test_quaternion_is_unit_and_rotates_alpha_onto_reference(tilt, scale):
    a = gravity_in_sensor(*tilt) * scale
    q = tilt_quaternion([a])[0]
    assert np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(rotate(q, a / np.linalg.norm(a)), [0, 0, 1], atol=1e-9)


@given(unit_tilts)
def test_small_tilts_agree_with_eq_a3_a4(tilt):
    roll, pitch = tilt[0] / 20, tilt[1] / 20
    a = gravity_in_sensor(roll, pitch)
    phi, theta = tilt_from_acceleration([a])
    assert phi[0] == pytest.approx(np.degrees(np.arcsin(a[1])), abs=0.01)
    assert theta[0] == pytest.approx(np.degrees(np.arcsin(a[0])), abs=0.01)


def test_euler_of_identity_quaternion_is_zero():
    phi, theta = euler_from_tilt_quaternion([[1.0, 0, 0, 0]])
    assert phi[0] == 0.0 and theta[0] == 0.0


def test_zero_vector_is_refused():
    with pytest.raises(ValueError, match="zero"):
        tilt_quaternion([[0.0, 0.0, 0.0]])
