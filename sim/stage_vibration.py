"""The yaw stage's vibration while its stepper turns, as the gyro records it (issue 24).

Physics: the 28BYJ-48 is driven in full steps (companion/hardware/gpio_stepper.py, two phases on), four
full steps an electrical cycle. Its torque ripple is a periodic function of the rotor's electrical angle
theta_e = 2 pi (motor steps) / 4, so while the stage turns it shakes at the electrical frequency
f_e = (full-step rate) / 4 and its harmonics h f_e (h = 4 is the step frequency itself). At 10 rpm and
2037.9 steps a turn the step rate is 339.65 Hz, f_e 84.9 Hz. The tone of harmonic h on S-frame axis i is
    w_i(t) = A_hi cos(h theta_e(t) + phi_hi)
at the gyro's input (A_hi and phi_hi are properties of the rig: amplitudes from the profile, phases drawn
per simulated unit); a reversal runs theta_e backwards, which keeps the frequency and moves the phase.

The gyro does not record w(t) but w through its signal chain (GyroSignalChain): the chip's anti-alias
filter and its UI filter (low-pass, here Butterworth of the configured order and 3-dB bandwidth: the
ICM-42688-P data sheet gives the bandwidths and the UI filter's order, not the exact digital
realisation), sampled at the chip's ODR, then the driver's FIFO mean of the ODR samples of each recorded
sample period (Icm42688pSettings read_mode fifo; read_mode registers takes the latest ODR sample). For a
tone e^{i 2 pi f t} the recorded sample at t_k is exactly G(f) e^{i 2 pi f t_k} with
    G(f) = H_aaf(f) H_ui(f) (1/m) sum_{j=0}^{m-1} e^{-i 2 pi f j / ODR},   m = ODR / recorded rate,
so evaluating the filtered tone at the recorded times gives the aliasing: a tone at f appears at
|f - round(f / fs) fs| (339.65 Hz at fs = 100 Hz: 39.65 Hz), attenuated by |G(f)|.

A broadband part (the rest of the stage's shaking, the gears' mesh, the driver's switching) is a
separate, named term: a white density D (deg/s/sqrt(Hz), angle-random-walk convention as the profiles'
white noise, sim/noise_profile.py), band-limited by the chain above the recorded Nyquist, so a per-sample
s.d. D / sqrt(dt). Both act only while steps are issued (holding current does not shake the stage).
Pure computation: arrays in, arrays out.
"""

from dataclasses import dataclass

import numpy as np

Vec3 = tuple[float, float, float]

FULL_STEPS_PER_ELECTRICAL_CYCLE = 4
"""Full-step drive of a two-phase (unipolar 28BYJ-48) motor: four coil states a cycle (gpio_stepper.FULL_STEP)."""


def butterworth_response(f_hz, bandwidth_hz: float, order: int) -> np.ndarray:
    """Complex response of an analog Butterworth low-pass of the given order (1..3) and 3-dB bandwidth at f_hz."""
    s = 1j * np.asarray(f_hz, dtype=float) / bandwidth_hz
    if order == 1:
        den = s + 1.0
    elif order == 2:
        den = s * s + np.sqrt(2.0) * s + 1.0
    elif order == 3:
        den = (s + 1.0) * (s * s + s + 1.0)
    else:
        raise ValueError(f"Butterworth order must be 1, 2 or 3, got {order!r}")
    return 1.0 / den


