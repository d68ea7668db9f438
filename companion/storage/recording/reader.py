"""Validating reader of recording formats v1 and v2, streaming: the samples are read once, in bounded blocks,
and handed on dwell by dwell.

Every error names the file and, for samples, the line and column. A truncated last line (no line end,
as a crash during a write leaves it) is dropped with a warning, and so is a last position cut short by
that crash; a partial lap loads and is reported. Memory is bounded whatever the input: a block of at
most READ_BLOCK_BYTES of (decompressed) text, the dwell being assembled (at most MAX_DWELL_SAMPLES
rows) and one small record per dwell; a line longer than MAX_LINE_BYTES, a dwell or a recording over
its limit is refused where it happens (schema.py holds the limits).
"""

import io
import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import yaml

from companion.domain.exceptions import RecordingFormatError
from companion.domain.dwell import Dwell
from companion.storage.recording.schema import (
    COLUMNS,
    FORMAT_VERSION,
    MAX_DWELL_SAMPLES,
    MAX_GYRO_COUNT,
    MAX_INDEX,
    MAX_LINE_BYTES,
    MAX_METADATA_BYTES,
    MAX_POSITIONS,
    META_FILE,
    RESTARTS_FILE,
    SAMPLES_FILE,
    SAMPLES_FILE_GZ,
    ColumnLayout,
    RecordingMeta,
    columns_for,
    index_out_of_range,
)
from companion.domain.ports import ImuBlock
from companion.domain.yaml_fields import safe_load_unique, yaml_error_text

READ_BLOCK_BYTES = 1 << 20
"""Text parsed at a time. np.loadtxt holds a block about five times over while it parses (its tokenizer
keeps 4-byte characters), so 4 MiB blocks cost some 20 MB at the peak for no speed: 1 MiB parses as fast
(docs/benchmarks.md)."""
_SAMPLE_RATE_TOLERANCE = 0.05
_COMPLETE_DWELL_FRACTION = 0.9


@dataclass(frozen=True, eq=False)
class Recording:
    """A validated recording held in memory: metadata, the sample columns as arrays, the reader's warnings.
    For tests and small tools; the commands and the service stream (`open_recording`)."""

    directory: Path
    meta: RecordingMeta
    t_s: np.ndarray
    lap: np.ndarray
    position: np.ndarray
    yaw_deg: np.ndarray
    gyro_dps: np.ndarray
    accel_mps2: np.ndarray
    temp_c: np.ndarray
    warnings: tuple[str, ...]
    restarts_after_s: tuple[float, ...] = ()
    table_rate_dps: np.ndarray | None = None
    array_gyro_dps: np.ndarray | None = None
    array_temp_c: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        return int(self.t_s.shape[0])

    def dwells(self) -> list[Dwell]:
        """The dwells in recorded order (rows of one (lap, position) are contiguous); a turning segment
        (v2, table_rate_dps != 0) with its per-row yaw as yaw_track_deg, an array's chips in its block."""
        out = []
        for a, b in _runs(self.lap, self.position):
            turning = self.table_rate_dps is not None and self.table_rate_dps[a] != 0.0
            block = ImuBlock(self.t_s[a:b], self.gyro_dps[a:b], self.accel_mps2[a:b], self.temp_c[a:b],
                             None if self.array_gyro_dps is None else self.array_gyro_dps[a:b],
                             None if self.array_temp_c is None else self.array_temp_c[a:b])
            out.append(Dwell(int(self.lap[a]), int(self.position[a]), float(self.yaw_deg[a]), block,
                             self.yaw_deg[a:b] if turning else None))
        return out

    def positions_per_lap_recorded(self) -> dict[int, int]:
        counts: dict[int, int] = {}
        for start, _ in _runs(self.lap, self.position):
            counts[int(self.lap[start])] = counts.get(int(self.lap[start]), 0) + 1
        return counts


