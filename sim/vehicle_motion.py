"""Vehicle disturbances: a UUV at the surface or on deck bobs, and is sometimes touched.

Small rotations delta (rad, about the NED axes) of the turntable base, their rates (deg/s) and a heave
acceleration (m/s^2, down positive). Bobbing is a sum of sinusoids; impulses are damped oscillations
starting at Poisson times (rate per hour) and at scripted times.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class VehicleMotionSpec:
    bobbing_amplitude_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bobbing_period_s: float = 6.0
    heave_amplitude_m: float = 0.0
    impulse_rate_per_h: float = 0.0
    impulse_amplitude_deg: float = 0.5
    impulse_decay_s: float = 3.0
    impulse_period_s: float = 1.5
    scripted_impulses_s: tuple[float, ...] = ()

    @property
    def enabled(self) -> bool:
        return any(a != 0 for a in self.bobbing_amplitude_deg) or self.heave_amplitude_m != 0 or self.impulse_rate_per_h > 0 or bool(self.scripted_impulses_s)


class VehicleMotion:
    """Draws impulse times lazily, in time order, from its own random stream."""

    def __init__(self, spec: VehicleMotionSpec, rng: np.random.Generator):
        self.spec = spec
        self._rng = rng
        self._phases = rng.uniform(0.0, 2.0 * np.pi, 4)
        self._impulses: list[tuple[float, np.ndarray]] = []
        self._drawn_until_s = 0.0
        for t in spec.scripted_impulses_s:
            self._impulses.append((float(t), self._direction()))

    def impulse_times_s(self) -> list[float]:
        return sorted(t for t, _ in self._impulses)

    def is_disturbed(self, t_s: float) -> bool:
        """True while bobbing is on or an impulse is ringing (within 5 decay times)."""
        s = self.spec
        if any(a != 0 for a in s.bobbing_amplitude_deg) or s.heave_amplitude_m != 0:
            return True
        self._draw_until(t_s)
        return any(t0 <= t_s <= t0 + 5.0 * s.impulse_decay_s for t0, _ in self._impulses)

    def motion(self, t_s: np.ndarray):
        """(delta_rad (n, 3), rate_dps (n, 3), heave_mps2 (n,)) at times t_s."""
        s = self.spec
        t = np.asarray(t_s, dtype=float)
        n = t.shape[0]
        delta = np.zeros((n, 3))
        rate = np.zeros((n, 3))
        w = 2.0 * np.pi / s.bobbing_period_s
        for k in range(3):
            amp = np.radians(s.bobbing_amplitude_deg[k])
            if amp:
                delta[:, k] += amp * np.sin(w * t + self._phases[k])
                rate[:, k] += np.degrees(amp * w * np.cos(w * t + self._phases[k]))
        heave = -s.heave_amplitude_m * w * w * np.sin(w * t + self._phases[3]) if s.heave_amplitude_m else np.zeros(n)
        if n:
            self._draw_until(float(t[-1]))
        amp = np.radians(s.impulse_amplitude_deg)
        wi = 2.0 * np.pi / s.impulse_period_s
        for t0, direction in self._impulses:
            active = (t >= t0) & (t <= t0 + 10.0 * s.impulse_decay_s)
            if not active.any():
                continue
            u = t[active] - t0
            env = np.exp(-u / s.impulse_decay_s)
            angle = amp * env * np.sin(wi * u)
            d_angle = amp * env * (wi * np.cos(wi * u) - np.sin(wi * u) / s.impulse_decay_s)
            delta[active] += angle[:, None] * direction
            rate[active] += np.degrees(d_angle)[:, None] * direction
        return delta, rate, heave

    def _direction(self) -> np.ndarray:
        v = self._rng.standard_normal(3)
        return v / np.linalg.norm(v)

    def _draw_until(self, t_s: float) -> None:
        rate = self.spec.impulse_rate_per_h / 3600.0
        if rate <= 0:
            return
        while self._drawn_until_s < t_s:
            self._drawn_until_s += self._rng.exponential(1.0 / rate)
            self._impulses.append((self._drawn_until_s, self._direction()))