@dataclass(frozen=True)
class GyroSignalChain:
    """What lies between the rate at the gyro's input and a recorded sample: anti-alias filter, UI filter
    (None = absent), the chip's output data rate and the driver's decimation to the recorded rate
    (fifo_mean: the mean of every ODR sample of the recorded period; else the latest ODR sample)."""

    odr_hz: float
    aaf_bandwidth_hz: float | None = None
    aaf_order: int = 2
    ui_bandwidth_hz: float | None = None
    ui_order: int = 1
    fifo_mean: bool = True

    def __post_init__(self):
        if not self.odr_hz > 0:
            raise ValueError(f"signal_chain.odr_hz must be > 0, got {self.odr_hz!r}")
        for name in ("aaf_bandwidth_hz", "ui_bandwidth_hz"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise ValueError(f"signal_chain.{name} must be > 0 or null, got {v!r}")
        for name in ("aaf_order", "ui_order"):
            if getattr(self, name) not in (1, 2, 3):
                raise ValueError(f"signal_chain.{name} must be 1, 2 or 3, got {getattr(self, name)!r}")

    def samples_per_record(self, record_rate_hz: float) -> int:
        """m: ODR samples per recorded sample, the nearest whole number, at least 1 (a FIFO read at a rate
        the ODR is not a multiple of holds m or m + 1 samples; the mean count stands for both)."""
        return max(1, int(round(self.odr_hz / record_rate_hz)))

    def gain(self, f_hz, record_rate_hz: float) -> np.ndarray:
        """G(f) (module docstring): the complex factor by which a tone at f_hz reaches a recorded sample."""
        f = np.asarray(f_hz, dtype=float)
        g = np.ones(f.shape, dtype=complex)
        if self.aaf_bandwidth_hz is not None:
            g = g * butterworth_response(f, self.aaf_bandwidth_hz, self.aaf_order)
        if self.ui_bandwidth_hz is not None:
            g = g * butterworth_response(f, self.ui_bandwidth_hz, self.ui_order)
        m = self.samples_per_record(record_rate_hz) if self.fifo_mean else 1
        j = np.arange(m)
        mean = np.mean(np.exp(-2j * np.pi * np.multiply.outer(f, j) / self.odr_hz), axis=-1)
        return g * mean


def boxcar_gain(f_hz, record_rate_hz: float) -> np.ndarray:
    """G(f) of a sample that is the mean of the rate over its interval (t - dt, t]: e^{-i pi f dt} sinc(f dt)."""
    f = np.asarray(f_hz, dtype=float)
    dt = 1.0 / record_rate_hz
    return np.sinc(f * dt) * np.exp(-1j * np.pi * f * dt)


def aliased_hz(f_hz, record_rate_hz: float) -> np.ndarray:
    """Where a tone at f_hz appears in samples at record_rate_hz: |f - round(f / fs) fs|, in [0, fs/2]."""
    f = np.asarray(f_hz, dtype=float)
    return np.abs(f - np.round(f / record_rate_hz) * record_rate_hz)


@dataclass(frozen=True)
class StageVibration:
    """The stage's shaking while its stepper turns (profile gyro.stage_vibration; all assumptions of the
    rig until measured, docs/carousel.md): electrical_harmonics_dps[h - 1] the amplitude (deg/s, S-frame
    x, y, z) at the gyro's input of harmonic h of the electrical frequency; broadband_dps_rthz the white
    density of the rest."""

    electrical_harmonics_dps: tuple[Vec3, ...] = ()
    broadband_dps_rthz: float = 0.0

    def __post_init__(self):
        for h, a in enumerate(self.electrical_harmonics_dps, 1):
            if len(a) != 3 or not all(np.isfinite(x) and x >= 0 for x in a):
                raise ValueError(f"stage_vibration.electrical_harmonics_dps[{h - 1}] must be three amplitudes >= 0, got {a!r}")
        if not (np.isfinite(self.broadband_dps_rthz) and self.broadband_dps_rthz >= 0):
            raise ValueError(f"stage_vibration.broadband_dps_rthz must be >= 0, got {self.broadband_dps_rthz!r}")

    @property
    def active(self) -> bool:
        return self.broadband_dps_rthz > 0 or any(x > 0 for a in self.electrical_harmonics_dps for x in a)


def tone_readings_dps(t_s: np.ndarray, t0_s: float, motor0_steps: float, step_rate_hz: float, direction: int,
                      spec: StageVibration, phases_rad: np.ndarray, chain: GyroSignalChain | None, record_rate_hz: float) -> np.ndarray:
    """(n, 3) recorded rate (deg/s) of the stage's tones at the recorded times t_s of a leg whose steps
    start at t0_s from motor position motor0_steps at step_rate_hz full steps/s in `direction` (+-1):
    theta_e(t) = 2 pi (motor0 + direction rate (t - t0)) / 4, each harmonic through the chain's G(h f_e)
    (its phase lag included). phases_rad (H, 3): the rig's phase of each harmonic and axis."""
    t = np.asarray(t_s, dtype=float)
    out = np.zeros((t.shape[0], 3))
    f_e = step_rate_hz / FULL_STEPS_PER_ELECTRICAL_CYCLE
    theta0 = 2.0 * np.pi * motor0_steps / FULL_STEPS_PER_ELECTRICAL_CYCLE
    for h, amp in enumerate(spec.electrical_harmonics_dps, 1):
        a = np.asarray(amp, dtype=float)
        if not np.any(a > 0):
            continue
        f = h * f_e
        g = complex(chain.gain(f, record_rate_hz) if chain is not None else boxcar_gain(f, record_rate_hz))
        # cos(h theta_e + phi) = Re(e^{i (h theta0 + phi)} e^{i direction 2 pi f (t - t0)}); a tone running
        # backwards is the conjugate frequency, so its gain is conj(G(f)).
        gd = g if direction > 0 else g.conjugate()
        carrier = np.exp(1j * direction * 2.0 * np.pi * f * (t - t0_s))
        for axis in range(3):
            if a[axis] > 0:
                out[:, axis] += a[axis] * np.real(gd * np.exp(1j * (h * theta0 + phases_rad[h - 1, axis])) * carrier)
    return out