@dataclass(frozen=True, eq=False)
class RecordingSource:
    """A recording directory whose metadata is read and checked; its samples are read by `dwells()`."""

    directory: Path
    meta: RecordingMeta
    samples_path: Path
    restarts_after_s: tuple[float, ...]

    def dwells(self, on_progress: Callable[[float], None] | None = None) -> "DwellReader":
        """A one-pass reader of the validated dwells; on_progress(fraction of the file read) per block."""
        return DwellReader(self.samples_path, self.meta, on_progress)


def open_recording(directory) -> RecordingSource:
    """Read and check a recording's metadata and find its samples; raise RecordingFormatError naming what and where."""
    directory = Path(directory)
    if not directory.is_dir():
        raise RecordingFormatError(f"{directory}: not a directory (a recording is a directory with {META_FILE})")
    meta = _read_meta(directory / META_FILE)
    plain, packed = directory / SAMPLES_FILE, directory / SAMPLES_FILE_GZ
    if plain.is_file() and packed.is_file():
        raise RecordingFormatError(f"{directory}: both {SAMPLES_FILE} and {SAMPLES_FILE_GZ} exist; keep one")
    if not (plain.is_file() or packed.is_file()):
        raise RecordingFormatError(f"{directory}: no {SAMPLES_FILE} or {SAMPLES_FILE_GZ}")
    return RecordingSource(directory, meta, plain if plain.is_file() else packed, _read_restarts(directory / RESTARTS_FILE))


def read_recording(directory) -> Recording:
    """Read and validate a recording directory into memory (one pass of the same streaming reader)."""
    src = open_recording(directory)
    reader = src.dwells()
    dwells = list(reader)
    cols = _concat_columns(dwells, reader.table_rate_dps)
    return Recording(directory=src.directory, meta=src.meta, **cols, warnings=tuple(reader.warnings), restarts_after_s=src.restarts_after_s)


def open_samples_file(path, on_progress: Callable[[float], None] | None = None) -> "DwellReader":
    """A samples.csv[.gz] on its own (e.g. an Allan record from another tool): a one-pass reader of its dwells."""
    path = Path(path)
    if not path.is_file():
        raise RecordingFormatError(f"{path}: no such file")
    return DwellReader(path, None, on_progress)


class DwellReader:
    """Iterates once over the validated dwells of one samples file (plain or gzip), block by block.

    After the iteration: `warnings` (cut last line or position, early end of a gzip stream, partial
    laps), `n_samples`, `positions_per_lap_recorded`; during and after it `table_rate_dps`, each segment's
    (lap, position) -> its table_rate_dps (v2; 0.0 for a still dwell and for every dwell of v1). Checks that need the whole file (the sample rate
    against the metadata: the median of the dwells' own median spacings) raise at the end of the
    iteration."""

    def __init__(self, path: Path, meta: RecordingMeta | None, on_progress: Callable[[float], None] | None):
        self.path, self.meta, self.on_progress = Path(path), meta, on_progress
        self.warnings: list[str] = []
        self.n_samples = 0
        self.positions_per_lap_recorded: dict[int, int] = {}
        self.table_rate_dps: dict[tuple[int, int], float] = {}
        self._used = False

    def __iter__(self) -> Iterator[Dwell]:
        if self._used:
            raise RuntimeError(f"{self.path}: a DwellReader reads its file once; open it again")
        self._used = True
        state = _ParseState(self.path, self.meta, self.table_rate_dps)
        truncated = False
        for first_line, block, n_lines, cut in _line_blocks(self.path, self.warnings, self.on_progress, state):
            truncated = truncated or cut
            for dwell in state.feed(block, first_line, n_lines):
                yield self._counted(dwell)
        last = state.finish()
        if last is not None and not (truncated and self.meta is not None and self._cut_short(last, self.meta)):
            yield self._counted(last)
        elif last is not None:
            self.table_rate_dps.pop((last.lap, last.position), None)
        state.check_sample_rate()
        if self.meta is not None:
            for lap, n in self.positions_per_lap_recorded.items():
                if n < self.meta.positions_per_lap:
                    self.warnings.append(f"lap {lap} is partial: {n} of {self.meta.positions_per_lap} positions recorded")

    def _counted(self, d: Dwell) -> Dwell:
        self.n_samples += d.n_samples
        self.positions_per_lap_recorded[d.lap] = self.positions_per_lap_recorded.get(d.lap, 0) + 1
        return d

    def _cut_short(self, d: Dwell, meta: RecordingMeta) -> bool:
        expected = meta.dwell_s * meta.sample_rate_hz
        if d.n_samples >= _COMPLETE_DWELL_FRACTION * expected:
            return False
        self.warnings.append(
            f"{self.path}: last position (lap {d.lap} position {d.position}) was cut short by a crash "
            f"({d.n_samples} of about {expected:.0f} samples): dropped"
        )
        return True


