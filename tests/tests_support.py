"""Paths and helpers shared by tests (importable because pytest puts tests/ on sys.path)."""

from pathlib import Path

DATA = Path(__file__).resolve().parent / "data"
GOLDEN = DATA / "golden-recording"


class Terminal:
    """A stand-in for stderr on a terminal: says it is a tty and keeps what is written."""

    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, s):
        self.text += s

    def flush(self):
        pass
