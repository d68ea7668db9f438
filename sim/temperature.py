"""Temperature of the sensor block: ambient, warm-up drift, ambient steps and stepper-coil heating (degC)."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TemperatureProfile:
    """T(t) = ambient + warm-up rise (1 - exp(-t/tau)) + drift t + sum of steps after their times + coil heat.

    Coil heating is a first-order lag toward coil_heating_c while any stepper coil is energised.
    """

    ambient_c: float = 25.0
    warmup_rise_c: float = 0.0
    warmup_tau_s: float = 900.0
    drift_c_per_h: float = 0.0
    steps: tuple[tuple[float, float], ...] = ()
    coil_heating_c: float = 0.0
    coil_heating_tau_s: float = 300.0

    def base_c(self, t_s) -> np.ndarray:
        t = np.asarray(t_s, dtype=float)
        out = self.ambient_c + self.warmup_rise_c * (1.0 - np.exp(-t / self.warmup_tau_s)) + self.drift_c_per_h * t / 3600.0
        for t_step, delta in self.steps:
            out = out + np.where(t >= t_step, delta, 0.0)
        return out


class SensorTemperature:
    """Evaluates a TemperatureProfile with the coil-heating state driven by energise/release events."""

    def __init__(self, profile: TemperatureProfile, start_s: float = 0.0):
        self.profile = profile
        self._t0 = start_s
        self._heat0 = 0.0
        self._on = False

    def set_coils(self, t_s: float, energised: bool) -> None:
        self._heat0 = self._heat_at(t_s)
        self._t0 = t_s
        self._on = energised

    def _heat_at(self, t_s):
        target = self.profile.coil_heating_c if self._on else 0.0
        dt = np.maximum(np.asarray(t_s, dtype=float) - self._t0, 0.0)
        return target + (self._heat0 - target) * np.exp(-dt / self.profile.coil_heating_tau_s)

    def temp_c(self, t_s) -> np.ndarray:
        return self.profile.base_c(t_s) + self._heat_at(t_s)