class _ParseState:
    """What the checks carry from one block to the next: the previous time, the dwell being assembled
    (its key, yaw, first line and row pieces), the keys seen, the dwells' median spacings."""

    def __init__(self, path: Path, meta: RecordingMeta | None, rates: dict[tuple[int, int], float]):
        self.path, self.meta = path, meta
        self.columns: tuple[str, ...] = meta.columns if meta is not None else COLUMNS
        self.layout = ColumnLayout(self.columns)
        self.rates = rates
        self.rate = 0.0
        self.max_position = meta.positions_per_lap if meta is not None else np.inf
        self.prev_t: float | None = None
        self.key: tuple[int, int] | None = None
        self.yaw = 0.0
        self.start_line = 0
        self.pieces: list[np.ndarray] = []
        self.rows = 0
        self.seen: set[tuple[int, int]] = set()
        self.spacings_s: list[float] = []

    def set_header(self, header: str) -> None:
        """Check the header line: exactly the metadata's columns, or without metadata (a samples file on
        its own) v1's or those of a v2 file of 1..MAX_GYRO_COUNT chips."""
        if self.meta is None:
            names = tuple(c.strip() for c in header.split(","))
            for g in range(1, MAX_GYRO_COUNT + 1):
                if names == columns_for(FORMAT_VERSION, g):
                    self.columns = names
                    self.layout = ColumnLayout(names)
                    return
        _check_header(self.path, header, self.columns)

    def feed(self, block: bytes, first_line: int, n_lines: int) -> list[Dwell]:
        """Parse and check one block of n_lines whole lines starting at line first_line; the dwells it
        completes. Of several errors the first in the file is raised (for a line, in the order of the
        checks), so where the blocks are cut never changes the message."""
        v, bad_line = _parse_block(self.path, block, first_line, n_lines, self.columns)
        value_error = self._first_value_error(v, first_line)
        done = self._take_runs(v[: value_error[0]] if value_error else v, first_line)
        if value_error:
            raise RecordingFormatError(value_error[1])
        if bad_line:
            raise bad_line
        if v.shape[0]:
            self.prev_t = float(v[-1, 0])
        return done

    def _take_runs(self, v: np.ndarray, first_line: int) -> list[Dwell]:
        done = []
        lap, pos = v[:, 1].astype(np.int64), v[:, 2].astype(np.int64)
        for start, stop in _runs(lap, pos):
            key = (int(lap[start]), int(pos[start]))
            line = first_line + start
            if key != self.key:
                if self.key is not None:
                    done.append(self._close())
                if key in self.seen:
                    raise RecordingFormatError(f"{self.path}: line {line}: lap {key[0]} position {key[1]} appears again (rows of one position must be contiguous)")
                if len(self.seen) >= MAX_POSITIONS:
                    raise RecordingFormatError(f"{self.path}: line {line}: more than {MAX_POSITIONS} positions (the most one recording may hold)")
                self.seen.add(key)
                self.key, self.yaw, self.start_line = key, float(v[start, 3]), line
                self.rate = float(v[start, self.layout.rate]) if self.layout.rate is not None else 0.0
                self.last_yaw = self.yaw
            self._check_yaw(v[start:stop], key, line)
            if self.rows + stop - start > MAX_DWELL_SAMPLES:
                raise RecordingFormatError(
                    f"{self.path}: line {line + MAX_DWELL_SAMPLES - self.rows}: lap {key[0]} position {key[1]} has more than {MAX_DWELL_SAMPLES} "
                    "samples (the most one dwell may hold)"
                )
            self.rows += stop - start
            self.pieces.append(v[start:stop])
        return done

    def _check_yaw(self, rows: np.ndarray, key: tuple[int, int], line: int) -> None:
        """A still dwell (table rate 0) keeps one yaw; a turning segment keeps one table rate and its yaw
        never steps against the rate's sign (the step count moves one way within a segment)."""
        if self.layout.rate is not None:
            changed = rows[:, self.layout.rate] != self.rate
            if changed.any():
                raise RecordingFormatError(f"{self.path}: line {line + int(np.argmax(changed))}, column table_rate_dps: the table rate changes "
                                           f"within lap {key[0]} position {key[1]}")
        yaw = rows[:, 3]
        if self.rate == 0.0:
            changed = yaw != self.yaw
            if changed.any():
                raise RecordingFormatError(f"{self.path}: line {line + int(np.argmax(changed))}, column yaw_deg: yaw changes within lap {key[0]} position {key[1]}"
                                           + (" (a still dwell: table_rate_dps 0)" if self.layout.rate is not None else ""))
            return
        steps = np.diff(np.concatenate([[self.last_yaw], yaw])) * np.sign(self.rate)
        back = steps < 0
        if back.any():
            raise RecordingFormatError(f"{self.path}: line {line + int(np.argmax(back))}, column yaw_deg: yaw moves against table_rate_dps "
                                       f"{self.rate:g} within lap {key[0]} position {key[1]}")
        self.last_yaw = float(yaw[-1])

    def finish(self) -> Dwell | None:
        return self._close() if self.key is not None else None

    def check_sample_rate(self) -> None:
        if not self.spacings_s or self.meta is None:
            return
        measured = float(np.median(self.spacings_s))
        if not math.isclose(measured, 1.0 / self.meta.sample_rate_hz, rel_tol=_SAMPLE_RATE_TOLERANCE):
            raise RecordingFormatError(
                f"{self.path}: samples are {1.0 / measured:.4g} Hz apart but {META_FILE} says sample_rate_hz {self.meta.sample_rate_hz:g} "
                "(inconsistent metadata)"
            )

    def _close(self) -> Dwell:
        rows = self.pieces[0] if len(self.pieces) == 1 else np.concatenate(self.pieces)
        self.pieces, self.rows = [], 0
        assert self.key is not None  # _close runs only on an open dwell
        lap, position = self.key
        self.key = None
        d = self._dwell(lap, position, rows)
        self.rates[(lap, position)] = self.rate
        if d.n_samples >= 2:
            self.spacings_s.append(d.sample_interval_s)
        return d

    def _dwell(self, lap: int, position: int, rows: np.ndarray) -> Dwell:
        """The Dwell of one segment's rows: chip 0 in gyro_dps/temp_c, an array's chips (G > 1) in
        array_gyro_dps/array_temp_c, the per-row yaw as yaw_track_deg for a turning segment."""
        L = self.layout
        gyro, temp = rows[:, L.gyro:L.gyro + 3].copy(), rows[:, L.temp].copy()
        array_gyro = array_temp = None
        if L.gyro_count > 1:
            array_gyro = np.empty((rows.shape[0], L.gyro_count, 3))
            array_temp = np.empty((rows.shape[0], L.gyro_count))
            array_gyro[:, 0], array_temp[:, 0] = gyro, temp
            for k in range(1, L.gyro_count):
                c = L.chip_gyro(k)
                array_gyro[:, k] = rows[:, c:c + 3]
                array_temp[:, k] = rows[:, c + 3]
        block = ImuBlock(rows[:, 0].copy(), gyro, rows[:, L.accel:L.accel + 3].copy(), temp, array_gyro, array_temp)
        track = rows[:, 3].copy() if self.rate != 0.0 else None
        return Dwell(lap, position, self.yaw, block, track)

    def _first_value_error(self, v: np.ndarray, first_line: int) -> tuple[int, str] | None:
        """(row, message) of the first row that fails a value check, or None: finite, lap and position
        non-negative integers, position below positions_per_lap, time increasing."""
        path = self.path
        found: list[tuple[int, int, str]] = []
        bad = ~np.isfinite(v)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            found.append((int(row), 0, f"{path}: line {first_line + row}, column {self.columns[col]}: {float(v[row, col])!r} is not a finite number"))
        for order, (col, name) in enumerate(((1, "lap"), (2, "position")), start=1):
            c = v[:, col]
            wrong = index_out_of_range(c)
            if wrong.any():
                row = int(np.argmax(wrong))
                found.append((row, order, f"{path}: line {first_line + row}, column {name}: {float(c[row])!r} is not a non-negative integer "
                                          f"of at most {MAX_INDEX}"))
        over = np.isfinite(v[:, 2]) & (v[:, 2] >= self.max_position)
        if over.any():
            row = int(np.argmax(over))
            found.append((row, 3, f"{path}: line {first_line + row}, column position: {int(v[row, 2])} but positions_per_lap is "
                                  f"{self.max_position} in {META_FILE} (inconsistent metadata)"))
        t = v[:, 0]
        prev = np.concatenate([[self.prev_t], t[:-1]]) if self.prev_t is not None else t[:-1]
        later = t if self.prev_t is not None else t[1:]
        back = later <= prev
        if back.any():
            i = int(np.argmax(back))
            row = i if self.prev_t is not None else i + 1
            found.append((row, 4, f"{path}: line {first_line + row}, column t_s: time {float(t[row])!r} does not increase (previous {float(prev[i])!r})"))
        if not found:
            return None
        row, _, message = min(found)
        return row, message


