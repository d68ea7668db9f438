"""Which schedule `north-finder run` uses when the config does not set `procedure.schedule`: the one the
benchmark found best for the configured gyro part (docs/estimator.md "The default schedule follows the
part", from docs/benchmarks.md "Which gyro, which schedule?" on the same seeds).

- carousel for the ICM-42688-P, the ADIS16470 and the tactical-grade profile: at the default's 8 rpm
  (2026-12-24 run) ICM-42688-P 1 deg RMS 0.34 h, RMS 0.94 deg at 1 h, against the ordered schedule's
  5.58 h; ADIS16470 2 / 1 deg RMS 0.96 / 1.51 h against 1.73 / 3.85 h; tactical-mems 1 deg 0.39 h
  against 1.11 h; each with an honest sigma (sd(error/sigma) 0.63-0.83, no ok beyond 4 sigma);
- ordered for the MPU-9250: its ordered schedule reaches 2 deg RMS at 1.21 h, the carousel not in 2 h.

10 and 14 rpm end within the 8-seed scatter of 8 rpm and are above the 28BYJ-48's pull-in (8.8 rpm: the
fastest it starts without a ramp, procedure/carousel.py), and the carousel starts each leg without a ramp:
so the default carousel keeps `procedure.carousel`'s own default rate (8 rpm). Explicit config wins.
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
