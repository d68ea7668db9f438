"""Our estimator ("kalman"): a Kalman filter on per-position gyro means with a drift model, both axes.

Measurements (dwell j, yaw psi_j from the lap start, measured right-handed roll phi_j and pitch theta_j,
temperature T_j): the robust dwell means of gyro x and y with the vertical Earth-rate leak of the tilt
removed (V = -Omega sin L, known):
    z_x = g_x + V sin theta = cos theta (u cos psi - v sin psi) + b_x + k_x (T - T0) + e_x
    z_y = g_y - V cos theta sin phi = cos phi (-u sin psi - v cos psi)
          + sin theta sin phi (u cos psi - v sin psi) + b_y + k_y (T - T0) + e_y
with u = A cos H, v = A sin H (H the heading of x at yaw 0, A = Omega cos L left free so scale-factor
errors cannot bias H), biases b = constant + drift with the Allan model's shape (a flat floor B as a sum
of Gauss-Markov processes, allan_model.py, plus a rate random walk K), each axis its own B and K,
k_x, k_y temperature coefficients, e white with
variance N^2 / T_dwell, N measured from the recording's own samples (Allan deviation at 1 s within
dwells). The closing position of a paper lap is simply one more
measurement that pins the drift. Laps combine by information (one filter over all of them), never by
averaging headings.

g-sensitivity: a residual tilt of the yaw axis makes the horizontal gravity components seen by the
gyro vary with yaw like the Earth-rate signal itself, so the gyro's g-sensitivity G (deg/s per g) is
not separable from the heading with one tilt. It enters as four nuisance states with a prior s.d. from
the sensor's data sheet (0.1 deg/s/g for an MPU9250); the posterior then carries that uncertainty into
the sigma instead of hiding it as a bias. This is the one figure not estimated from the recording.

The drift model is not taken from any profile: each axis' (B, K) is scored by
the likelihood of the filter's own innovations over a grid (all grid points in one vectorised pass, that
axis alone); the joint filter then runs the best few pairs, and the heading and its sigma after each lap
average over them weighted by likelihood, so the drift parameters' own uncertainty is in the sigma. Outlier
positions are down-weighted with Huber weights on the standardised innovation (c = 3). The heading's
sigma is the filter's posterior covariance of (u, v) propagated through atan2.
"""

from dataclasses import dataclass

import numpy as np

from companion.northfinding.allan_model import floor_weights, half_decade_taus
from companion.northfinding.circular import wrap_360
from companion.northfinding.dwell_summary import DwellSummary
from companion.northfinding.earth_rate import EARTH_RATE_DPS

FLOOR_GRID_DPS = np.logspace(-6.0, -1.7, 10)
RANDOM_WALK_GRID_DPS_RTS = np.array([0.0, 3e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3])
TOP_MODELS_PER_AXIS = 3
HUBER_C = 3.0
_TAU_C_S = half_decade_taus(1e5)
_PRIOR_UV_SD_DPS = 0.1
_PRIOR_BIAS_SD_DPS = 10.0
_PRIOR_TEMPCO_SD_DPS_PER_C = 0.05


@dataclass(frozen=True)
class AxisDrift:
    """Bias drift of one gyro axis in Allan terms: floor B (deg/s) and rate random walk K (deg/s/sqrt(s))."""

    floor_dps: float
    rate_random_walk_dps_rts: float


@dataclass(frozen=True)
class KalmanHeading:
    """Heading (deg) and 1-sigma (deg) after each lap, the most likely drift models, the measurement weights."""

    laps: tuple[int, ...]
    heading_deg: tuple[float, ...]
    sigma_deg: tuple[float, ...]
    drift: tuple[AxisDrift, AxisDrift]
    weights: np.ndarray
    measurements_dps: np.ndarray
    rate_uv_dps: tuple[float, float]
    rate_uv_cov_dps2: np.ndarray
    innovation_chi2: float
    innovation_count: int


def drift_grid() -> list[AxisDrift]:
    return [AxisDrift(float(b), float(k)) for b in FLOOR_GRID_DPS for k in RANDOM_WALK_GRID_DPS_RTS]


@dataclass(frozen=True)
class _Measurements:
    t: np.ndarray
    lap: np.ndarray
    dur: np.ndarray
    basis_x: np.ndarray
    basis_y: np.ndarray
    dtemp: np.ndarray
    grav: np.ndarray
    zx: np.ndarray
    zy: np.ndarray
    rx: np.ndarray
    ry: np.ndarray


