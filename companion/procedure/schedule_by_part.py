"""Which schedule `north-finder run` uses when the config does not set `procedure.schedule`: the one the
benchmark found best for the configured gyro part (docs/estimator.md "The default schedule follows the
part", from docs/benchmarks.md "Which gyro, which schedule?" on the same seeds).

- carousel for the ICM-42688-P, the ADIS16470 and the tactical-grade profile: every figure of the
  benchmark's carousel rows (10 and 14 rpm) better than the ordered schedule's on the same seeds, with an
  honest sigma (ICM-42688-P 2 deg RMS 0.85 h at 10 rpm against 1.40 h ordered; ADIS16470 0.74 against
  1.73 h; tactical-mems 1 deg 0.12 against 1.11 h);
- ordered for the MPU-9250: its ordered schedule reaches 2 deg RMS at 1.21 h, the carousel not in 2 h.

The benchmark's best rate, 14 rpm, is above the 28BYJ-48's pull-in (8.8 rpm: the fastest it starts without
a ramp, procedure/carousel.py), and the carousel starts each leg without a ramp: so the default carousel
keeps `procedure.carousel`'s own default rate (8 rpm), which the stepper holds. Explicit config wins.
"""

SCHEDULE_BY_PART: dict[str, str] = {
    "icm42688p": "carousel",
    "adis16470": "carousel",
    "tactical-mems": "carousel",
    "mpu9250": "ordered",
    "datasheet-mpu9250": "ordered",
    "paper-mpu9250": "ordered",
}
"""Gyro part (pi.gyro.part) or simulated noise profile (simulation.profile's name) -> schedule name."""


def schedule_for_part(part: str) -> str | None:
    """The default schedule's name for this gyro part or noise profile; None when the table has no row."""
    return SCHEDULE_BY_PART.get(part)
