"""The journal of the run in progress (format: companion/storage/recording/journal.py): the first entry at the
first dwell, then written at every dwell start, before the first move after a dwell (`moving`), after
every position, and when the run ends (done, failed, stopped)."""

from pathlib import Path
from typing import Callable

from companion.storage.recording.journal import JournalEntry, update_journal


class RunJournal:
    def __init__(self, directory: Path, first_entry: Callable[[], JournalEntry], entry: JournalEntry | None = None):
        """entry: the journal of a resumed run (None for a new run: first_entry() makes it at the first dwell)."""
        self.directory = Path(directory)
        self._first_entry = first_entry
        self.entry = entry

    @property
    def acquisition_s(self) -> float:
        return self.entry.acquisition_s if self.entry is not None else 0.0

    def write(self, **changes) -> None:
        if self.entry is not None:
            self.entry = update_journal(self.directory, self.entry, **changes)

    def at_dwell_start(self, turntable) -> None:
        """The turntable is still and where its indices say: the journal's resumable point."""
        if self.entry is None:
            self.entry = self._first_entry()
        self.write(yaw_index=turntable.yaw_index, roll_index=turntable.roll_index, pitch_index=turntable.pitch_index, moving=False)

    def before_move(self) -> None:
        if self.entry is not None and not self.entry.moving:
            self.write(moving=True)

    def close(self, state: str, reason: str, **changes) -> None:
        self.write(state=state, reason=reason, **changes)