def _line_blocks(path: Path, warnings: list[str], on_progress, state: _ParseState) -> Iterator[tuple[int, bytes, int, bool]]:
    """(first line number, whole lines, their number, cut) blocks of the body after a checked header; cut
    is True for the last block when the file ended inside a line or the compressed stream ended early."""
    total = max(path.stat().st_size, 1)
    source = _ByteBlocks(path)
    pending = b""
    line = 1
    header_done = False
    for data in source:
        buf = pending + data if pending else data
        if on_progress is not None:
            on_progress(min(source.bytes_in / total, 1.0))
        if not header_done:
            nl = buf.find(b"\n")
            if nl < 0:
                if len(buf) > MAX_LINE_BYTES:
                    raise RecordingFormatError(f"{path}: line 1: longer than {MAX_LINE_BYTES} bytes (expected the header line {','.join(state.columns)})")
                pending = buf
                continue
            if nl > MAX_LINE_BYTES:
                raise RecordingFormatError(f"{path}: line 1: longer than {MAX_LINE_BYTES} bytes (expected the header line {','.join(state.columns)})")
            state.set_header(_text(path, buf[:nl].rstrip(b"\r"), 1))
            header_done, line, buf = True, 2, buf[nl + 1:]
        cut = buf.rfind(b"\n") + 1
        pending = buf[cut:]
        long_at = _first_long_line(buf[:cut]) if cut else None
        if long_at is not None:
            # the lines before it first, so that an earlier error in them is the one reported, whatever the block
            before = buf[:long_at[0]]
            if before:
                yield line, before, long_at[1], False
            raise RecordingFormatError(f"{path}: line {line + long_at[1]}: longer than {MAX_LINE_BYTES} bytes "
                                       "(docs/recording-format.md: a samples line is at most that)")
        if len(pending) > MAX_LINE_BYTES:
            at = line + buf.count(b"\n", 0, cut)
            raise RecordingFormatError(f"{path}: line {at}: longer than {MAX_LINE_BYTES} bytes (docs/recording-format.md: a samples line is at most that)")
        if cut:
            whole = buf[:cut]
            n_lines = whole.count(b"\n")
            yield line, whole, n_lines, False
            line += n_lines
    if source.truncated:
        warnings.append(f"{path}: compressed stream ends early (crash during write); reading what it holds")
    if not header_done:
        if not pending:
            raise RecordingFormatError(f"{path}: empty file (expected the header line {','.join(state.columns)})")
        state.set_header(_text(path, pending.rstrip(b"\r"), 1))
        return
    if pending:
        warnings.append(f"{path}: line {line} has no line end: a write cut short, dropped")
    if pending or source.truncated:
        yield line, b"", 0, True


