"""Stochastic error processes of a multi-axis inertial sensor, simulated exactly at any sample times.

Per axis: white noise of density N (per-sample s.d. N / sqrt(dt)), bias instability as a sum of
Gauss-Markov processes (bias_instability.flat_floor_sum) and a random walk of rate K. The state is kept
between calls, and time gaps between blocks (turntable moves, leveling) are bridged with the exact
transition of each process, so the Allan curve is honoured whatever the schedule.
"""

from itertools import accumulate

import numpy as np

from sim.bias_instability import flat_floor_sum

_SMALL_BLOCK = 64


class SensorNoise:
    """Error processes of len(white) axes, starting at time start_s with zero drift."""

    def __init__(self, white, floor, random_walk, start_s: float, rng: np.random.Generator):
        self._white = np.asarray(white, dtype=float)
        self._rw_rate = np.asarray(random_walk, dtype=float)
        self._axes = [flat_floor_sum(f, k) for f, k in zip(floor, random_walk)]
        self._gm = [rng.standard_normal(len(s.sigma)) * np.asarray(s.sigma) for s in self._axes]
        self._rw = np.zeros(self._white.shape[0])
        self._t_s = float(start_s)
        self._rng = rng
        self._power_cache: dict = {}

    @property
    def n_axes(self) -> int:
        return int(self._white.shape[0])

    def sample(self, t0_s: float, n: int, dt_s: float) -> np.ndarray:
        """Error values (n, axes) at t0_s + k * dt_s, k = 0..n-1; t0_s must not precede the last sample."""
        gap = t0_s - self._t_s
        if gap < -1e-9:
            raise ValueError(f"sensor noise asked for t = {t0_s} before its last sample at {self._t_s}")
        gap = max(gap, 0.0)
        rng = self._rng
        out = rng.standard_normal((n, self.n_axes)) * (self._white / np.sqrt(dt_s))
        steps = rng.standard_normal((n, self.n_axes)) * np.sqrt(dt_s)
        steps[0] = rng.standard_normal(self.n_axes) * np.sqrt(gap)
        rw = self._rw + np.cumsum(steps, axis=0) * self._rw_rate
        self._rw = rw[-1].copy()
        out += rw
        for axis, spec in enumerate(self._axes):
            tau = np.asarray(spec.tau_c_s, dtype=float)
            sigma = np.asarray(spec.sigma, dtype=float)
            if tau.size == 0:
                continue
            phi = np.exp(-dt_s / tau)
            phi_gap = np.exp(-gap / tau)
            drive = rng.standard_normal((tau.size, n)) * (sigma * np.sqrt(1.0 - phi * phi))[:, None]
            drive[:, 0] = rng.standard_normal(tau.size) * sigma * np.sqrt(1.0 - phi_gap * phi_gap)
            x0 = phi_gap * self._gm[axis]
            if n <= _SMALL_BLOCK:
                powers, decay = self._powers(axis, n, dt_s, phi)
                x = np.einsum("kij,kj->ki", powers, drive) + x0[:, None] * decay
            else:
                x = np.empty_like(drive)
                for k in range(tau.size):
                    x[k] = _first_order_recursion(drive[k], float(phi[k]), float(x0[k]))
            self._gm[axis] = x[:, -1].copy()
            out[:, axis] += x.sum(axis=0)
        self._t_s = t0_s + (n - 1) * dt_s
        return out

    def _powers(self, axis: int, n: int, dt_s: float, phi: np.ndarray):
        """x[i] = sum_j phi^(i-j) d[j] + phi^i x0 for a short block: the lower-triangular power matrix per
        component and phi^i, cached per (axis, n, dt) since blocks of one size repeat."""
        key = (axis, n, dt_s)
        hit = self._power_cache.get(key)
        if hit is None:
            i = np.arange(n)
            lag = i[:, None] - i[None, :]
            powers = np.where((lag >= 0)[None, :, :], phi[:, None, None] ** np.maximum(lag, 0)[None, :, :], 0.0)
            hit = (powers, phi[:, None] ** i[None, :])
            if len(self._power_cache) < 32:
                self._power_cache[key] = hit
        return hit


def _first_order_recursion(drive: np.ndarray, phi: float, x0: float) -> np.ndarray:
    """x[0] = d[0] + x0, x[i] = d[i] + phi * x[i-1]: scipy.signal.lfilter([1], [1, -phi], d, zi=[x0]) to the
    bit, without importing scipy.signal (77 MB of resident memory, most of the service's on the emulated
    rig; docs/benchmarks.md)."""
    d = drive.tolist()
    d[0] = d[0] + x0
    return np.fromiter(accumulate(d, lambda prev, x: x + phi * prev), float, len(d))
