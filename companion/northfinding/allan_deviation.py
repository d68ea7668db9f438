"""Overlapping Allan deviation, accumulated per tau segment by segment, and the noise figures read from it (Appendix A.2).

A recording is a set of still segments (dwells); the Allan variance of each segment is computed at
octave-spaced tau (plus tau = 1 s) up to an eighth of the segment, and the segments are pooled,
weighted by their number of terms, so gaps and yaw changes between dwells never enter a difference.
The pooled curve needs only, per averaging factor m (tau = m / rate), the sum of squared second
differences of the integrated segment and their count, so dwells are added one at a time
(`segment_allan_sums`, `AllanSums`) and no segment is kept; the result is allantools' `oadev`
(frequency data) pooled the same way, to rounding (tests/northfinding/test_allan_deviation.py).
For a segment x_1..x_N the phase is p_0 = 0, p_k = sum_{i<=k} x_i and, for each m,
    S_m = sum_k (p_{k+2m} - 2 p_{k+m} + p_k)^2 over n_m = N + 1 - 2m terms,
    sigma^2(m) = sum_segments S_m / (2 m^2) / sum_segments n_m   (sample units: the rate cancels).
Figures read off the curve:
- angle random walk N: the -1/2 slope line at tau = 1 s, N = sigma(tau) sqrt(tau) at the shortest tau
  >= 1 s where the curve still falls (the paper's "random walk", read at tau = 1 s);
- bias instability: the floor, min sigma(tau), and the tau where it is read (the paper's "drift from");
  IEEE Std 952's B is this floor / 0.664 (also given);
- rate random walk K: the +1/2 slope line, when the curve rises after its floor (None otherwise): the
  weighted least-squares fit of AVAR = N^2 / tau + floor^2 + K^2 tau / 3 over tau >= 1 s
  (`allan_model.fit_allan_model`, weights from the number of clusters at each tau), with its 1-sigma.
  Until issue 27 K was sigma(tau) sqrt(3 / tau) at the longest tau, which counts the floor still there
  as random walk (1.26-1.4x too high on 2.78 h of real ADIS16405 data); None also when the fit resolves
  no random walk.
"""

from dataclasses import dataclass, field

import numpy as np

from companion.northfinding.allan_model import fit_allan_model

IEEE_FLOOR_FACTOR = 0.664
_MIN_AVERAGES = 8


@dataclass(frozen=True)
class AllanCurve:
    tau_s: np.ndarray
    adev: np.ndarray
    n_terms: np.ndarray


@dataclass(frozen=True)
class AllanFigures:
    """Noise figures of one axis; units: `unit` for rates (deg/s or m/s^2), unit*sqrt(s) for N, unit/sqrt(s) for K
    and its 1-sigma; rate_random_walk_tau_s the longest tau of the fit that gave K."""

    white_noise: float
    white_noise_tau_s: float
    bias_instability: float
    bias_instability_ieee: float
    bias_instability_tau_s: float
    rate_random_walk: float | None
    rate_random_walk_tau_s: float | None
    rate_random_walk_sigma: float | None = None


