"""Checking of the ground station's commands: every field range-checked before anything moves.

A start request (MAV_CMD_NORTH_FINDER_START in COMMAND_LONG) becomes a StartRequest or a Rejection
(a MAV_RESULT and the reason for the STATUSTEXT). 0 in a parameter means "the configured value";
NaN or infinity anywhere is refused, as are the reserved parameters 5-7 when not 0.
"""

import math
from dataclasses import dataclass

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
MAV_RESULT_IN_PROGRESS = 5
MAV_RESULT_CANCELLED = 6

METHOD_BY_CODE = {1: "kalman", 2: "paper"}
LAPS_RANGE = (1, 1000)
TARGET_SIGMA_RANGE_DEG = (0.05, 90.0)
TIME_LIMIT_RANGE_S = (60.0, 86400.0)


@dataclass(frozen=True)
class StartRequest:
    laps: int | None
    target_sigma_deg: float | None
    method: str | None
    time_limit_s: float | None
    source: str


@dataclass(frozen=True)
class Rejection:
    result: int
    reason: str


def parse_start(params: tuple[float, ...], source: str) -> StartRequest | Rejection:
    """params: COMMAND_LONG param1..param7."""
    if len(params) != 7:
        return Rejection(MAV_RESULT_DENIED, f"start: expected 7 parameters, got {len(params)}")
    for i, p in enumerate(params, start=1):
        if not isinstance(p, (int, float)) or not math.isfinite(p):
            return Rejection(MAV_RESULT_DENIED, f"start: param{i} is {p!r}, not a finite number")
    laps, target, method, limit, *reserved = params
    for i, p in enumerate(reserved, start=5):
        if p != 0:
            return Rejection(MAV_RESULT_DENIED, f"start: param{i} is reserved and must be 0, got {p:g}")
    out_laps = None
    if laps != 0:
        if laps != int(laps) or not LAPS_RANGE[0] <= laps <= LAPS_RANGE[1]:
            return Rejection(MAV_RESULT_DENIED, f"start: laps (param1) {laps:g} must be a whole number in {LAPS_RANGE[0]}..{LAPS_RANGE[1]} or 0")
        out_laps = int(laps)
    out_target = None
    if target != 0:
        if not TARGET_SIGMA_RANGE_DEG[0] <= target <= TARGET_SIGMA_RANGE_DEG[1]:
            return Rejection(MAV_RESULT_DENIED, f"start: target sigma (param2) {target:g} deg must be in {TARGET_SIGMA_RANGE_DEG[0]}..{TARGET_SIGMA_RANGE_DEG[1]} or 0")
        out_target = float(target)
    out_method = None
    if method != 0:
        if method not in METHOD_BY_CODE:
            return Rejection(MAV_RESULT_DENIED, f"start: method (param3) {method:g} must be 0, 1 (kalman) or 2 (paper)")
        out_method = METHOD_BY_CODE[int(method)]
    out_limit = None
    if limit != 0:
        if not TIME_LIMIT_RANGE_S[0] <= limit <= TIME_LIMIT_RANGE_S[1]:
            return Rejection(MAV_RESULT_DENIED, f"start: time limit (param4) {limit:g} s must be in {TIME_LIMIT_RANGE_S[0]:g}..{TIME_LIMIT_RANGE_S[1]:g} or 0")
        out_limit = float(limit)
    return StartRequest(out_laps, out_target, out_method, out_limit, source)
