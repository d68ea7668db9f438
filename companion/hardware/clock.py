"""The Pi's Clock port: time.monotonic (immune to NTP/GPS steps of the wall clock) and time.sleep."""

import time


class MonotonicClock:
    def monotonic_s(self) -> float:
        return time.monotonic()

    def sleep_s(self, duration_s: float) -> None:
        if not duration_s >= 0.0:
            raise ValueError(f"cannot sleep a negative or NaN duration: {duration_s!r}")
        time.sleep(duration_s)
