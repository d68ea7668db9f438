"""The service's states and the transitions between them: one table, checked on every change.

The names are the NORTH_FINDER_STATE enum of our dialect (mavlink_defs/northfinder.xml), lower-cased;
their numbers come from the generated dialect, never copied. docs/service.md draws this table
(tests/service/test_states.py checks that the drawing and the table agree). States are `ServiceState`
members everywhere; no other module compares a state with a string.
"""

from enum import StrEnum


class ServiceState(StrEnum):
    """The service's state (NORTH_FINDER_STATE in the dialect, lower-cased)."""

    IDLE = "idle"
    LEVELING = "leveling"
    ACQUIRING = "acquiring"
    PAUSED = "paused"
    INJECTING = "injecting"
    FAILED = "failed"
    STAGE_UNKNOWN = "stage_unknown"
    HOMING = "homing"

    @property
    def warns(self) -> bool:
        """Its STATUSTEXT goes as a warning (the operator has something to do or to know)."""
        return self in (ServiceState.PAUSED, ServiceState.FAILED, ServiceState.STAGE_UNKNOWN)

    @property
    def dialect_name(self) -> str:
        """Its entry's name in the generated dialect's NORTH_FINDER_STATE enum."""
        return f"NORTH_FINDER_STATE_{self.value.upper()}"


_S = ServiceState

TRANSITIONS: dict[ServiceState, tuple[ServiceState, ...]] = {
    _S.IDLE: (_S.LEVELING, _S.ACQUIRING, _S.PAUSED, _S.FAILED, _S.STAGE_UNKNOWN, _S.HOMING),
    _S.LEVELING: (_S.ACQUIRING, _S.PAUSED, _S.FAILED, _S.STAGE_UNKNOWN),
    _S.ACQUIRING: (_S.PAUSED, _S.INJECTING, _S.IDLE, _S.FAILED, _S.STAGE_UNKNOWN),
    _S.PAUSED: (_S.LEVELING, _S.ACQUIRING, _S.IDLE, _S.INJECTING, _S.FAILED, _S.HOMING, _S.STAGE_UNKNOWN),
    _S.INJECTING: (_S.LEVELING, _S.ACQUIRING, _S.PAUSED, _S.FAILED, _S.STAGE_UNKNOWN),
    _S.FAILED: (_S.LEVELING, _S.ACQUIRING, _S.PAUSED, _S.STAGE_UNKNOWN, _S.HOMING),
    _S.STAGE_UNKNOWN: (_S.IDLE, _S.HOMING),
    _S.HOMING: (_S.LEVELING, _S.IDLE, _S.PAUSED, _S.STAGE_UNKNOWN),
}
WHY: dict[tuple[ServiceState, ServiceState], str] = {
    (_S.IDLE, _S.LEVELING): "start (command or automatic)",
    (_S.IDLE, _S.ACQUIRING): "resume a run cut short",
    (_S.LEVELING, _S.ACQUIRING): "first dwell",
    (_S.LEVELING, _S.PAUSED): "armed, moving or link lost",
    (_S.ACQUIRING, _S.PAUSED): "armed, moving or link lost",
    (_S.PAUSED, _S.LEVELING): "still again",
    (_S.PAUSED, _S.ACQUIRING): "still again",
    (_S.ACQUIRING, _S.INJECTING): "heading with sigma",
    (_S.ACQUIRING, _S.IDLE): "heading, NF_INJECT = 0",
    (_S.LEVELING, _S.FAILED): "abort, cancel, error",
    (_S.ACQUIRING, _S.FAILED): "abort, cancel, error",
    (_S.PAUSED, _S.FAILED): "abort, cancel, too long",
    (_S.IDLE, _S.PAUSED): "resume's stage move waits",
    (_S.INJECTING, _S.PAUSED): "resume's stage move waits",
    (_S.FAILED, _S.PAUSED): "resume's stage move waits",
    (_S.PAUSED, _S.IDLE): "still again",
    (_S.PAUSED, _S.INJECTING): "still again",
    (_S.IDLE, _S.FAILED): "start refused",
    (_S.INJECTING, _S.FAILED): "start refused",
    (_S.INJECTING, _S.LEVELING): "new start",
    (_S.INJECTING, _S.ACQUIRING): "resume",
    (_S.FAILED, _S.LEVELING): "new start",
    (_S.FAILED, _S.ACQUIRING): "resume",
    (_S.IDLE, _S.STAGE_UNKNOWN): "cut short mid-move",
    (_S.LEVELING, _S.STAGE_UNKNOWN): "stage slipped",
    (_S.ACQUIRING, _S.STAGE_UNKNOWN): "stage slipped",
    (_S.INJECTING, _S.STAGE_UNKNOWN): "stage lost",
    (_S.FAILED, _S.STAGE_UNKNOWN): "stage lost",
    (_S.STAGE_UNKNOWN, _S.IDLE): "homed by the operator",
    (_S.STAGE_UNKNOWN, _S.HOMING): "start or HOMED 2, with a switch",
    (_S.IDLE, _S.HOMING): "HOMED 2 on a known stage (nothing carried)",
    (_S.FAILED, _S.HOMING): "HOMED 2 on a known stage (nothing carried)",
    (_S.HOMING, _S.LEVELING): "switch found: the run goes on",
    (_S.HOMING, _S.IDLE): "switch found (HOMED 2)",
    (_S.HOMING, _S.PAUSED): "armed, moving or link lost",
    (_S.PAUSED, _S.HOMING): "still again",
    (_S.HOMING, _S.STAGE_UNKNOWN): "switch not found, abort",
    (_S.PAUSED, _S.STAGE_UNKNOWN): "abort while homing",
}


def check_transition(old: ServiceState, new: ServiceState) -> None:
    if new not in TRANSITIONS:
        raise ValueError(f"unknown service state {new!r}")
    if new != old and new not in TRANSITIONS[ServiceState(old)]:
        raise RuntimeError(f"service state {old} -> {new} is not in the transition table (companion/service/states.py)")


def mermaid() -> str:
    """The table as a mermaid state diagram (docs/service.md)."""
    lines = ["stateDiagram-v2", f"    [*] --> {_S.IDLE}", f"    [*] --> {_S.STAGE_UNKNOWN}: Pi, never homed"]
    for old, news in TRANSITIONS.items():
        for new in news:
            lines.append(f"    {old} --> {new}: {WHY[(old, new)]}")
    return "\n".join(lines)
