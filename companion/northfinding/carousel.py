"""The carousel estimator: the heading from segments taken while the yaw stage turns (carousel legs).

Why: a static lap moves the Earth-rate signal to one cycle per lap (about 1/170 Hz), where a MEMS gyro's
bias instability (flicker, 1/f) and temperature drift dominate. Turning the stage continuously puts the
signal at the rotation frequency (10 rpm: 0.17 Hz), where the flicker is more than 10x weaker and slow
drift is orthogonal to it (Prikhodko, Zotov, Trusov, Shkel, J. MEMS 22(6) 2013, "carouseling").

Measurement model, per sample k of a leg (yaw psi_k from the stage's step count, Dwell.yaw_track_deg,
clockwise from the lap start, moved back half a sample: a v2 row's time ends its sample's interval,
docs/recording-format.md; right-handed roll phi_k and pitch theta_k from that sample's Eq. 3-corrected
acceleration), the same as heading_kalman.py's per dwell:
    z_x = g_x + V sin theta = cos theta (u cos psi - v sin psi) + G_x . a_h + b_x(t) + e_x
    z_y = g_y - V cos theta sin phi = (-cos phi sin psi + sin theta sin phi cos psi) u
          + (-cos phi cos psi - sin theta sin phi sin psi) v + G_y . a_h + b_y(t) + e_y
(+ k_x (T - T_0), k_y (T - T_0): a bias temperature coefficient on the sensor's temperature, global; a
warm-up ramp within a turn would otherwise leak into the demodulated signal, coherently when the legs
start at one yaw) with u = A cos H, v = A sin H (A free: a scale-factor error cannot bias H), V = -Omega sin L the vertical
Earth rate whose leak through the measured tilt is removed, a_h = (-sin theta, sin phi cos theta) the
horizontal gravity components (g) and G_x, G_y the g-sensitivity (four nuisances with the data sheet's
figure as prior s.d., carried over every leg: the tilt changes between legs, which makes G separable from
the heading; with one tilt the prior is what the sigma carries).

Drift: b(t) is a polynomial in time per chunk (drift_degree: a constant over one turn), a chunk being a whole number of
turns of one leg (CHUNK_TURNS, the leg's remainder joins its last chunk): a bias per leg and direction
(the table rate's cross-axis coupling and misalignment flip with the direction) and a slow drift, both
nearly orthogonal to a signal at the rotation frequency over whole turns.

Table rate: the chip's cross-axis coupling puts c_x gz, c_y gz into x and y (gz the chip's own z gyro, the
table's rate): a bias per direction, but the stage turns in steps, so gz is a pulse train (at 10 rpm and
100 Hz 3 or 4 steps a sample: 52.7 or 70.3 deg/s) and a gear's once-per-turn speed ripple is in it too.
Each chunk regresses x and y on its gz as one more nuisance column (TABLE_RATE_REGRESSOR; left out where gz
is constant within the chunk): before, the pulse train through a 1.25 % coupling counted as white noise
(0.03 deg/s a sample against the ICM-42688-P's 0.02), weighted the two axes unequally, and a 1 % ripple
through a 5 % coupling biased the heading by 0.8 deg (tests/northfinding/test_carousel_axis_alignment.py).
The coupling's skew part about z, (m_xy - m_yx) / 2, turns the gyro's axes against the sensor frame: that
is a heading error no turning about z can see (methods.alignment_floor_sd_deg puts it in the sigma).

Sufficient statistics (constant memory, like DwellStats): per chunk, the cross-product matrix of the
regressors [cos psi, sin psi, polynomial, the (u, v) coefficients of x and y, a_h, temperature, gz, z_x, z_y]; samples are
summarised as a leg is read and dropped.

Estimation: per chunk and axis the polynomial is eliminated (Schur complement) and the chunk's signal
demodulated, c = M^-1 X_d' P z (X_d = [cos psi, sin psi], P the projector off the polynomial), an
observation of (u, v, G) through the chunk's own regression of the model's columns on X_d. The chunks
combine by generalised least squares with the G prior. Noise from the data, twice: the white level s^2
per axis from the chunks' residuals about their own fit, and the level at the rotation frequency (what
the heading's error is made of: white noise plus the flicker there, the drift the polynomial leaves)
from the chunks' demodulated values about the joint fit, chi^2 / dof; the covariance is s^2 x
chi^2 / dof with a two-sigma margin (fit_sums). The heading's sigma is that posterior covariance of (u, v) through atan2.
"""

