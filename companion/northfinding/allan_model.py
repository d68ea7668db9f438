"""The standard inertial noise model behind an Allan curve: white noise N, a flat floor B, a random walk K.

A flat floor (bias instability, flicker-like) is represented by a sum of first-order Gauss-Markov
processes with correlation times at half-decade spacing. A Gauss-Markov process of stationary s.d.
sigma and correlation time T has the Allan variance
  AVAR(tau) = (2 sigma^2 T^2 / tau^2) (tau/T - 3/2 + 2 exp(-tau/T) - exp(-2 tau/T) / 2)
(rate random walk 2 sigma^2 tau / (3 T) for tau << T, white 2 sigma^2 T / tau for tau >> T); processes
add. The variances are chosen by non-negative least squares so that the sum, with the random walk
(AVAR K^2 tau / 3), is flat at B from 1 s up to where the random walk takes over (tau = 3 B^2 / K^2).
The simulator draws its bias instability from this model; our estimator fits B and K to the data.
"""

from dataclasses import dataclass

import numpy as np

from companion.northfinding.nnls import nnls

TAU_LO_S = 1.0


@dataclass(frozen=True)
class GaussMarkovSum:
    """Correlation times (s) and stationary s.d. (sensor units) of the component processes."""

    tau_c_s: tuple[float, ...]
    sigma: tuple[float, ...]


def gauss_markov_avar(tau_s, sigma: float, tau_c_s: float) -> np.ndarray:
    """Allan variance of one Gauss-Markov process at averaging times tau_s."""
    tau = np.asarray(tau_s, dtype=float)
    x = tau / tau_c_s
    bracket = np.where(x < 1e-3, x**3 / 3.0 - x**4 / 4.0, x - 1.5 + 2.0 * np.exp(-x) - 0.5 * np.exp(-2.0 * x))
    return 2.0 * sigma**2 * tau_c_s**2 / tau**2 * bracket


def drift_onset_s(floor: float, rate_random_walk: float) -> float:
    """tau where the random walk's Allan deviation reaches the floor (1e5 s without a random walk)."""
    tau = 3.0 * floor**2 / rate_random_walk**2 if rate_random_walk > 0 else 1e5
    return float(np.clip(tau, 10.0 * TAU_LO_S, 1e6))


def half_decade_taus(tau_hi_s: float) -> np.ndarray:
    """Correlation times whose Allan peaks (at 1.89 T) cover TAU_LO_S .. tau_hi_s at half-decade spacing."""
    n = 2 * int(np.ceil(np.log10(tau_hi_s / TAU_LO_S))) + 1
    return np.logspace(np.log10(TAU_LO_S / 1.89), np.log10(tau_hi_s / 1.89), n)


def floor_weights(floor: float, rate_random_walk: float, tau_c_s) -> np.ndarray:
    """Stationary s.d. of Gauss-Markov processes at the given correlation times giving a flat floor."""
    tau_c = np.asarray(tau_c_s, dtype=float)
    if floor <= 0.0:
        return np.zeros(tau_c.size)
    tau_hi = drift_onset_s(floor, rate_random_walk)
    grid = np.logspace(np.log10(TAU_LO_S), np.log10(tau_hi), 60)
    target = (floor**2 - rate_random_walk**2 * grid / 3.0) / floor**2
    design = np.column_stack([gauss_markov_avar(grid, 1.0, t) for t in tau_c]) / floor**2
    weights, _ = nnls(design, target)
    return np.sqrt(weights)


def flat_floor_sum(floor: float, rate_random_walk: float) -> GaussMarkovSum:
    """Gauss-Markov components giving an Allan floor `floor` from 1 s up to the drift onset."""
    if floor <= 0.0:
        return GaussMarkovSum((), ())
    tau_c = half_decade_taus(drift_onset_s(floor, rate_random_walk))
    sigma = floor_weights(floor, rate_random_walk, tau_c)
    keep = sigma > 0
    return GaussMarkovSum(tuple(tau_c[keep].tolist()), tuple(sigma[keep].tolist()))