def _first_long_line(whole: bytes) -> tuple[int, int] | None:
    """(byte offset, index) of the first line of `whole` (complete lines, each ending in a line end)
    longer than MAX_LINE_BYTES without its line end, or None; one numpy pass over the line ends."""
    ends = np.flatnonzero(np.frombuffer(whole, dtype=np.uint8) == 10)
    lengths = np.diff(ends, prepend=-1) - 1
    over = np.flatnonzero(lengths > MAX_LINE_BYTES)
    if not over.size:
        return None
    i = int(over[0])
    return (int(ends[i - 1]) + 1 if i else 0), i


class _ByteBlocks:
    """The file's bytes (decompressed for .gz, every gzip member in turn) in blocks of at most
    READ_BLOCK_BYTES; `truncated` once a gzip stream ended inside a member; `bytes_in` read so far."""

    def __init__(self, path: Path):
        self.path = path
        self.truncated = False
        self.bytes_in = 0

    def __iter__(self) -> Iterator[bytes]:
        try:
            with open(self.path, "rb") as f:
                yield from (self._gunzip(f) if self.path.suffix == ".gz" else self._plain(f))
        except OSError as exc:
            raise RecordingFormatError(f"{self.path}: unreadable: {exc.strerror or exc}") from None

    def _plain(self, f) -> Iterator[bytes]:
        while data := f.read(READ_BLOCK_BYTES):
            self.bytes_in += len(data)
            yield data

    def _gunzip(self, f) -> Iterator[bytes]:
        d = zlib.decompressobj(16 + zlib.MAX_WBITS)
        members_done = 0
        in_member = False
        data = b""
        while True:
            if not data:
                data = f.read(READ_BLOCK_BYTES)
                self.bytes_in += len(data)
                if not data:
                    self.truncated = in_member
                    return
            try:
                out = d.decompress(data, READ_BLOCK_BYTES)
            except zlib.error as exc:
                if members_done:
                    self.truncated = True
                    return
                raise RecordingFormatError(f"{self.path}: not a readable gzip stream: {exc}") from None
            in_member = True
            if out:
                yield out
            if d.eof:
                members_done += 1
                in_member = False
                data = d.unused_data
                d = zlib.decompressobj(16 + zlib.MAX_WBITS)
            else:
                data = d.unconsumed_tail


