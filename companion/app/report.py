"""Human-readable text of a HeadingResult for the terminal."""

import numpy as np

from companion.northfinding.circular import wrap_180
from companion.northfinding.heading_result import HeadingResult


def format_result(result: HeadingResult, truth_heading_deg: float | None = None) -> str:
    sigma = f" +- {result.sigma_deg:.2f} deg (1 sigma, {result.sigma_kind})" if result.sigma_deg is not None else " (no sigma: one lap)"
    lines = [f"heading {result.heading_deg:.2f} deg{sigma}  [method {result.method}]"]
    if truth_heading_deg is not None:
        lines.append(f"truth   {truth_heading_deg:.2f} deg (simulation), error {wrap_180(result.heading_deg - truth_heading_deg):+.2f} deg")
    used = sum(1 for p in result.positions if not p.missing_reason)
    lines.append(f"laps used {result.laps_used} of {result.laps_total}; positions used {used} of {len(result.positions)}")
    per_lap = ", ".join("--" if not np.isfinite(v) else f"{v:.1f}" for v in result.per_lap_heading_deg)
    lines.append(f"per-lap headings (deg): {per_lap}")
    missing = result.positions_missing
    if missing:
        lines.append(f"missing positions ({len(missing)}):")
        for p in missing[:10]:
            lines.append(f"  lap {p.lap} position {p.position} (yaw {p.yaw_deg:g}): {p.missing_reason}")
        if len(missing) > 10:
            lines.append(f"  ... and {len(missing) - 10} more (see --json)")
    lines.extend(f"note: {n}" for n in result.notes)
    return "\n".join(lines)
