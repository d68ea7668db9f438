"""Whether the yaw stage's open-loop position is known, kept beside the recordings (`stage.json`).

The heading we inject is the heading of the turntable's yaw-0 mark (minus the mount offset), so while the
yaw stage's position is unknown the service injects nothing, starts no alignment and says why. It
becomes unknown when a run was cut short while the turntable moved (crash, power cut: the steps made
are lost), when a stage slipped (closure or lap-start tilt check), and, on the Pi, before the first
homing ever. It becomes known again by homing: the operator's confirmation that the stage sits at its
mark (MAV_CMD_NORTH_FINDER_HOMED from an allowed ground station, or `north-finder home --at-mark` while
the service is stopped). Format `north-finder-stage`, version 1, replaced atomically.
"""

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from companion.atomic_file import write_text_atomic
from companion.exceptions import RecordingFormatError

STAGE_FILE = "stage.json"
STAGE_FORMAT = "north-finder-stage"
STAGE_VERSION = 1


@dataclass(frozen=True)
class StageState:
    yaw_known: bool
    reason: str
    updated_wall_s: float

    @staticmethod
    def known(how: str) -> "StageState":
        return StageState(True, how, time.time())

    @staticmethod
    def unknown(why: str) -> "StageState":
        return StageState(False, why, time.time())


def read_stage_state(recordings_dir, default: StageState) -> StageState:
    """The stored state, or `default` when there is none yet."""
    path = Path(recordings_dir) / STAGE_FILE
    if not path.exists():
        return default
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        if d.get("format") != STAGE_FORMAT or d.get("version") != STAGE_VERSION:
            raise ValueError(f"format {d.get('format')!r} version {d.get('version')!r}, want {STAGE_FORMAT} {STAGE_VERSION}")
        return StageState(bool(d["yaw_known"]), str(d["reason"]), float(d["updated_wall_s"]))
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
        raise RecordingFormatError(f"{path}: not a stage state file ({exc})") from None


def write_stage_state(recordings_dir, state: StageState) -> None:
    Path(recordings_dir).mkdir(parents=True, exist_ok=True)
    write_text_atomic(Path(recordings_dir) / STAGE_FILE,
                      json.dumps({"format": STAGE_FORMAT, "version": STAGE_VERSION, **asdict(state)}, indent=1) + "\n")


class StageKeeper:
    """The service's view of the yaw stage: the stored state, changes persisted and announced."""

    def __init__(self, recordings_dir, rig_kind: str, say):
        """say(severity, text): STATUSTEXT and event."""
        self.recordings_dir = Path(recordings_dir)
        self.say = say
        default = StageState.unknown("never homed") if rig_kind == "pi" else StageState.known("the simulated stage starts at its mark")
        try:
            self.state = read_stage_state(self.recordings_dir, default)
        except RecordingFormatError as exc:
            self.state = StageState.unknown(f"stage state unreadable: {exc}")

    @property
    def known(self) -> bool:
        return self.state.yaw_known

    def refusal(self) -> str:
        return "" if self.known else f"yaw stage position unknown ({self.state.reason}): home it"

    def lost(self, why: str) -> None:
        self.state = StageState.unknown(why)
        write_stage_state(self.recordings_dir, self.state)
        self.say(3, "NF: yaw stage position unknown: home it")
        self.say(3, f"NF: {why}"[:50])

    def homed(self, how: str) -> None:
        self.state = StageState.known(how)
        write_stage_state(self.recordings_dir, self.state)
        self.say(5, "NF: yaw stage homed")
