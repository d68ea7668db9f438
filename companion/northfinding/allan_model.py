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


LN2_2_OVER_PI = 2.0 * np.log(2.0) / np.pi
"""The flat Allan variance of flicker bias instability B: AVAR = B^2 (2 ln 2 / pi) (IEEE Std 952), adev 0.664 B."""


@dataclass(frozen=True)
class AllanModelFit:
    """The standard model fitted to an Allan curve: AVAR(tau) = N^2 / tau + floor^2 + K^2 tau / 3, where
    floor = B sqrt(2 ln 2 / pi) is the flat Allan deviation of bias instability B. Units: `unit` the
    sensor's rate unit; N in unit*sqrt(s), floor and B in unit, K in unit/sqrt(s); *_sigma their 1-sigma
    from the fit (K's by the delta method; inf when the fit puts K at 0); tau_lo_s..tau_hi_s the taus fitted."""

    white: float
    floor: float
    rate_random_walk: float
    rate_random_walk_sigma: float
    tau_lo_s: float
    tau_hi_s: float

    @property
    def bias_instability_ieee(self) -> float:
        return float(self.floor / np.sqrt(LN2_2_OVER_PI))


def allan_variance_model(tau_s, white: float, floor: float, rate_random_walk: float) -> np.ndarray:
    """N^2 / tau + floor^2 + K^2 tau / 3 at averaging times tau_s.

    >>> [round(float(v), 6) for v in allan_variance_model([1.0, 3.0], 0.1, 0.01, 0.01)]
    [0.010133, 0.003533]
    """
    tau = np.asarray(tau_s, dtype=float)
    return white**2 / tau + floor**2 + rate_random_walk**2 * tau / 3.0


def fit_allan_model(tau_s, adev, n_terms, tau_lo_s: float = TAU_LO_S, iterations: int = 4) -> AllanModelFit | None:
    """N, floor and K by weighted non-negative least squares of the Allan variance on the three terms,
    over the taus >= tau_lo_s; None with fewer than 3 such taus or a zero or non-finite variance among them.

    Each tau's Allan variance has a relative s.d. of about sqrt(2 / clusters), clusters = n_terms / m
    the number of independent tau-long clusters (m = tau / tau_s[0], the curve's first tau being one
    sample), so the long taus, read from a few clusters, weigh little; the weights use the model's own
    variance, refitted `iterations` times from the measured one; the covariance is scaled up by the
    reduced chi-square when the residuals exceed those weights (the taus' errors are correlated). The
    curve's first tau must be one sample (as `AllanSums.curve` gives it). Reading K at the longest tau alone
    (K = adev sqrt(3 / tau)) counts the floor and the white noise there as random walk: too high by
    sqrt(1 + floor^2 / (K^2 tau / 3)) near the drift onset (issue 27 item 11); the fit takes them out.
    """
    tau = np.asarray(tau_s, dtype=float)
    avar = np.asarray(adev, dtype=float) ** 2
    m = tau / tau[0]
    clusters = np.maximum(np.asarray(n_terms, dtype=float) / m, 1.0)
    keep = tau >= tau_lo_s - 1e-9
    if int(np.count_nonzero(keep)) < 3 or not np.all(np.isfinite(avar[keep])) or float(np.min(avar[keep])) <= 0.0:
        return None  # too short, or a curve with a zero (a constant signal): no noise to fit
    tau, avar, clusters = tau[keep], avar[keep], clusters[keep]
    design = np.column_stack([1.0 / tau, np.ones_like(tau), tau / 3.0])
    model = avar
    coef = np.zeros(3)
    for _ in range(max(1, iterations)):
        sd = np.maximum(model, np.max(avar) * 1e-12) * np.sqrt(2.0 / clusters)
        weighted = design / sd[:, None]
        scale = np.linalg.norm(weighted, axis=0)  # columns of like size: 1/tau and tau span decades
        coef = nnls(weighted / scale, avar / sd)[0] / scale
        model = design @ coef
    sd = np.maximum(model, np.max(avar) * 1e-12) * np.sqrt(2.0 / clusters)
    weighted = design / sd[:, None]
    free = coef > 0
    cov = np.full((3, 3), np.inf)
    dof = tau.size - int(np.count_nonzero(free))
    # the octave taus share their samples, so their errors are correlated and the weighted fit's own
    # covariance is too small: it is scaled by the reduced chi-square of the residuals when that exceeds 1
    chi2 = float(np.sum(((avar - model) / sd) ** 2)) / dof if dof > 0 else 1.0
    if np.any(free):
        sub = np.linalg.pinv(weighted[:, free].T @ weighted[:, free]) * max(1.0, chi2)
        idx = np.flatnonzero(free)
        cov[np.ix_(idx, idx)] = sub
    k = float(np.sqrt(coef[2]))
    k_sigma = float(np.sqrt(cov[2, 2]) / (2.0 * k)) if k > 0 and np.isfinite(cov[2, 2]) else float("inf")
    return AllanModelFit(white=float(np.sqrt(coef[0])), floor=float(np.sqrt(coef[1])), rate_random_walk=k,
                         rate_random_walk_sigma=k_sigma, tau_lo_s=float(tau[0]), tau_hi_s=float(tau[-1]))
