"""One dwell: the samples taken while the turntable stood still at one position of one lap."""

from dataclasses import dataclass

import numpy as np

from companion.domain.exceptions import MethodInputError
from companion.domain.vectors import vec3


@dataclass(frozen=True, eq=False)
class Dwell:
    """Samples of one (lap, position). Arrays: t_s (n,), gyro_dps (n, 3), accel_mps2 (n, 3), temp_c (n,).

    S-frame, z down; accel raw (before Eq. 3), a level still sensor reading about +9.81 on z.
    yaw_deg is the commanded yaw of this position relative to the lap start (clockwise).
    """

    lap: int
    position: int
    yaw_deg: float
    t_s: np.ndarray
    gyro_dps: np.ndarray
    accel_mps2: np.ndarray
    temp_c: np.ndarray

    @property
    def n_samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def gyro_mean_dps(self) -> tuple[float, float, float]:
        """Plain mean of each gyro axis (deg/s)."""
        return vec3(np.mean(self.gyro_dps[:, k]) for k in range(3))

    @property
    def sample_interval_s(self) -> float:
        """Median spacing of the timestamps (s); NaN for fewer than two samples."""
        return float(np.median(np.diff(self.t_s))) if self.t_s.shape[0] >= 2 else float("nan")


def require_finite_samples(d: Dwell) -> None:
    """Raise MethodInputError naming the dwell and the signals unless every sample is finite (the reader
    refuses NaN and inf, so this guards the estimators' direct callers: one NaN makes every median NaN)."""
    bad = [name for name, v in (("gyro", d.gyro_dps), ("accelerometer", d.accel_mps2), ("temperature", d.temp_c), ("time", d.t_s))
           if not np.all(np.isfinite(v))]
    if bad:
        raise MethodInputError(f"lap {d.lap} position {d.position}: {' and '.join(bad)} samples are not finite (NaN or inf)")
