"""Where the shipped data lives: config/ and mavlink_defs/ of the source tree, or their copies in the wheel."""

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The companion package (this module lives in companion/domain/)."""


def _shipped(name: str) -> Path:
    for candidate in (_PACKAGE_DIR / "_shipped" / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"shipped directory {name}/ not found beside the companion package")


def shipped_config_dir() -> Path:
    return _shipped("config")


def shipped_mavlink_defs_dir() -> Path:
    return _shipped("mavlink_defs")