from dataclasses import dataclass

import math

import numpy as np

from companion.domain.dwell import Dwell
from companion.domain.exceptions import MethodInputError
from companion.northfinding.accel_correction import AccelTemperatureModel, correct_acceleration_g
from companion.northfinding.attitude import right_handed_tilt_rad
from companion.northfinding.circular import wrap_360
from companion.northfinding.dwell_summary import robust_keep
from companion.northfinding.earth_rate import EARTH_RATE_DPS
from companion.northfinding.sensor_health import QUANTISED_MIN_SAMPLES, GyroHealth, gyro_health

CHUNK_TURNS = 1.0
POLY_DEGREE = 2
TABLE_RATE_REGRESSOR = True


def drift_degree(turns: float) -> int:
    """The degree of a chunk's bias polynomial used in the estimate: a constant over a chunk of under two
    turns (a slope over one turn takes much of one signal component: on ICM-42688-P-like data, 6 seeds,
    sigma 2.15 deg with a constant against 2.40 with a slope and 3.87 with a parabola), a slope up to four
    turns, a parabola beyond. The statistics keep up to POLY_DEGREE."""
    return 0 if turns < 2.0 else (1 if turns < 4.0 else POLY_DEGREE)

_N_POLY = POLY_DEGREE + 1
# Column layout of a chunk's cross-product matrix.
_COS, _SIN = 0, 1
_POLY = slice(2, 2 + _N_POLY)
_EX = slice(2 + _N_POLY, 4 + _N_POLY)
_EY = slice(4 + _N_POLY, 6 + _N_POLY)
_GRAV = slice(6 + _N_POLY, 8 + _N_POLY)
_TEMP = 8 + _N_POLY
_GZ = 9 + _N_POLY
_ZX, _ZY = 10 + _N_POLY, 11 + _N_POLY
N_COLUMNS = 12 + _N_POLY
N_PARAMS = 8
"""theta = (u, v, G_xx, G_xy, G_yx, G_yy, k_x, k_y)."""


@dataclass(frozen=True, eq=False)
class CarouselChunk:
    """One chunk's sufficient statistics: cross products (N_COLUMNS, N_COLUMNS) of the module's regressors,
    its time span, sample count, the stage's mean yaw rate (deg/s, its sign the direction) and turns."""

    t_first_s: float
    t_last_s: float
    n_samples: int
    yaw_rate_dps: float
    turns: float
    cross: np.ndarray
    chip: int = 0
    """Which gyro chip of an array (ImuBlock.array_gyro_dps) the gyro columns are; 0 with one gyro."""

    @property
    def direction(self) -> int:
        return 1 if self.yaw_rate_dps >= 0 else -1


@dataclass(frozen=True, eq=False)
class CarouselLegStats:
    """A carousel leg (a Dwell with yaw_track_deg) as the estimator keeps it: its chunks and the samples the
    robust rule left out (gyro x or y beyond 5 robust s.d. of the leg's median)."""

    lap: int
    position: int
    yaw_start_deg: float
    chunks: tuple[CarouselChunk, ...]
    samples_left_out: int
    chips_left_out: tuple[str, ...] = ()
    """Chips of an array whose samples failed the health check (sensor_health.py), with the reason."""
    slack_deg: float = float("nan")
    """How far the table's travel lags the step count's once the leg runs (deg, in the leg's direction),
    from chip 0's z gyro (leg_slack_deg): the backlash taken up at a reversal plus the rotor's lag within
    a step; nan when the leg's start count cannot be told from its track."""

    @property
    def direction(self) -> int:
        return self.chunks[0].direction if self.chunks else 0

    @property
    def turns(self) -> float:
        return float(sum(c.turns for c in self.chunks))


