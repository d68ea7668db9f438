"""Shared pieces of the hardware tests: default rig settings, a physics source with fixed values."""

import numpy as np

from companion.hardware.settings import rig_settings_from_fields
from companion.domain.yaml_fields import Fields


def rig_settings(**pi):
    data = {"gyro_g_sensitivity_dps_per_g": 0.1, **pi}
    return rig_settings_from_fields(Fields(data, "test.yaml", "pi"))


class FixedSource:
    """PhysicsSource stand-in: S-frame gyro (deg/s), S-frame gravity-direction accel (m/s^2), temperature."""

    def __init__(self, gyro_dps=(0.0, 0.0, 0.0), accel_mps2=(0.0, 0.0, 9.80665), temp_c=25.0):
        self.gyro_dps = np.asarray(gyro_dps, dtype=float)
        self.accel_mps2 = np.asarray(accel_mps2, dtype=float)
        self.temp_c = float(temp_c)

    def now(self):
        return self.gyro_dps, self.accel_mps2, self.temp_c