def _measurements(summaries, latitude_deg, white_noise_dps_rthz) -> _Measurements:
    s = sorted(summaries, key=lambda d: d.t_mid_s)
    vertical = -EARTH_RATE_DPS * np.sin(np.radians(latitude_deg))
    psi = np.radians([d.yaw_deg for d in s])
    th = np.array([d.pitch_rad for d in s])
    ph = np.array([d.roll_rad for d in s])
    dtemp = np.array([d.temp_c for d in s])
    dur = np.maximum(np.array([d.duration_s for d in s]), 1e-9)
    return _Measurements(
        t=np.array([d.t_mid_s for d in s]),
        lap=np.array([d.lap for d in s]),
        dur=dur,
        basis_x=np.column_stack([np.cos(th) * np.cos(psi), -np.cos(th) * np.sin(psi)]),
        basis_y=np.column_stack([
            -np.cos(ph) * np.sin(psi) + np.sin(th) * np.sin(ph) * np.cos(psi),
            -np.cos(ph) * np.cos(psi) - np.sin(th) * np.sin(ph) * np.sin(psi),
        ]),
        dtemp=dtemp - dtemp[0],
        grav=np.column_stack([-np.sin(th) - (-np.sin(th[0])), np.sin(ph) * np.cos(th) - np.sin(ph[0]) * np.cos(th[0])]),
        zx=np.array([d.gyro_mean_dps[0] for d in s]) + vertical * np.sin(th),
        zy=np.array([d.gyro_mean_dps[1] for d in s]) - vertical * np.cos(th) * np.sin(ph),
        rx=white_noise_dps_rthz[0] ** 2 / dur,
        ry=white_noise_dps_rthz[1] ** 2 / dur,
    )


def _run_filter(m: _Measurements, drift_x: list[AxisDrift], drift_y: list[AxisDrift], use=(True, True), g_sensitivity_sd: float = 0.0,
                bias_epochs_s: tuple[float, ...] = ()):
    """The filter for g model pairs at once. Returns loglik (g,), snapshots after each lap, weights, and
    the sum over all scalar measurements of the squared standardised innovations (g,) with their count:
    with the right model the innovations are white with variance s, so that sum is chi-square with as
    many degrees of freedom as measurements (model_check.py tests it).

    State: u, v, then per axis: constant bias, temperature coefficient, random walk, g-sensitivity to
    the two horizontal gravity components, and one state per Gauss-Markov component of the floor slower
    than the typical dwell; faster components only add to the variance of a dwell mean.
    """
    g = len(drift_x)
    dwell = float(np.median(m.dur))
    slow = _TAU_C_S >= dwell
    tau_s = _TAU_C_S[slow]
    n_gm = int(slow.sum())
    per_axis = 5 + n_gm
    n_state = 2 + 2 * per_axis
    sig = np.zeros((2, g, _TAU_C_S.size))
    rw = np.zeros((2, g))
    for axis, drifts in enumerate((drift_x, drift_y)):
        for i, d in enumerate(drifts):
            sig[axis, i] = floor_weights(d.floor_dps, d.rate_random_walk_dps_rts, _TAU_C_S)
            rw[axis, i] = d.rate_random_walk_dps_rts**2
    fast_tau = _TAU_C_S[~slow]
    # interval-average variance of the fast components for each dwell: (2, g, n)
    ratio = m.dur[None, :] / fast_tau[:, None]
    avg_factor = 2.0 * (ratio - 1.0 + np.exp(-ratio)) / ratio**2
    extra = np.einsum("agk,kn->agn", sig[:, :, ~slow] ** 2, avg_factor)
    r = np.stack([m.rx[None, :] + extra[0], m.ry[None, :] + extra[1]])
    gm_sd = sig[:, :, slow]

    def idx(axis, k):
        return 2 + axis * per_axis + k

    x = np.zeros((g, n_state))
    p = np.zeros((g, n_state, n_state))
    p[:, 0, 0] = p[:, 1, 1] = _PRIOR_UV_SD_DPS**2
    for axis in (0, 1):
        p[:, idx(axis, 0), idx(axis, 0)] = _PRIOR_BIAS_SD_DPS**2
        p[:, idx(axis, 1), idx(axis, 1)] = _PRIOR_TEMPCO_SD_DPS_PER_C**2
        p[:, idx(axis, 3), idx(axis, 3)] = p[:, idx(axis, 4), idx(axis, 4)] = g_sensitivity_sd**2
        for k in range(n_gm):
            p[:, idx(axis, 5 + k), idx(axis, 5 + k)] = gm_sd[axis, :, k] ** 2
    gm_cols = np.array([idx(a, 5 + k) for a in (0, 1) for k in range(n_gm)], dtype=int)
    gm_sd_flat = np.concatenate([gm_sd[0], gm_sd[1]], axis=1) if n_gm else np.zeros((g, 0))
    tau_flat = np.concatenate([tau_s, tau_s])
    rw_cols = [idx(0, 2), idx(1, 2)]
    loglik = np.zeros(g)
    nis = np.zeros(g)
    n_scalar = 0
    n = m.t.size
    weights = np.ones((n, 2))
    snapshots = []
    for j in range(n):
        if j > 0:
            dt = max(m.t[j] - m.t[j - 1], 0.0)
            phi = np.exp(-dt / tau_flat)
            f = np.ones(n_state)
            f[gm_cols] = phi
            x = x * f
            p = p * np.outer(f, f)
            p[:, gm_cols, gm_cols] += gm_sd_flat**2 * (1.0 - phi**2)
            p[:, rw_cols[0], rw_cols[0]] += rw[0] * dt
            p[:, rw_cols[1], rw_cols[1]] += rw[1] * dt
            if any(m.t[j - 1] < e <= m.t[j] for e in bias_epochs_s):
                for axis in (0, 1):
                    p[:, idx(axis, 0), idx(axis, 0)] += _PRIOR_BIAS_SD_DPS**2
        for axis in (0, 1):
            if not use[axis]:
                continue
            h = np.zeros(n_state)
            h[:2] = (m.basis_x if axis == 0 else m.basis_y)[j]
            h[idx(axis, 0)] = 1.0
            h[idx(axis, 1)] = m.dtemp[j]
            h[idx(axis, 2)] = 1.0
            h[idx(axis, 3)] = m.grav[j, 0]
            h[idx(axis, 4)] = m.grav[j, 1]
            h[idx(axis, 5): idx(axis, 5) + n_gm] = 1.0
            z = (m.zx if axis == 0 else m.zy)[j]
            rr = r[axis, :, j]
            ph_ = p @ h
            sv = ph_ @ h + rr
            nu = z - x @ h
            std = np.abs(nu) / np.sqrt(sv)
            nis += std**2
            n_scalar += 1
            w = np.where(std > HUBER_C, HUBER_C / np.maximum(std, 1e-300), 1.0)
            loglik += -0.5 * np.log(sv) - np.where(std > HUBER_C, HUBER_C * std - 0.5 * HUBER_C**2, 0.5 * std**2)
            gain = ph_ / (ph_ @ h + rr / w)[:, None]
            x = x + gain * nu[:, None]
            p = p - gain[:, :, None] * ph_[:, None, :]
            weights[j, axis] = float(np.median(w))
        if j == n - 1 or m.lap[j + 1] != m.lap[j]:
            snapshots.append((int(m.lap[j]), x[:, :2].copy(), p[:, :2, :2].copy(), loglik.copy()))
    return loglik, snapshots, weights, nis, n_scalar