def summarise_leg(d: Dwell, accel_model: AccelTemperatureModel, latitude_deg: float | None = None) -> CarouselLegStats:
    """The leg's chunk statistics. latitude_deg is not needed here: the vertical Earth rate's leak is removed
    in the estimate (its regressors are kept), so a leg is summarised once whatever the latitude.
    Raises MethodInputError for a still dwell or a leg without a finite yaw for every sample."""
    if d.yaw_track_deg is None:
        raise MethodInputError(f"lap {d.lap} position {d.position}: a still dwell is not a carousel leg")
    yaw = np.asarray(d.yaw_track_deg, dtype=float)
    if yaw.shape != (d.n_samples,) or not np.all(np.isfinite(yaw)):
        raise MethodInputError(f"lap {d.lap} position {d.position}: yaw_track_deg must give a finite yaw for each of its {d.n_samples} samples")
    t = np.asarray(d.t_s, dtype=float)
    if yaw.size >= 2:
        # Format v2: a turning row's t_s ends its sample's interval and yaw_deg is the steps issued by then,
        # while the gyro value is the interval's mean: the sample saw the stage half a sample earlier.
        yaw = yaw - 0.5 * float(np.median(np.diff(yaw)))
    alpha = correct_acceleration_g(d.accel_mps2, d.temp_c, accel_model)
    roll, pitch = right_handed_tilt_rad(alpha)
    travel = np.abs(yaw - yaw[0])
    step = float(np.median(np.abs(np.diff(yaw)))) if yaw.size >= 2 else 0.0
    n_chunks = max(1, int(np.floor((travel[-1] + step) / (360.0 * CHUNK_TURNS) + 1e-6)))
    edges = np.searchsorted(travel, 360.0 * CHUNK_TURNS * np.arange(1, n_chunks), side="left")
    bounds = np.concatenate([[0], edges, [yaw.size]]).astype(int)
    chunks = []
    left_out = 0
    chip_problems = []
    array = d.block.array_gyro_dps
    for chip in range(d.block.gyro_count):
        gyro = np.asarray(d.gyro_dps if array is None else array[:, chip, :], dtype=float)
        temp = np.asarray(d.temp_c if d.block.array_temp_c is None else d.block.array_temp_c[:, chip], dtype=float)
        if array is not None:
            # each chip's own temperature (1e308 would overflow its regressors), named by its column
            health = gyro_health(t, gyro, temp_c=temp, temp_column=f"temp{chip}_c" if chip else "temp_c")
            problems = health.problems() + turning_stuck_problems(health, gyro)
            if problems:
                chip_problems.append(f"chip {chip}: " + "; ".join(problems))
                continue
        temp = temp - temp[0]
        keep_x, _ = robust_keep(gyro[:, 0])
        keep_y, _ = robust_keep(gyro[:, 1])
        keep = keep_x & keep_y & np.all(np.isfinite(gyro[:, :2]), axis=1)
        left_out += int(np.sum(~keep))
        for a, b in zip(bounds[:-1], bounds[1:]):
            sel = np.arange(a, b)[keep[a:b]]
            if sel.size < 2 * N_COLUMNS:
                continue
            chunks.append(_chunk(t[sel], yaw[sel], roll[sel], pitch[sel], temp[sel], gyro[sel, 0], gyro[sel, 1], t[a], t[b - 1], yaw[a], yaw[b - 1],
                                 step, chip, gyro[sel, 2]))
    slack = leg_slack_deg(t, np.asarray(d.gyro_dps, dtype=float)[:, 2], np.asarray(d.yaw_track_deg, dtype=float))
    return CarouselLegStats(d.lap, d.position, float(d.yaw_deg), tuple(chunks), left_out, tuple(chip_problems), slack)


