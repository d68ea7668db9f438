"""Durable file writes: temp file in the same directory, fsync, rename, fsync of the directory."""

import os
import tempfile
from pathlib import Path

PREVIOUS_SUFFIX = ".prev"


def previous_path(path) -> Path:
    """Where write_text_atomic(keep_previous=True) keeps the version it replaced."""
    path = Path(path)
    return path.with_name(path.name + PREVIOUS_SUFFIX)


def write_text_atomic(path, text: str, keep_previous: bool = False) -> None:
    """Replace `path` with `text` so that a crash leaves either the old or the new file, never a mix.
    keep_previous: the file being replaced is first kept (atomically too) as `<name>.prev`."""
    path = Path(path)
    if keep_previous and path.exists():
        write_text_atomic(previous_path(path), path.read_text(encoding="utf-8", errors="replace"))
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o644)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_directory(path.parent)


def fsync_directory(directory) -> None:
    """Make a rename or file creation in `directory` durable (no-op where directories cannot be opened)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