def heading_kalman(
    summaries: list[DwellSummary], latitude_deg: float, white_noise_dps_rthz: tuple[float, float],
    models: tuple[AxisDrift, AxisDrift] | None = None, g_sensitivity_sd_dps_per_g: float = 0.0,
    bias_epochs_s: tuple[float, ...] = (),
) -> KalmanHeading:
    """Estimate after every lap. Drift models: each axis' grid scored by that axis' own likelihood, then
    the joint filter over the best few pairs, averaged by likelihood (or the one pair given).
    bias_epochs_s: times (the dwells' time base) after which the sensor was powered up again (a resumed
    run): the constant biases get their prior variance back there, since a MEMS gyro's turn-on bias
    differs from one power-up to the next."""
    if not summaries:
        raise ValueError("no dwell to estimate from")
    m = _measurements(summaries, latitude_deg, white_noise_dps_rthz)
    if models is not None:
        pairs_x, pairs_y = [models[0]], [models[1]]
    else:
        grid = drift_grid()
        top = []
        for axis in (0, 1):
            ll = _run_filter(m, grid, grid, use=(axis == 0, axis == 1), g_sensitivity_sd=g_sensitivity_sd_dps_per_g,
                                   bias_epochs_s=bias_epochs_s)[0]
            top.append([grid[i] for i in np.argsort(ll)[::-1][:TOP_MODELS_PER_AXIS]])
        pairs_x = [a for a in top[0] for _ in top[1]]
        pairs_y = [b for _ in top[0] for b in top[1]]
    loglik, snaps, weights, nis, n_scalar = _run_filter(m, pairs_x, pairs_y, g_sensitivity_sd=g_sensitivity_sd_dps_per_g,
                                                        bias_epochs_s=bias_epochs_s)
    laps, heads, sigmas = [], [], []
    for lap, x, p, ll in snaps:
        mean, cov = _model_average(x, p, ll)
        hd, sd = _heading(mean, cov)
        laps.append(lap)
        heads.append(hd)
        sigmas.append(sd)
    best = int(np.argmax(loglik))
    return KalmanHeading(tuple(laps), tuple(heads), tuple(sigmas), (pairs_x[best], pairs_y[best]), weights, np.column_stack([m.zx, m.zy]),
                         rate_uv_dps=(float(mean[0]), float(mean[1])), rate_uv_cov_dps2=cov[:2, :2].copy(),
                         innovation_chi2=float(nis[best]), innovation_count=n_scalar)


def _model_average(x: np.ndarray, p: np.ndarray, loglik: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mixture over the drift-model grid weighted by likelihood: mean and covariance of (u, v) and the rest.

    Averaging over the grid, instead of plugging in the single best model, carries the uncertainty of the
    drift parameters themselves into the heading's sigma (it matters most after few laps).
    """
    w = np.exp(loglik - loglik.max())
    w /= w.sum()
    mean = w @ x
    d = x - mean
    cov = np.einsum("g,gij->ij", w, p) + np.einsum("g,gi,gj->ij", w, d, d)
    return mean, cov


def _heading(x: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    u, v = x[0], x[1]
    r2 = u * u + v * v
    jac = np.array([-v, u]) / r2
    var = float(jac @ p[:2, :2] @ jac)
    return wrap_360(np.degrees(np.arctan2(v, u))), float(np.degrees(np.sqrt(max(var, 0.0))))
