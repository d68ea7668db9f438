"""Physical constants every layer shares."""

STANDARD_GRAVITY_MPS2 = 9.80665
"""Standard gravity (m/s^2): the accelerometer's g."""