def turning_stuck_problems(health: GyroHealth, gyro_dps: np.ndarray) -> tuple[str, ...]:
    """A gyro axis that gives one value for a whole turning leg of QUANTISED_MIN_SAMPLES or more samples, in
    words (empty when none): while the stage turns, the horizontal Earth rate on x and y follows the yaw
    (and a live gyro's noise never stops), so even a noise-free record changes within a leg; a constant
    axis is a stuck or frozen output (issue 27). Used per chip of an array; one gyro's legs get the rule
    through model_check.dwell_problems."""
    if health.n_samples < QUANTISED_MIN_SAMPLES:
        return ()
    return tuple(f"gyro {name} stuck: one value ({float(gyro_dps[0, axis]):g} deg/s) in all {health.n_samples} samples of a turning leg"
                 for axis, name in ((0, "x"), (1, "y")) if health.constant[axis])


def leg_start_count_deg(track_deg: np.ndarray) -> float | None:
    """The step count's yaw before the leg's first step, from its track: the carousel issues step k at
    t0 + k T and samples at t0 + j dt (j = 1..n), so the first sample holds floor(dt / T) + 1 steps; the
    per-sample increments are m or m + 1 steps, their difference is one step and their mean dt / T steps.
    None when the increments do not show a step: not exactly two sizes m and m + 1 steps (a whole number
    of steps per sample, a track that is not a step count, too few samples)."""
    inc = np.diff(track_deg)
    if inc.size < 4:
        return None
    core = inc[: max(4, int(0.9 * inc.size))]  # the tail may hold the samples after the last step
    values = np.unique(np.round(np.abs(core), 9))
    values = values[values > 0]
    if values.size != 2:
        return None
    step = float(values[1] - values[0])
    if abs(values[0] / step - round(values[0] / step)) > 1e-6:
        return None  # not a count of whole steps (m and m + 1 of them)
    per_sample = float(np.mean(np.abs(core))) / step
    if not (step > 0 and np.isfinite(per_sample)):
        return None
    first = math.floor(per_sample + 1e-9) + 1
    return float(track_deg[0] - np.sign(core[0]) * first * step)