def _read_restarts(path: Path) -> tuple[float, ...]:
    """restarts.jsonl: one {"after_t_s": t} per resumed run (samples after t come from a new power-up)."""
    if not path.exists():
        return ()
    out = []
    text = _small_text(path)
    lines = text.split("\n")
    for i, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
            t = float(d["after_t_s"])
        except (ValueError, TypeError, KeyError) as exc:
            if i == len(lines):
                break
            raise RecordingFormatError(f"{path}: line {i}: expected {{\"after_t_s\": <seconds>}}: {exc}") from None
        if not math.isfinite(t):
            raise RecordingFormatError(f"{path}: line {i}: after_t_s must be finite, got {t!r}")
        out.append(t)
    return tuple(out)


def _small_text(path: Path) -> str:
    """A metadata file's text, refused above MAX_METADATA_BYTES."""
    try:
        size = path.stat().st_size
        if size > MAX_METADATA_BYTES:
            raise RecordingFormatError(f"{path}: {size} bytes, above the limit {MAX_METADATA_BYTES} for this file")
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RecordingFormatError(f"{path}: unreadable: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise RecordingFormatError(f"{path}: not UTF-8 text (byte {exc.start})") from None


def _read_meta(path: Path) -> RecordingMeta:
    if not path.is_file():
        raise RecordingFormatError(f"{path}: missing (every recording has {META_FILE})")
    text = _small_text(path)
    try:
        d = safe_load_unique(text)
    except yaml.YAMLError as exc:
        raise RecordingFormatError(yaml_error_text(path, exc)) from None
    return RecordingMeta.from_yaml_dict(d, where=str(path))


def _check_header(path: Path, header: str, columns: tuple[str, ...]) -> None:
    names = [c.strip() for c in header.split(",")]
    if names == list(columns):
        return
    missing = [c for c in columns if c not in names]
    extra = [c for c in names if c not in columns]
    parts = []
    if missing:
        parts.append(f"missing column(s) {', '.join(missing)}")
    if extra:
        parts.append(f"unknown column(s) {', '.join(extra)}")
    if not parts:
        parts.append(f"columns out of order: expected {','.join(columns)}")
    raise RecordingFormatError(f"{path}: line 1: {'; '.join(parts)}")


def _text(path: Path, raw: bytes, first_line: int) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = first_line + raw[: exc.start].count(b"\n")
        raise RecordingFormatError(f"{path}: line {line}: not UTF-8 text") from None


def _parse_block(path: Path, block: bytes, first_line: int, n_lines: int,
                 columns: tuple[str, ...] = COLUMNS) -> tuple[np.ndarray, RecordingFormatError | None]:
    """The rows of a block of n_lines whole lines, and the error of its first bad line (None if none): the
    rows are then those before it. np.loadtxt parses (numpy's C parser; no pure-numpy parse we tried is
    faster, docs/benchmarks.md); it skips empty lines, so a row count short of the line count, a parse
    error or a wrong column count sends the block to the line-by-line search."""
    if not block:
        return np.empty((0, len(columns))), None
    if not block.startswith(b"\n"):
        try:
            values = np.loadtxt(io.BytesIO(block), delimiter=",", comments=None, ndmin=2, dtype=float, encoding="ascii")
            if values.shape == (n_lines, len(columns)):
                return values, None
        except (ValueError, UnicodeDecodeError):
            pass
    found = _first_bad_line(path, block, first_line, columns)
    if found is None:
        raise RecordingFormatError(f"{path}: lines {first_line}-{first_line + n_lines - 1}: could not parse the samples")
    index, error = found
    prefix = block[: _line_offset(block, index)]
    if not prefix:
        return np.empty((0, len(columns))), error
    rows, earlier = _parse_block(path, prefix, first_line, index, columns)
    return rows, earlier or error


def _line_offset(block: bytes, index: int) -> int:
    """Byte offset of line `index` (0-based) of a block."""
    at = 0
    for _ in range(index):
        at = block.index(b"\n", at) + 1
    return at


def _first_bad_line(path: Path, block: bytes, first_line: int, columns: tuple[str, ...]) -> tuple[int, RecordingFormatError] | None:
    """(index in the block, error) of the first line that np.loadtxt, the fast path's parser, does not read
    as one row of len(COLUMNS) numbers; None if every line reads. The parser decides which line is bad (so
    where the blocks are cut never changes the verdict: Python's float() alone would take "1_5" and refuse
    "\x1c1", np.loadtxt the other way round); the message then says why: an empty line, not UTF-8, the wrong
    number of fields, or the first field that is not a number."""
    for i, raw in enumerate(block.split(b"\n")[:-1]):
        if not raw or not _parses_as_row(raw, len(columns)):
            return i, _line_error(path, raw, first_line + i, columns)
    return None


def _parses_as_row(raw: bytes, n_columns: int) -> bool:
    try:
        values = np.loadtxt(io.BytesIO(raw + b"\n"), delimiter=",", comments=None, ndmin=2, dtype=float, encoding="ascii")
    except (ValueError, UnicodeDecodeError):
        return False
    return values.shape == (1, n_columns)


def _line_error(path: Path, raw: bytes, line: int, columns: tuple[str, ...]) -> RecordingFormatError:
    """Why one line that the parser refused is not a row of samples."""
    if not raw:
        return RecordingFormatError(f"{path}: line {line}: empty line")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return RecordingFormatError(f"{path}: line {line}: not UTF-8 text")
    fields = text.rstrip("\r").split(",")
    if len(fields) != len(columns):
        return RecordingFormatError(f"{path}: line {line}: expected {len(columns)} fields, got {len(fields)}")
    for name, field in zip(columns, fields):
        if not _parses_as_row(",".join([field] * len(columns)).encode("utf-8"), len(columns)):
            return RecordingFormatError(f"{path}: line {line}, column {name}: {field!r} is not a number")
    return RecordingFormatError(f"{path}: line {line}: not a row of {len(columns)} numbers")


def _concat_columns(dwells: list[Dwell], rates: dict[tuple[int, int], float]) -> dict:
    n = sum(d.n_samples for d in dwells)
    counts = [d.n_samples for d in dwells]
    turning = any(d.moving for d in dwells)
    array = bool(dwells) and dwells[0].block.array_gyro_dps is not None

    def col(get, shape):
        return np.concatenate([get(d) for d in dwells]) if dwells else np.empty(shape)

    return {
        "t_s": col(lambda d: d.t_s, (0,)),
        "lap": np.repeat(np.array([d.lap for d in dwells], dtype=np.int64), [d.n_samples for d in dwells]) if n else np.empty(0, np.int64),
        "position": np.repeat(np.array([d.position for d in dwells], dtype=np.int64), [d.n_samples for d in dwells]) if n else np.empty(0, np.int64),
        "gyro_dps": col(lambda d: d.gyro_dps, (0, 3)),
        "accel_mps2": col(lambda d: d.accel_mps2, (0, 3)),
        "temp_c": col(lambda d: d.temp_c, (0,)),
        "yaw_deg": col(lambda d: d.yaw_track_deg if d.moving else np.full(d.n_samples, d.yaw_deg), (0,)) if turning else
        (np.repeat(np.array([d.yaw_deg for d in dwells], dtype=float), counts) if n else np.empty(0)),
        "table_rate_dps": np.repeat(np.array([rates.get((d.lap, d.position), 0.0) for d in dwells], dtype=float), counts) if turning else None,
        "array_gyro_dps": col(lambda d: d.block.array_gyro_dps, (0, 1, 3)) if array else None,
        "array_temp_c": col(lambda d: d.block.array_temp_c, (0, 1)) if array else None,
    }


def _runs(lap: np.ndarray, position: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of each contiguous run of one (lap, position)."""
    n = lap.shape[0]
    if n == 0:
        return []
    change = np.flatnonzero((np.diff(lap) != 0) | (np.diff(position) != 0)) + 1
    edges = np.concatenate([[0], change, [n]])
    return list(zip(edges[:-1].tolist(), edges[1:].tolist()))
