"""The choices the code branches on, by name. Their MAVLink integers live in one place only, the codec
(companion/mavlink/commands.py); YAML, the CLI, recordings and journals carry the names."""

from enum import StrEnum


class Method(StrEnum):
    """The heading estimators (companion/northfinding/methods.py runs them)."""

    PAPER = "paper"
    """The reference paper's pipeline, equation by equation (needs the paper's schedule)."""
    KALMAN = "kalman"
    """Ours: the drift Kalman filter on dwell means (docs/estimator.md); the default."""


class DisturbancePolicy(StrEnum):
    """What a run does when the vehicle is armed or moves in the middle of it."""

    ABORT = "abort"
    PAUSE = "pause"
