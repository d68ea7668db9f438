"""A dwell that the vehicle disturbed is measured again (the Imu raises DwellDisturbed)."""

from companion.domain.exceptions import DwellDisturbed, SensorError
from companion.domain.ports import Imu


def acquire_still(imu: Imu, n_samples: int, max_remeasure: int = 5):
    """imu.acquire, measured again while the Imu reports the dwell disturbed (up to max_remeasure times)."""
    for attempt in range(max_remeasure + 1):
        try:
            return imu.acquire(n_samples)
        except DwellDisturbed as exc:
            last = exc
    raise SensorError(f"dwell disturbed {max_remeasure + 1} times: {last}")
