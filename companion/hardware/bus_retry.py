"""Bounded retry of bus transfers: an I2C/SPI OSError is retried with a doubling backoff, then reported.

A single glitch on a long cable (or a clock-stretching hiccup on the Pi's I2C) should not cost a
position; a device that keeps failing must, with a message naming the transfer.
"""

from typing import Callable, TypeVar

from companion.domain.exceptions import SensorIOError
from companion.domain.ports import Clock

T = TypeVar("T")


def with_retries(transfer: Callable[[], T], what: str, clock: Clock, attempts: int = 4, first_backoff_s: float = 0.002) -> T:
    """Run `transfer`; on OSError wait first_backoff_s, 2x, 4x ... up to `attempts` tries in all."""
    backoff = first_backoff_s
    for attempt in range(1, attempts + 1):
        try:
            return transfer()
        except OSError as exc:
            if attempt == attempts:
                raise SensorIOError(f"{what}: {type(exc).__name__} {exc.errno or ''} {exc.strerror or exc} after {attempts} attempts".replace("  ", " ")) from exc
            clock.sleep_s(backoff)
            backoff *= 2.0
    raise AssertionError("unreachable")