def leg_slack_deg(t_s: np.ndarray, gz_dps: np.ndarray, track_deg: np.ndarray) -> float:
    """The table's lag behind the step count once the leg runs (deg, positive = behind in the leg's
    direction): D_k = (count_k - count_start) - integral of gz from the leg's start to t_k, fitted
    alpha + beta (t_k - t_first) over the leg's last 80 % (the gyro's bias, the Earth's vertical rate and
    a scale-factor error are linear in time at a constant step rate and go into beta), alpha the lag.
    nan when the start count is unknown (leg_start_count_deg)."""
    start = leg_start_count_deg(track_deg)
    n = t_s.size
    if start is None or n < 10 or not np.all(np.isfinite(gz_dps)):
        return float("nan")
    dt = np.diff(t_s)
    steps_dt = np.concatenate([[float(np.median(dt))], dt])
    table = np.cumsum(gz_dps * steps_dt)
    lag = (track_deg - start) - table
    sel = slice(n // 5, n)
    tau = t_s[sel] - t_s[0]
    a = np.column_stack([np.ones(tau.size), tau])
    alpha = float(np.linalg.lstsq(a, lag[sel], rcond=None)[0][0])
    return alpha * float(np.sign(track_deg[-1] - start) or 1.0)


def yaw_offset_cross(cross: np.ndarray, delta_deg: float) -> np.ndarray:
    """A chunk's cross products as if its yaw were psi + delta: every yaw regressor is a linear form in
    (cos psi, sin psi), so the columns move by a fixed rotation L(delta) (cos, sin; the x basis pair; the
    y basis pair) and the cross products by L' S L: exact, no sample needed."""
    if delta_deg == 0.0:
        return cross
    c, s = math.cos(math.radians(delta_deg)), math.sin(math.radians(delta_deg))
    lin = np.eye(N_COLUMNS)
    lin[_COS, _COS], lin[_SIN, _COS], lin[_COS, _SIN], lin[_SIN, _SIN] = c, -s, s, c
    for pair in (_EX, _EY):
        a, b = pair.start, pair.start + 1
        lin[a, a], lin[b, a], lin[a, b], lin[b, b] = c, s, -s, c
    return lin.T @ cross @ lin


@dataclass(frozen=True)
class BacklashEstimate:
    """The yaw offset of the counter-clockwise (negative) legs, deg: the homing mark is approached
    positively (procedure/homing.py), so the count is exact turning positively and a negative leg's table
    stands the backlash ahead of its count. From the legs' slack: reversal legs (after a leg the other way)
    take up backlash + the rotor's lag, a leg after a positive approach (the recording's first, positive)
    the lag alone; their difference is the backlash."""

    negative_offset_deg: float
    note: str


def estimate_backlash(legs: list[CarouselLegStats]) -> BacklashEstimate:
    """legs in time order (the recording's). Without a leg that starts without a reversal the lag is not
    separable and the offset is the reversal legs' median slack (the rotor's lag, a fraction of a step, left
    in it: say so); with no negative leg or no measured slack, no offset."""
    if not any(leg.direction < 0 for leg in legs):
        return BacklashEstimate(0.0, "")
    reversal: list[float] = []
    plain: list[float] = []
    previous = 1  # before the recording: the positive approach to the mark
    for leg in legs:
        d = leg.direction
        if d == 0:
            continue
        if np.isfinite(leg.slack_deg):
            (reversal if d != previous else plain).append(leg.slack_deg)
        previous = d
    if not reversal:
        return BacklashEstimate(0.0, "")
    taken = float(np.median(reversal))
    if plain:
        b = taken - float(np.median(plain))
        return BacklashEstimate(b, f"yaw backlash measured {b:.3f} deg from the z gyro (slack at {len(reversal)} reversals {taken:.3f} deg, "
                                   f"without a reversal {float(np.median(plain)):.3f} deg): counter-clockwise legs' yaw moved by it")
    return BacklashEstimate(taken, f"yaw backlash measured {taken:.3f} deg from the z gyro at {len(reversal)} reversals (no leg without a "
                                   "reversal: the rotor's lag within a step is in it): counter-clockwise legs' yaw moved by it")


def _chunk(t, yaw_deg, roll, pitch, temp, gx, gy, t0, t1, yaw0, yaw1, step_deg, chip=0, gz=None) -> CarouselChunk:
    """step_deg: the yaw between samples, so that n samples cover n steps of travel (whole turns count as such).
    gz: the chip's z gyro, the table rate's regressor (TABLE_RATE_REGRESSOR); None: zeros (not used)."""
    psi = np.radians(yaw_deg)
    c, s = np.cos(psi), np.sin(psi)
    cth, sth, cph, sph = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    mid, half = 0.5 * (t0 + t1), max(0.5 * (t1 - t0), 1e-9)
    tau = (t - mid) / half
    cols = [c, s] + [tau**k for k in range(_N_POLY)] + [
        cth * c, -cth * s,
        -cph * s + sth * sph * c, -cph * c - sth * sph * s,
        -sth, sph * cth,
        temp,
        np.zeros(t.size) if gz is None else np.asarray(gz, dtype=float) - float(np.mean(gz)),
        gx, gy,
    ]
    w = np.column_stack(cols)
    # The vertical Earth rate's tilt leak is removed in the estimate (it needs the latitude): keep its
    # regressors' cross products through sin theta and cos theta sin phi, which are -a_h[0] and a_h[1].
    span = max(t1 - t0, 0.0)
    return CarouselChunk(float(t0), float(t1), int(t.size), float((yaw1 - yaw0) / span) if span > 0 else 0.0,
                         float((abs(yaw1 - yaw0) + step_deg) / 360.0), w.T @ w, int(chip))


def _informative(cross: np.ndarray, col: int, others: list[int]) -> bool:
    """Whether column col varies within the chunk beyond the columns `others` (its residual sum of squares
    after them more than 1e-9 of its own): a table rate that is constant to rounding (a smooth stage, a
    noise-free z gyro) says nothing and would make the nuisance block singular."""
    own = float(cross[col, col])
    if not own > 0:
        return False
    b = cross[np.ix_(others, [col])]
    try:
        rest = own - float((b.T @ np.linalg.solve(cross[np.ix_(others, others)], b))[0, 0])
    except np.linalg.LinAlgError:
        return False
    return rest > 1e-9 * own


@dataclass(frozen=True)
class ChunkObservation:
    """One chunk and axis reduced to the observation of the global parameters theta (N_PARAMS): q = K theta + noise with noise covariance s^2 M (so c = M^-1 q is the demodulated signal
    with covariance s^2 M^-1); rss and dof of the chunk's own free fit give the white level."""

    axis: int
    chip: int
    lap: int
    direction: int
    t_mid_s: float
    m: np.ndarray
    k: np.ndarray
    q: np.ndarray
    rss: float
    dof: int
    info: np.ndarray
    """K' M^-1 K (N_PARAMS, N_PARAMS)."""
    vec: np.ndarray
    """K' M^-1 q."""
    qq: float
    """q' M^-1 q."""


def chunk_observations(leg: CarouselLegStats, latitude_deg: float, negative_yaw_offset_deg: float = 0.0) -> list[ChunkObservation]:
    """Each chunk's two axis observations (module docstring), the vertical Earth rate's leak removed;
    a counter-clockwise chunk's yaw moved by negative_yaw_offset_deg (the backlash, estimate_backlash)."""
    vertical = -EARTH_RATE_DPS * np.sin(np.radians(latitude_deg))
    out = []
    for ch in leg.chunks:
        s = yaw_offset_cross(ch.cross, negative_yaw_offset_deg) if ch.direction < 0 else ch.cross
        for axis in (0, 1):
            # z_x = g_x + V sin theta = g_x - V a_h[0]; z_y = g_y - V cos theta sin phi = g_y - V a_h[1].
            zcol = _ZX if axis == 0 else _ZY
            gcol = _GRAV.start + axis
            basis = _EX if axis == 0 else _EY
            idx_p = list(range(_POLY.start, _POLY.start + drift_degree(ch.turns) + 1))
            if TABLE_RATE_REGRESSOR and _informative(s, _GZ, idx_p):
                idx_p.append(_GZ)
            idx_q = [_COS, _SIN, basis.start, basis.start + 1, _GRAV.start, _GRAV.start + 1, _TEMP]
            # Cross products with z' = z - V g: the linear map applied to the z row and column.
            lin = np.zeros((N_COLUMNS, len(idx_q) + len(idx_p) + 1))
            for j, col in enumerate(idx_q + idx_p):
                lin[col, j] = 1.0
            lin[zcol, -1] = 1.0
            lin[gcol, -1] = -vertical
            t = lin.T @ s @ lin
            nq = len(idx_q)
            a, b, dpp = t[: nq, : nq], t[: nq, nq: nq + len(idx_p)], t[nq: nq + len(idx_p), nq: nq + len(idx_p)]
            zq, zp, zz = t[: nq, -1], t[nq: nq + len(idx_p), -1], t[-1, -1]
            try:
                dinv = np.linalg.inv(dpp)
            except np.linalg.LinAlgError:
                continue
            a_r = a - b @ dinv @ b.T
            zq_r = zq - b @ dinv @ zp
            zz_r = zz - zp @ dinv @ zp
            m = a_r[:2, :2]
            if not np.all(np.isfinite(m)) or np.linalg.det(m) <= 1e-12 * max(np.trace(m) ** 2, 1e-300):
                continue
            minv = np.linalg.inv(m)
            q = zq_r[:2]
            k_axis = a_r[:2, 2:]
            k = np.zeros((2, N_PARAMS))
            k[:, 0:2] = k_axis[:, 0:2]
            k[:, 2 + 2 * axis: 4 + 2 * axis] = k_axis[:, 2:4]
            k[:, 6 + axis] = k_axis[:, 4]
            rss = float(zz_r - q @ minv @ q)
            out.append(ChunkObservation(axis, ch.chip, leg.lap, ch.direction, 0.5 * (ch.t_first_s + ch.t_last_s), m, k, q,
                                        max(rss, 0.0), ch.n_samples - len(idx_p) - 2, k.T @ minv @ k, k.T @ minv @ q, float(q @ minv @ q)))
    return out


@dataclass(frozen=True)
class CarouselFit:
    """The joint fit of a set of chunk observations: theta (N_PARAMS), its
    covariance, the white variance per axis, the rotation-frequency noise factor chi^2 / dof and its
    parts, the heading and sigma (deg)."""

    theta: np.ndarray
    cov: np.ndarray
    white_var_dps2: "WhiteVariances"
    chi2: float
    dof: int
    noise_factor: float
    heading_deg: float
    sigma_deg: float
    n_chunks: int


_PRIOR_UV_SD_DPS = 0.1
NOISE_FACTOR_FLOOR = 0.05
_PRIOR_TEMPCO_SD_DPS_PER_C = 0.05


WhiteVariances = dict[tuple[int, int], float]
"""White variance of one sample (deg/s)^2 by (chip, axis)."""


def white_variances(obs: list[ChunkObservation]) -> WhiteVariances:
    """Per chip and axis, the white variance of one sample about the chunk fits, pooled over the chunks."""
    out: WhiteVariances = {}
    for key in sorted({(o.chip, o.axis) for o in obs}):
        rss = sum(o.rss for o in obs if (o.chip, o.axis) == key)
        dof = sum(o.dof for o in obs if (o.chip, o.axis) == key)
        out[key] = rss / dof if dof > 0 else float("nan")
    return out


def n_params(n_chips: int) -> int:
    """theta = (u, v) and per chip (G_xx, G_xy, G_yx, G_yy, k_x, k_y): each chip its own g-sensitivity and
    bias temperature coefficient, the heading shared."""
    return 2 + 6 * n_chips


def _embed(o: "ChunkObservation", n_chips: int) -> np.ndarray:
    """Indices of the observation's N_PARAMS (chip-0 layout) in the array's parameter vector."""
    return np.concatenate([[0, 1], 2 + 6 * o.chip + np.arange(6)])


def observation_sums(obs: list[ChunkObservation], white_var: WhiteVariances, n_chips: int | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """(sum K' M^-1 K / s^2, sum K' M^-1 q / s^2, sum q' M^-1 q / s^2) over the observations: everything a
    fit needs, additive, so a fit of laps 0..k costs the same for every k."""
    chips = n_chips if n_chips is not None else 1 + max((o.chip for o in obs), default=0)
    size = n_params(chips)
    info = np.zeros((size, size))
    vec = np.zeros(size)
    qq = 0.0
    for o in obs:
        s2 = white_var[(o.chip, o.axis)]
        idx = _embed(o, chips)
        info[np.ix_(idx, idx)] += o.info / s2
        vec[idx] += o.vec / s2
        qq += o.qq / s2
    return info, vec, qq


def fit_chunks(obs: list[ChunkObservation], g_sensitivity_sd_dps_per_g: float, white_var: WhiteVariances | None = None) -> CarouselFit:
    """GLS over the chunks with the G prior (fit_sums). Raises MethodInputError with no observation."""
    if not obs:
        raise MethodInputError("no carousel chunk to estimate from")
    wv = white_variances(obs) if white_var is None else white_var
    info, vec, qq = observation_sums(obs, wv)
    return fit_sums(info, vec, qq, len(obs), g_sensitivity_sd_dps_per_g, wv)


def fit_sums(info0: np.ndarray, vec0: np.ndarray, qq: float, n_obs: int, g_sensitivity_sd_dps_per_g: float,
             white_var: WhiteVariances) -> CarouselFit:
    """The GLS from observation_sums of n_obs observations, with the priors; the covariance scaled by the
    noise at the rotation frequency measured as chi^2 / dof of the chunks' demodulated values about the
    fit (chi^2 = qq - 2 theta' vec + theta' info theta), times 1 + 2 sqrt(2 / dof) (two s.d. of that ratio:
    few chunks do not make the sigma small by chance). It may be below 1: the white level s^2 from the
    chunks' own residuals includes noise far from the rotation frequency (the stage's vibration; before the
    z-gyro regressor also the stepper's steps through the cross-axis coupling, 0.35-0.8x at 10 rpm on the
    simulator), which does not reach the heading."""
    size = info0.shape[0]
    chips = (size - 2) // 6
    prior = np.zeros(size)
    prior[:2] = _PRIOR_UV_SD_DPS ** -2
    for c in range(chips):
        prior[2 + 6 * c: 6 + 6 * c] = (max(g_sensitivity_sd_dps_per_g, 1e-9)) ** -2
        prior[6 + 6 * c: 8 + 6 * c] = _PRIOR_TEMPCO_SD_DPS_PER_C ** -2
    n_par = 2 + chips * (2 + (4 if g_sensitivity_sd_dps_per_g > 0 else 0))
    dof = max(2 * n_obs - n_par, 1)
    factor = 1.0
    chi2 = 0.0
    theta = np.zeros(size)
    cov: np.ndarray = np.zeros((size, size))
    for _ in range(6):
        cov = np.linalg.inv(info0 / factor + np.diag(prior))
        theta = cov @ (vec0 / factor)
        chi2 = max(float(qq - 2.0 * theta @ vec0 + theta @ info0 @ theta), 0.0)
        new = max(chi2 / dof * (1.0 + 2.0 * math.sqrt(2.0 / dof)), NOISE_FACTOR_FLOOR)
        if abs(new - factor) < 1e-6 * factor:
            break
        factor = new
    heading, sigma = _heading(theta[:2], cov[:2, :2])
    return CarouselFit(theta, cov, white_var, chi2, dof, factor, heading, sigma, n_obs // 2)


def chip_correlation(obs: list[ChunkObservation], theta: np.ndarray, white_var: WhiteVariances) -> float:
    """The correlation between chips of an array of their chunks' standardised residuals about the joint
    fit, at the rotation frequency (0 for one chip): what the chips share (the table's vibration and
    rate errors, temperature) is not divided by the chip count. rho = sum over chunks of the cross
    products e_i . e_j (i != j) over (N - 1) sum e_i . e_i, e = M^-1/2 (q - K theta) / s."""
    chips = 1 + max((o.chip for o in obs), default=0)
    if chips < 2:
        return 0.0
    groups: dict[tuple[int, float, int], list[np.ndarray]] = {}
    for o in obs:
        r = o.q - o.k @ theta[_embed(o, chips)]
        try:
            e = np.linalg.solve(np.linalg.cholesky(o.m), r) / math.sqrt(white_var[(o.chip, o.axis)])
        except np.linalg.LinAlgError:
            continue
        groups.setdefault((o.lap, round(o.t_mid_s, 3), o.axis), []).append(e)
    cross = own = 0.0
    for es in groups.values():
        if len(es) < 2:
            continue
        total = np.sum(es, axis=0)
        sq = float(sum(e @ e for e in es))
        cross += float(total @ total) - sq
        own += (len(es) - 1) * sq
    return cross / own if own > 0 else 0.0


def _heading(uv: np.ndarray, cov: np.ndarray) -> tuple[float, float]:
    u, v = float(uv[0]), float(uv[1])
    r2 = u * u + v * v
    if not r2 > 0:
        return float("nan"), float("nan")
    jac = np.array([-v, u]) / r2
    return wrap_360(np.degrees(np.arctan2(v, u))), float(np.degrees(np.sqrt(max(float(jac @ cov @ jac), 0.0))))