@dataclass(frozen=True)
class AllanSums:
    """Per averaging factor m (samples): summed squared second differences and their count, over the
    segments added so far, and the longest segment's length (it bounds the tau grid)."""

    sum_sq: dict = field(default_factory=dict)
    terms: dict = field(default_factory=dict)
    longest: int = 0

    def plus(self, segment, rate_m: int) -> "AllanSums":
        """These sums with one more segment (1-D samples); rate_m is round(rate_hz), the m of tau = 1 s.
        Segments shorter than 8 samples add nothing."""
        x = np.asarray(segment, dtype=float)
        if x.size < _MIN_AVERAGES:
            return self
        m = allan_factors(x.size, rate_m)
        s, n = segment_allan_sums(x, m)
        sum_sq, terms = dict(self.sum_sq), dict(self.terms)
        for mi, si, ni in zip(m.tolist(), s.tolist(), n.tolist()):
            sum_sq[mi] = sum_sq.get(mi, 0.0) + si
            terms[mi] = terms.get(mi, 0) + ni
        return AllanSums(sum_sq, terms, max(self.longest, int(x.size)))

    def curve(self, rate_hz: float) -> AllanCurve:
        """The pooled overlapping Allan deviation at the octave taus (and tau = 1 s) up to longest / 8."""
        if self.longest < _MIN_AVERAGES:
            raise ValueError("Allan deviation needs at least one still segment of 8 samples or more")
        m = allan_factors(self.longest, max(1, round(rate_hz)))
        m = np.array([mi for mi in m.tolist() if self.terms.get(mi, 0) > 0], dtype=np.int64)
        s = np.array([self.sum_sq[mi] for mi in m.tolist()])
        n = np.array([self.terms[mi] for mi in m.tolist()], dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):
            adev = np.sqrt(s / (2.0 * m.astype(float) ** 2) / n)
        if not np.all(np.isfinite(adev)):
            raise ValueError(f"the Allan deviation is not finite at tau = {float(m[~np.isfinite(adev)][0] / rate_hz):g} s: "
                             "samples not finite, or so large (beyond about 1e150) that their squares overflow")
        return AllanCurve(tau_s=m / rate_hz, adev=adev, n_terms=n)


def allan_factors(n_samples: int, rate_m: int) -> np.ndarray:
    """The averaging factors m used for a segment of n_samples: powers of 2 and rate_m, all <= n / 8."""
    top = n_samples // _MIN_AVERAGES
    if top < 1:
        return np.empty(0, dtype=np.int64)
    m = np.unique(np.concatenate([2 ** np.arange(0, int(np.log2(top)) + 1), [max(1, int(rate_m))]]))
    return m[m <= top].astype(np.int64)


def segment_allan_sums(x: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(S_m, n_m) of one segment for each averaging factor m (module docstring)."""
    with np.errstate(over="ignore", invalid="ignore"):
        phase = np.concatenate([[0.0], np.cumsum(np.asarray(x, dtype=float))])
        s = np.empty(len(m))
        n = np.empty(len(m), dtype=np.int64)
        for i, mi in enumerate(np.asarray(m).tolist()):
            v = phase[2 * mi:] - 2.0 * phase[mi:-mi] + phase[: phase.size - 2 * mi]
            s[i] = float(np.sum(v * v))
            n[i] = v.size
    return s, n


def pooled_allan(segments, rate_hz: float) -> AllanCurve:
    """Overlapping Allan deviation pooled over still segments (each a 1-D array at rate_hz)."""
    sums = AllanSums()
    for seg in segments:
        sums = sums.plus(seg, max(1, round(rate_hz)))
    return sums.curve(rate_hz)


def allan_figures(curve: AllanCurve) -> AllanFigures:
    t, ad = curve.tau_s, curve.adev
    i_min = int(np.argmin(ad))
    at_1 = np.flatnonzero(t >= 1.0 - 1e-9)
    j = int(at_1[0]) if at_1.size and at_1[0] <= i_min else 0
    white = float(ad[j] * np.sqrt(t[j]))
    rrw, rrw_tau, rrw_sigma = None, None, None
    fit = fit_allan_model(t, ad, curve.n_terms) if i_min < t.size - 1 else None
    if fit is not None and fit.rate_random_walk > 0:
        rrw, rrw_tau, rrw_sigma = fit.rate_random_walk, fit.tau_hi_s, fit.rate_random_walk_sigma
    return AllanFigures(
        white_noise=white,
        white_noise_tau_s=float(t[j]),
        bias_instability=float(ad[i_min]),
        bias_instability_ieee=float(ad[i_min] / IEEE_FLOOR_FACTOR),
        bias_instability_tau_s=float(t[i_min]),
        rate_random_walk=rrw,
        rate_random_walk_tau_s=rrw_tau,
        rate_random_walk_sigma=rrw_sigma,
    )
