"""Logs the simulated devices and ground station keep for tests: plain lists (tests compare and slice
them), trimmed to their most recent entries so that a 5-hour run does not hold every message or step."""

LOG_LIMIT = 4096
"""Entries a log keeps at least; it is cut back to this many once it holds twice as many (amortised O(1))."""


def append_recent(log: list, item, limit: int = LOG_LIMIT) -> None:
    log.append(item)
    if len(log) > 2 * limit:
        del log[:-limit]
