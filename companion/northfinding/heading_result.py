"""The result every estimation method returns: a small frozen record with a JSON form (format_version 1)."""

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from companion.northfinding.model_check import ModelCheck

RESULT_FORMAT_VERSION = 1


@dataclass(frozen=True)
class PositionReport:
    """One (lap, position): the value the method used (deg/s, NaN if missing) and why it is missing."""

    lap: int
    position: int
    yaw_deg: float
    value_dps: float
    missing_reason: str = ""


@dataclass(frozen=True)
class HeadingResult:
    """Initial azimuth: heading (deg, [0, 360), clockwise from true north) of the turntable x axis at yaw 0.

    sigma_deg is the method's 1-sigma uncertainty (None when it cannot say); sigma_kind names how it was
    obtained. per_lap_heading_deg has NaN for laps that gave no estimate. heading_after_lap_deg and
    sigma_after_lap_deg, where a method gives them, are its estimate from laps 0..k (the stop rule's view).
    """

    method: str
    heading_deg: float
    sigma_deg: float | None
    sigma_kind: str
    latitude_deg: float
    laps_total: int
    laps_used: int
    per_lap_heading_deg: tuple[float, ...]
    positions: tuple[PositionReport, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    heading_after_lap_deg: tuple[float, ...] = ()
    sigma_after_lap_deg: tuple[float, ...] = ()
    check: "ModelCheck | None" = None

    @property
    def quality(self) -> str:
        """The model check's verdict (ok, degraded, rejected), "unchecked" before model_check.apply_check."""
        return "unchecked" if self.check is None else self.check.quality.value

    @property
    def quality_reasons(self) -> tuple[str, ...]:
        return () if self.check is None else self.check.reasons

    @property
    def usable(self) -> bool:
        """A heading that may be used: checked, not rejected, finite, with a positive sigma."""
        return (self.check is not None and self.quality != "rejected" and math.isfinite(self.heading_deg)
                and self.sigma_deg is not None and math.isfinite(self.sigma_deg) and self.sigma_deg > 0)

    @property
    def positions_missing(self) -> tuple[PositionReport, ...]:
        return tuple(p for p in self.positions if p.missing_reason)

    def to_dict(self) -> dict:
        """JSON-ready dict; NaN becomes None."""
        return {
            "format_version": RESULT_FORMAT_VERSION,
            "method": self.method,
            "heading_deg": finite_or_none(self.heading_deg),
            "sigma_deg": finite_or_none(self.sigma_deg),
            "sigma_kind": self.sigma_kind,
            "quality": self.quality,
            "quality_reasons": list(self.quality_reasons),
            "model_check": None if self.check is None else self.check.to_dict(),
            "latitude_deg": self.latitude_deg,
            "laps": self.laps_used,
            "laps_total": self.laps_total,
            "per_lap_heading_deg": [finite_or_none(v) for v in self.per_lap_heading_deg],
            "positions_used": sum(1 for p in self.positions if not p.missing_reason),
            "positions_missing": [
                {"lap": p.lap, "position": p.position, "yaw_deg": p.yaw_deg, "reason": p.missing_reason}
                for p in self.positions_missing
            ],
            "position_values_dps": [
                {"lap": p.lap, "position": p.position, "yaw_deg": p.yaw_deg, "value_dps": finite_or_none(p.value_dps)}
                for p in self.positions
            ],
            "notes": list(self.notes),
            "heading_after_lap_deg": [finite_or_none(v) for v in self.heading_after_lap_deg],
            "sigma_after_lap_deg": [finite_or_none(v) for v in self.sigma_after_lap_deg],
        }


def finite_or_none(v):
    """A JSON-ready number: None for None, NaN or infinity, else the float."""
    if v is None:
        return None
    v = float(v)
    return None if math.isnan(v) or math.isinf(v) else v
