"""Validated command-line values: argparse `type=` converters that refuse what a command cannot use.

Each converter raises argparse.ArgumentTypeError with the problem; argparse prefixes the flag
("argument --dwell: must be positive, got '0'") and `OneLineParser` turns that into one line and exit
status 2, so no bad flag value reaches the code behind it (where it used to end in a traceback, or an
out-of-memory for an absurd --sample-rate).
"""

import argparse
import math

from companion.domain.exceptions import NorthFinderError
from companion.northfinding.circular import wrap_360
from companion.northfinding.earth_rate import latitude_problem

HEADING_LIMIT_DEG = 360.0


class UsageError(NorthFinderError):
    """A flag is missing, unknown or has a value the command refuses (the message names the flag)."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage block) raised as UsageError for main()."""

    def error(self, message):
        raise UsageError(f"{message} (see {self.prog} --help)")


def number(*, min_value: float | None = None, max_value: float | None = None, positive: bool = False, unit: str = ""):
    """A finite float, optionally > 0 and within [min_value, max_value]."""
    suffix = f" {unit}" if unit else ""

    def convert(text: str) -> float:
        v = _float(text)
        if positive and not v > 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
        if min_value is not None and v < min_value:
            raise argparse.ArgumentTypeError(f"must be >= {min_value:g}{suffix}, got {text!r}")
        if max_value is not None and v > max_value:
            raise argparse.ArgumentTypeError(f"must be <= {max_value:g}{suffix}, got {text!r}")
        return v

    return convert


def whole_number(min_value: int, max_value: int):
    """An int within [min_value, max_value] (a count, a seed, a number of steps)."""

    def convert(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None  # argparse shows the message; int()/float()'s is noise
        if not min_value <= v <= max_value:
            raise argparse.ArgumentTypeError(f"must be a whole number in {min_value}..{max_value}, got {text!r}")
        return v

    return convert


def latitude_deg(text: str) -> float:
    """A site latitude by the one rule of earth_rate.latitude_problem."""
    v = _float(text)
    problem = latitude_problem(v)
    if problem is not None:
        raise argparse.ArgumentTypeError(problem)
    return v


def heading_deg(text: str) -> float:
    """A heading in [-360, 360] deg, returned in [0, 360)."""
    return wrap_360(number(min_value=-HEADING_LIMIT_DEG, max_value=HEADING_LIMIT_DEG, unit="deg")(text))


def path_text(text: str) -> str:
    """A path (or a profile name): not empty or blank, which the file functions would read as "." (the
    current directory), and without a NUL character, which no path can hold."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must be a path, got {text!r}")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"a path cannot hold a NUL character, got {text!r}")
    return text


def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None  # argparse shows the message; int()/float()'s is noise
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v
