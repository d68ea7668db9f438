"""The homing figures of a stage with a home switch (read by the hardware and simulator settings, used by
procedure/homing.py)."""

from dataclasses import dataclass


@dataclass(frozen=True)
class HomingSpec:
    """offset_steps: from the switch's positive edge to the stage's mark; search_steps: the search's
    reach on each side; clearance_steps: the back-off before the fine approach; repeatability_sd_deg:
    the s.d. of the edge from one homing to the next (the switch's data sheet or a measurement), which
    enters the heading's sigma."""

    offset_steps: int
    search_steps: int
    clearance_steps: int = 24
    repeatability_sd_deg: float = 0.0

    def __post_init__(self):
        if int(self.offset_steps) != self.offset_steps:
            raise ValueError(f"offset_steps {self.offset_steps!r} must be a whole number of steps")
        if int(self.search_steps) != self.search_steps or self.search_steps < 1:
            raise ValueError(f"search_steps {self.search_steps!r} must be a whole number >= 1")
        if int(self.clearance_steps) != self.clearance_steps or self.clearance_steps < 1:
            raise ValueError(f"clearance_steps {self.clearance_steps!r} must be a whole number >= 1")
        if not self.repeatability_sd_deg >= 0.0 or self.repeatability_sd_deg == float("inf"):
            raise ValueError(f"repeatability_sd_deg {self.repeatability_sd_deg!r} must be finite and >= 0")
