"""The bad-input campaign (issue 27): thousands of mutated recordings, configs and flag sets, each run
in-process through the CLI's main(argv) with a watchdog, counting what must never happen.

Every case is one `north-finder` invocation on one generated input, with an expectation decided when
the input was generated (never from the answer):
- `error`: bad input the program must refuse: exit 2 and one line `north-finder: error: ...`
  (NaN/inf/text cells, a line over 1024 bytes, `version: 1.0`, a latitude of 90, a lap of 1e19, a key
  twice, missing files, YAML that does not parse, out-of-range or empty flag values, ...).
- `caught`: data a sensor fault corrupted, which the program must not answer `ok` from: 1e308 or
  beyond-full-scale gyro, accelerometer or temperature cells in a dwell, an accelerometer reading 0 or
  not 1 g, a stuck gyro, a gyro frozen part-way, a saturated, quantised or mostly-missing dwell. A
  `replay` (method kalman) may still answer ok when it left every corrupted dwell out (named in
  `positions_missing`); the paper's method, `analyze` and `allan` cannot leave a dwell out and must say
  rejected or degraded (or refuse, exit 2 or 3). An `ok` that used a corrupted dwell is a finding.
- `clean`: benign changes that keep the data's meaning (the samples gzipped, recording.yaml's keys
  reordered or in flow style, cells rewritten in exponent notation, a dwell dropped, the last line cut,
  a valid `simulate` flag set): exit 0 and quality ok; where the values are unchanged, exactly the
  base recording's heading. A refusal is a finding (a false alarm).
- `any`: fuzz with no known meaning (byte flips, truncations, duplicated, dropped or swapped lines,
  random cells and metadata bytes, configs with random keys set, deleted or added; and changes no data
  can reveal: gyro x and y sign-flipped, yaw shifted by 90 deg, a 1 % scale error, which look like a
  rotated mount or a unit's own tolerance: docs/reliability.md). Any exit status 0, 2 or 3 is right;
  only the rules below count.
For every case: a traceback (any exception out of main), a hang (the watchdog, --timeout s), a numpy
RuntimeWarning reaching the user, or an exit 2 that is not exactly one `north-finder: error:` line are
findings. A config error must name the file.

The cases are cheap. Two base recordings: format v1, 2 laps of 17 still positions, 4-s dwells at 10 Hz
(1360 samples); and format v2, a carousel of a 2-chip gyro array (3 laps of 2 turning legs at 10 rpm, 20 Hz,
900 samples), mutated in the same kinds by column name (a chip's own gyro and temperature columns too, and
v2's rules: the table rate and the yaw track within a leg), where `caught` is also met by the corrupted
chip left out of those legs and named. A v2 case runs `replay` (kalman) or `analyze`: the paper's method
and `allan` refuse a carousel recording by design. Configs are checked by `home --at-mark --config FILE --out DIR` (the typed loader, then one small
file). Case i is generated from seed + i alone, so `--first i --cases 1` reruns one case.

    python3 benchmarks/mutation_campaign.py --cases 10000 --seed 1 --json-out campaign.json

prints the counts per expectation and mutation kind, and every finding (kind, case, argv, what); exit 1
when anything was found. tests/test_mutation_campaign.py runs 50 cases in the default test line and
500 under `-m slow`; docs/reliability.md has the counts of the last 10^4 run.
"""

import argparse
import contextlib
import copy
import gzip
import io
import json
import random
import re
import shutil
import signal
import sys
import tempfile
import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import yaml  # noqa: E402

from companion.app.cli import main  # noqa: E402
from companion.domain.shipped import shipped_config_dir  # noqa: E402

BASE_ARGS = ["--profile", "tactical-mems", "--laps", "2", "--heading", "101.25", "--seed", "2", "--dwell", "4", "--sample-rate", "10"]
V2_BASE_ARGS = ["--profile", "tactical-mems", "--laps", "3", "--heading", "101.25", "--seed", "2", "--schedule", "carousel", "--rate-rpm", "10",
                "--sample-rate", "20", "--gyro-count", "2"]
V2_SHARE = 0.35
"""The fraction of recording cases mutated from the v2 (carousel, gyro array) base."""
FUZZ_FIELDS = ["nan", "inf", "-inf", "", "1e999", "x", "0x10", "--1", "1,2", "\xff", "-0", "9" * 40, "1e308", "-1e308", "0"]
BAD_VERSIONS = ["1.0", "3", "0", "true", '"1"', "2.5", "null", "[1]"]
CONFIGS = ("sim.yaml", "emulated.yaml", "pi.yaml", "sim-paper.yaml", "emulated-icm42688p-x4.yaml")


class CaseTimeout(BaseException):
    """Raised in the main thread by the watchdog (SIGALRM) when a case runs past its time."""


@dataclass
class Case:
    """One invocation: the mutation kind, the expectation, argv, and for `caught` the corrupted dwells
    (None: all of them); `same_heading`: a clean case whose values are unchanged."""

    kind: str
    expect: str
    argv: list[str]
    corrupted: frozenset | None = None
    same_heading: bool = False
    json_out: bool = True
    chip: int | None = None
    """Which chip of an array the corruption is in (None: shared columns, or one gyro): its being left out
    of the corrupted legs and named ("gyro chip K left out of N of M legs") also meets `caught`."""


@dataclass
class Outcome:
    status: int | None
    out: str
    err: str
    seconds: float
    exception: str = ""
    hung: bool = False
    runtime_warnings: list[str] = field(default_factory=list)


class Base:
    """A base recording's text, parsed once; mutated copies are written to the case directory. Columns
    are found by name (v1 and v2 differ); `chips`: the gyro chips' (x, y, temperature) columns."""

    def __init__(self, directory: Path, clean: dict | None = None):
        self.directory = directory
        self.meta = (directory / "recording.yaml").read_text()
        self.version = int(yaml.safe_load(self.meta)["version"])
        lines = (directory / "samples.csv").read_text().splitlines()
        self.header = lines[0]
        self.columns = self.header.split(",")
        self.col = {name: i for i, name in enumerate(self.columns)}
        self.rows = [line.split(",") for line in lines[1:]]
        self.dwells: dict[tuple[int, int], list[int]] = {}
        for i, r in enumerate(self.rows):
            self.dwells.setdefault((int(r[1]), int(r[2])), []).append(i)
        self.keys = sorted(self.dwells)
        self.chips = [(self.col["gx_dps"], self.col["gy_dps"], self.col["temp_c"])] + [
            (self.col[f"g{k}x_dps"], self.col[f"g{k}y_dps"], self.col[f"temp{k}_c"]) for k in range(1, 16) if f"g{k}x_dps" in self.col]
        self.clean = clean or {}

    @property
    def gx(self) -> int:
        return self.col["gx_dps"]

    @property
    def gy(self) -> int:
        return self.col["gy_dps"]

    @property
    def accel(self) -> tuple[int, int, int]:
        return self.col["ax_mps2"], self.col["ay_mps2"], self.col["az_mps2"]

    @property
    def temp(self) -> int:
        return self.col["temp_c"]

    def write(self, out: Path, rows=None, meta=None, samples_text: str | None = None, gz: bool = False) -> Path:
        out.mkdir(parents=True)
        (out / "recording.yaml").write_text(self.meta if meta is None else meta)
        text = samples_text if samples_text is not None else "\n".join([self.header] + [",".join(r) for r in (rows or self.rows)]) + "\n"
        if gz:
            (out / "samples.csv.gz").write_bytes(gzip.compress(text.encode("utf-8", "surrogateescape"), mtime=0))
        else:
            (out / "samples.csv").write_bytes(text.encode("utf-8", "surrogateescape"))
        return out


def make_base(work: Path, name: str = "base", args: list[str] = BASE_ARGS) -> Base:
    """A base recording with its clean replay (kalman) answer (Base.clean), which must be ok."""
    directory = work / name
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        if main(["simulate", *args, "--out", str(directory)]) != 0:
            raise SystemExit(f"the base recording {name} could not be simulated")
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        status = main(["replay", str(directory), "--json"])
    clean = json.loads(out.getvalue())
    if status != 0 or clean["quality"] != "ok":
        raise SystemExit(f"the base recording {name}'s replay is not ok: {status} {clean['quality']}")
    return Base(directory, clean)


def make_bases(work: Path) -> tuple[Base, Base]:
    """(v1 base, v2 base): still dwells of one gyro; a carousel of a 2-chip array."""
    return make_base(work, "base", BASE_ARGS), make_base(work, "base-v2", V2_BASE_ARGS)


def _tagged(kind: str, base: Base) -> str:
    """A case's kind, with ':v2' when it was made from the v2 base (the report counts the two apart)."""
    return kind if base.version == 1 else f"{kind}:v2"


def _rows(base: Base) -> list[list[str]]:
    return [list(r) for r in base.rows]


def _recording_command(rng: random.Random, rec: Path, work: Path, base: Base | None = None) -> list[str]:
    """replay (kalman or paper), allan or analyze of a recording, with --json; of a v2 (carousel) base,
    replay (kalman) or analyze only (the paper's method and allan refuse it by design)."""
    pick = rng.random()
    if base is not None and base.version == 2:
        pick = 0.0 if pick < 0.7 else 0.95
    if pick < 0.5:
        return ["replay", str(rec), "--json"]
    if pick < 0.7:
        return ["replay", str(rec), "--method", "paper", "--json"]
    if pick < 0.88:
        return ["allan", str(rec), "--no-plots", "--json"]
    return ["analyze", str(rec), "--no-plots", "--max-laps", "2", "--out", str(work / "analysis"), "--json"]


# --- corrupted data (expect "caught") --------------------------------------------------------------

def _caught(rng: random.Random, base: Base, work: Path) -> Case:
    rows = _rows(base)
    kinds = ["gyro_cell", "accel_cell", "accel_zero", "accel_scale_all", "accel_scale_dwell", "temp_cell", "gyro_stuck",
             "gyro_frozen_part_way", "gyro_saturated", "gyro_quantised", "dwell_dropouts"]
    kind = rng.choice(kinds)
    key = rng.choice(base.keys)
    idx = base.dwells[key]
    corrupted: frozenset | None = frozenset({key})
    chip = rng.randrange(len(base.chips))
    gx, gy, temp = base.chips[chip]
    accel = base.accel
    if kind == "gyro_cell":
        col = rng.choice([gx, gy])
        for i in rng.sample(idx, rng.randint(1, 3)):
            rows[i][col] = rng.choice(["1e308", "-1e308", "5000", "-4000.5", "1e30", "123456"])
    elif kind == "accel_cell":
        col = rng.choice(accel)
        for i in rng.sample(idx, rng.randint(1, 3)):
            rows[i][col] = rng.choice(["1e308", "-1e308", "1e6", "-200", "158", "1e30"])
    elif kind == "accel_zero":
        corrupted = None
        for r in rows:
            for c in accel:
                r[c] = "0"
    elif kind in ("accel_scale_all", "accel_scale_dwell"):
        s = rng.choice([rng.uniform(0.0, 0.6), rng.uniform(1.4, 3.0)])
        targets = range(len(rows)) if kind == "accel_scale_all" else idx
        corrupted = None if kind == "accel_scale_all" else corrupted
        for i in targets:
            for c in accel:
                rows[i][c] = f"{float(rows[i][c]) * s:.9g}"
    elif kind == "temp_cell":
        rows[rng.choice(idx)][temp] = rng.choice(["1e308", "-1e308", "1e5", "-300", "250"])
    elif kind == "gyro_stuck":
        # every leg of this chip: one gyro's recording cannot give a heading; an array's other chips can
        corrupted = None if len(base.chips) == 1 else frozenset(base.keys)
        vx, vy = f"{rng.uniform(-0.5, 0.5):.4f}", f"{rng.uniform(-0.5, 0.5):.4f}"
        axes = rng.choice([(gx,), (gy,), (gx, gy)])
        for r in rows:
            if gx in axes:
                r[gx] = vx
            if gy in axes:
                r[gy] = vy
    elif kind == "gyro_frozen_part_way":
        start = rng.randint(min(4, len(base.keys) - 2), len(base.keys) - 1)
        frozen = base.keys[start:]
        corrupted = frozenset(frozen)
        axes = rng.choice([(gx,), (gy,), (gx, gy)])
        first = base.dwells[frozen[0]][0]
        values = {c: rows[first][c] for c in axes}
        for k in frozen:
            for i in base.dwells[k]:
                for c in axes:
                    rows[i][c] = values[c]
    elif kind == "gyro_saturated":
        col = rng.choice([gx, gy])
        v = rng.choice(["250", "-250", "500", "-2000", "31.25"])
        start = rng.randint(0, len(idx) - 10)
        for i in idx[start:start + rng.randint(3, 10)]:
            rows[i][col] = v
    elif kind == "gyro_quantised":
        col = rng.choice([gx, gy])
        levels = [f"{v:.4f}" for v in (0.0, 0.5, -0.5)[: rng.randint(2, 3)]]
        for j, i in enumerate(idx):
            rows[i][col] = levels[j % len(levels)]
    else:  # dwell_dropouts: most of one dwell's samples missing, its first and last kept
        n = len(idx)
        keep = set(idx[:2]) | set(idx[-2:])
        removed = set(idx) - keep
        rows = [r for i, r in enumerate(rows) if i not in removed]
        assert n - len(keep) > n / 2
    rec = base.write(work / "rec", rows)
    chip_of = chip if len(base.chips) > 1 and kind not in ("accel_cell", "accel_zero", "accel_scale_all", "accel_scale_dwell", "dwell_dropouts") else None
    return Case(_tagged(kind, base), "caught", _recording_command(rng, rec, work, base), corrupted, chip=chip_of)


# --- bad input (expect "error") --------------------------------------------------------------------

def _error(rng: random.Random, base: Base, work: Path) -> Case:
    rows = _rows(base)
    meta = base.meta
    kinds = ["bad_cell", "long_line", "version", "format", "latitude", "lap_index", "duplicate_key", "unknown_key", "units",
             "time_backwards", "missing_file", "yaml_syntax", "position_beyond", "bad_flag"]
    if base.version == 2:
        kinds += ["table_rate_in_leg", "yaw_against_rate", "chip_column_missing"]
    kind = rng.choice(kinds)
    samples_text = None
    if kind == "bad_flag":
        return _bad_flag(rng, base, work)
    if kind == "bad_cell":
        i = rng.randrange(len(rows))
        rows[i][rng.randrange(len(base.columns))] = rng.choice(["nan", "inf", "-inf", "NaN", "x", "", "1e999", "0x1p3", "1,2"])
    elif kind == "long_line":
        i = rng.randrange(len(rows))
        rows[i][rng.choice([base.gx, base.accel[0], base.temp])] += "0" * rng.randint(1030, 200_000)
    elif kind == "version":
        meta = meta.replace(f"version: {base.version}\n", "version: " + rng.choice(BAD_VERSIONS) + "\n")
    elif kind == "format":
        meta = meta.replace("format: north-finder-recording", f"format: {rng.choice(['other', 'north-finder', '1', '[a]'])}")
    elif kind == "latitude":
        meta = meta.replace("latitude_deg: 35.26", f"latitude_deg: {rng.choice(['90', '-95', '.nan', '.inf', 'x', '1e308', '89.5'])}")
    elif kind == "lap_index":
        i = rng.randrange(len(rows))
        rows[i][rng.choice([1, 2])] = rng.choice(["1e19", "-1", "0.5", "2147483648", "x"])
    elif kind == "duplicate_key":
        meta = meta + rng.choice(["latitude_deg: 35.26\n", "dwell_s: 4.0\n", "format: north-finder-recording\n"])
    elif kind == "unknown_key":
        meta = meta + rng.choice(["latitude: 35\n", "extra: 1\n", "Dwell_s: 4\n"])
    elif kind == "units":
        meta = meta.replace("gyro: deg/s", f"gyro: {rng.choice(['rad/s', 'dps', ''])}")
    elif kind == "time_backwards":
        k = rng.choice(base.keys)
        i = rng.choice(base.dwells[k][1:])
        rows[i][0] = rows[i - 1][0]
    elif kind == "missing_file":
        rec = work / "rec"
        base.write(rec, rows, meta)
        which = rng.choice(["samples.csv", "recording.yaml", "both"])
        for name in (["samples.csv", "recording.yaml"] if which == "both" else [which]):
            (rec / name).unlink()
        return Case(_tagged(kind, base), "error", _recording_command(rng, rec, work, base))
    elif kind == "yaml_syntax":
        meta = meta + rng.choice(["units: [gyro\n", "a: b: c\n", "notes: \"x\n", "\tx: 1\n", "- 1\n"])
    elif kind == "table_rate_in_leg":  # v2: a leg's table rate is one figure for all its rows
        i = rng.choice(base.dwells[rng.choice(base.keys)][1:])
        rows[i][base.col["table_rate_dps"]] = rng.choice(["0", "1e308", "-59.97", "12.5"])
    elif kind == "yaw_against_rate":  # v2: within a leg the yaw track moves the way the table turns
        i = rng.choice(base.dwells[rng.choice(base.keys)][1:])
        rows[i][base.col["yaw_deg"]] = rng.choice(["-1e6", "1e6", "720.5"])
    elif kind == "chip_column_missing":  # v2: a gyro array's column dropped from the header and every row
        name = rng.choice([c for c in base.columns if c.startswith(("g1", "temp1"))])
        j = base.col[name]
        text = "\n".join([",".join(base.columns[:j] + base.columns[j + 1:])] + [",".join(r[:j] + r[j + 1:]) for r in rows]) + "\n"
        samples_text = text
    else:  # position_beyond positions_per_lap
        i = rng.randrange(len(rows))
        rows[i][2] = rng.choice(["17", "40", "1000"])
    rec = base.write(work / "rec", rows, meta, samples_text)
    return Case(_tagged(kind, base), "error", _recording_command(rng, rec, work, base))


SIM_VALID = {
    "--latitude": lambda r: f"{r.uniform(-80, 80):.2f}", "--dwell": lambda r: f"{r.uniform(1, 4):.2f}",
    "--sample-rate": lambda r: f"{r.uniform(5, 20):.1f}", "--gyro-count": lambda r: str(r.randint(1, 2)),
    "--base-tilt": lambda r: [f"{r.uniform(-2, 2):.2f}", f"{r.uniform(-2, 2):.2f}"],
    "--missed-step-probability": lambda r: "0", "--yaw-backlash-steps": lambda r: f"{r.uniform(0, 4):.1f}",
}
SIM_VALID_CAROUSEL = {
    "--rate-rpm": lambda r: f"{r.uniform(1, 14.7):.2f}", "--leg-turns": lambda r: f"{r.uniform(0.3, 1.0):.2f}",
    "--wrap-limit-turns": lambda r: f"{r.uniform(1.0, 3.0):.2f}", "--yaw-speed-ripple": lambda r: f"{r.uniform(0, 0.1):.3f}",
    "--gyro-count": lambda r: str(r.randint(1, 3)),
}
SIM_BAD = {
    "--laps": ["0", "-1", "x", "1.5", "1e9", "", "10001"], "--heading": ["nan", "inf", "361", "-1e300", "x", ""],
    "--seed": ["-1", "x", str(2**64), "1.5"], "--dwell": ["0", "-5", "nan", "inf", "x", ""], "--sample-rate": ["0", "-10", "1e9", "nan", "4001"],
    "--latitude": ["90", "95", "-89.5", "nan", "x"], "--gyro-count": ["0", "99", "x"], "--profile": ["no-such-profile", "", " "],
    "--missed-step-probability": ["2", "-1", "nan"], "--yaw-backlash-steps": ["-1", "65", "nan"], "--out": ["", " ", "a\0b"],
    "--rate-rpm": ["0", "-1", "15", "nan", "x"], "--leg-turns": ["0", "-1", "nan"], "--wrap-limit-turns": ["0", "-2", "inf"],
    "--yaw-speed-ripple": ["-0.1", "2", "nan"],
}
CAROUSEL_ONLY = ("--rate-rpm", "--leg-turns", "--wrap-limit-turns", "--yaw-speed-ripple")
OTHER_BAD = [
    ["replay", "{rec}", "--method", "bogus"], ["replay", ""], ["replay", "{rec}", "--accel-calibration", ""],
    ["replay", "{rec}", "--accel-calibration", "{work}/none.yaml"], ["analyze", "{rec}", "--max-laps", "0"],
    ["analyze", "{rec}", "--max-laps", "201"], ["analyze", "{rec}", "--reference-deg", "nan"], ["analyze", "{rec}", "--threshold-deg", "0"],
    ["analyze", "{rec}", "--threshold-deg", "inf"], ["allan", ""], ["allan", "{work}/nothing"], ["calibrate", "--step", "0"],
    ["calibrate", "--step", "100000"], ["calibrate", "--samples", "0"], ["calibrate", "--samples", "x"], ["run", "--laps", "0"],
    ["run", "--inject-for", "nan"], ["run", "--inject-for", "9e18"], ["run", "--config", ""], ["home", "--at-mark", "--out", ""],
    ["home", "--at-mark", "--config", "{work}/none.yaml", "--out", "{work}/runs"], ["bench", "--laps", "0"], ["bench", "--latitude", "95"],
    ["setup-autopilot", "--timeout", "-1"], ["no-such-command"], ["--log-level", "loud", "replay", "{rec}"], ["replay"], ["simulate"],
    ["replay", "{rec}", "--unknown-flag"], ["replay", "a\0b"], ["replay", "{work}/rec/samples.csv"],
]


def _bad_flag(rng: random.Random, base: Base, work: Path) -> Case:
    rec = base.write(work / "rec")
    if rng.random() < 0.5:
        argv = [a.replace("{rec}", str(rec)).replace("{work}", str(work)) for a in rng.choice(OTHER_BAD)]
        return Case("bad_flag:" + argv[0], "error", argv, json_out=False)
    argv, bad = _simulate_flags(rng, work, bad=True)
    return Case(f"bad_flag:simulate {bad}", "error", argv, json_out=False)


def _simulate_flags(rng: random.Random, work: Path, bad: bool) -> tuple[list[str], str]:
    """A simulate flag set, the paper's schedule (v1) or the carousel (v2), valid or with one bad value."""
    carousel = rng.random() < 0.35
    flags = {"--profile": rng.choice(["tactical-mems", "ideal", "datasheet-mpu9250", "icm42688p", "adis16470"]), "--laps": str(rng.randint(1, 2)),
             "--heading": f"{rng.uniform(-360, 360):.2f}", "--seed": str(rng.randint(0, 10**6)), "--out": str(work / "sim" / "rec"),
             "--sample-rate": "10"}
    valid = dict(SIM_VALID)
    if carousel:
        flags["--schedule"] = "carousel"
        valid = {k: v for k, v in valid.items() if k != "--dwell"} | SIM_VALID_CAROUSEL
    else:
        flags["--dwell"] = "2"
    for name in rng.sample(sorted(valid), rng.randint(0, 3)):
        flags[name] = valid[name](rng)
    if carousel and float(flags.get("--leg-turns", "1")) > float(flags.get("--wrap-limit-turns", "1")):
        flags["--wrap-limit-turns"] = flags.get("--leg-turns", "1")
    which = ""
    if bad:
        which = rng.choice([k for k in sorted(SIM_BAD) if carousel or k not in CAROUSEL_ONLY])
        flags[which] = rng.choice(SIM_BAD[which])
    argv = ["simulate"]
    for name, value in flags.items():
        argv += [name, *value] if isinstance(value, list) else [name, value]
    if rng.random() < 0.2:
        argv.append("--gzip")
    return argv, which


# --- benign (expect "clean") -----------------------------------------------------------------------

def _clean(rng: random.Random, base: Base, work: Path) -> Case:
    kinds = ["gzip", "meta_reordered", "meta_flow_style", "cells_exponent", "dwell_dropped", "last_line_cut", "simulate_valid"]
    kind = rng.choice(kinds)
    rows = _rows(base)
    meta = None
    gz = False
    same = True
    samples_text = None
    if kind == "simulate_valid":
        argv, _ = _simulate_flags(rng, work, bad=False)
        return Case(kind, "clean", argv, json_out=False)
    if kind == "gzip":
        gz = True
    elif kind in ("meta_reordered", "meta_flow_style"):
        d = yaml.safe_load(base.meta)
        items = list(d.items())
        rng.shuffle(items)
        meta = yaml.safe_dump(dict(items), sort_keys=False, default_flow_style=kind == "meta_flow_style", width=10**6)
    elif kind == "cells_exponent":
        cols = rng.sample([base.gx, base.gy, base.col["gz_dps"], *base.accel, base.temp], rng.randint(1, 4))
        for r in rows:
            for c in cols:
                r[c] = repr(float(r[c])) if rng.random() < 0.5 else f"{float(r[c]):.17e}"
    elif kind == "dwell_dropped":
        key = rng.choice(base.keys[1:-1])
        drop = set(base.dwells[key])
        rows = [r for i, r in enumerate(rows) if i not in drop]
        same = False
    else:  # last_line_cut: a write cut short mid-line (the reader drops it, and the cut last position)
        text = "\n".join([base.header] + [",".join(r) for r in rows]) + "\n"
        samples_text = text[: len(text) - rng.randint(2, 30)]
        same = False
    rec = base.write(work / "rec", rows, meta, samples_text, gz)
    return Case(_tagged(kind, base), "clean", _recording_command(rng, rec, work, base), same_heading=same)


# --- fuzz with no known meaning (expect "any") -------------------------------------------------------

def _any(rng: random.Random, base: Base, work: Path) -> Case:
    kinds = ["byte_flip", "truncate", "dup_line", "drop_line", "swap_lines", "field", "meta_flip", "meta_truncate", "meta_random",
             "undetectable_sign_flip", "undetectable_yaw_shift", "undetectable_scale", "config_edit", "config_text"]
    kind = rng.choice(kinds)
    if kind in ("config_edit", "config_text"):
        return _config_case(rng, work, kind)
    text = "\n".join([base.header] + [",".join(r) for r in base.rows]) + "\n"
    meta = base.meta
    rows = None
    if kind == "byte_flip":
        b = bytearray(text.encode())
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(256)
        text = b.decode("utf-8", "surrogateescape")
    elif kind == "truncate":
        text = text[: rng.randrange(len(text))]
    elif kind in ("dup_line", "drop_line", "swap_lines"):
        lines = text.split("\n")
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        if kind == "dup_line":
            lines.insert(i, lines[i])
        elif kind == "drop_line":
            del lines[i]
        else:
            lines[i], lines[j] = lines[j], lines[i]
        text = "\n".join(lines)
    elif kind == "field":
        rows = _rows(base)
        for _ in range(rng.randint(1, 3)):
            rows[rng.randrange(len(rows))][rng.randrange(len(base.columns))] = rng.choice(FUZZ_FIELDS)
        text = None
    elif kind == "meta_flip":
        b = bytearray(meta.encode())
        b[rng.randrange(len(b))] = rng.randrange(256)
        meta = b.decode("utf-8", "surrogateescape")
    elif kind == "meta_truncate":
        meta = meta[: rng.randrange(len(meta))]
    elif kind == "meta_random":
        meta = bytes(rng.randrange(256) for _ in range(rng.randint(0, 200))).decode("utf-8", "surrogateescape")
    elif kind == "undetectable_sign_flip":
        rows = _rows(base)
        for r in rows:
            r[base.gx], r[base.gy] = _negated(r[base.gx]), _negated(r[base.gy])
        text = None
    elif kind == "undetectable_yaw_shift":
        rows = _rows(base)
        for r in rows:
            r[base.col["yaw_deg"]] = f"{float(r[base.col['yaw_deg']]) + 90.0:.6f}"
        text = None
    else:  # undetectable_scale: 1 % on both gyro axes, within a MEMS part's tolerance
        rows = _rows(base)
        for r in rows:
            for c in [c for chip in base.chips for c in chip[:2]]:
                r[c] = f"{float(r[c]) * 1.01:.6g}"
        text = None
    rec = work / "rec"
    rec.mkdir(parents=True)
    (rec / "recording.yaml").write_bytes(meta.encode("utf-8", "surrogateescape"))
    if text is None:
        text = "\n".join([base.header] + [",".join(r) for r in rows]) + "\n"
    (rec / "samples.csv").write_bytes(text.encode("utf-8", "surrogateescape"))
    return Case(_tagged(kind, base), "any", _recording_command(rng, rec, work, base))


def _negated(cell: str) -> str:
    return cell[1:] if cell.startswith("-") else "-" + cell


_CONFIG_BASES: dict[str, dict] = {}
CONFIG_VALUES = [None, True, False, 0, -1, 1, 10**12, -10**12, 1e308, float("nan"), float("inf"), "", "x", "/dev/null", [], [1, 2], {"a": 1},
                 0.5, 89.9, 1e-300, "1e308", "sim"]


def _config_case(rng: random.Random, work: Path, kind: str) -> Case:
    name = rng.choice(CONFIGS)
    if name not in _CONFIG_BASES:
        _CONFIG_BASES[name] = yaml.safe_load((shipped_config_dir() / name).read_text())
    path = work / "fuzz.yaml"
    work.mkdir(parents=True, exist_ok=True)
    if kind == "config_edit":
        d = copy.deepcopy(_CONFIG_BASES[name])
        for _ in range(rng.randint(1, 3)):
            paths = _key_paths(d)
            if not paths:
                break
            p = rng.choice(paths)
            parent = d
            for k in p[:-1]:
                parent = parent[k]
            op = rng.choice(["set", "set", "delete", "add"])
            if op == "delete":
                parent.pop(p[-1], None)
            elif op == "set":
                parent[p[-1]] = rng.choice(CONFIG_VALUES)
            else:
                parent[f"unknown_{rng.randrange(7)}"] = rng.choice(CONFIG_VALUES)
        path.write_text(yaml.safe_dump(d, allow_unicode=True))
    else:  # text: a number spelt 1e308 (YAML 1.1 text), a syntax error, or random bytes in the file
        text = (shipped_config_dir() / name).read_text()
        how = rng.choice(["exponent", "syntax", "bytes"])
        if how == "exponent":
            lines = text.splitlines()
            numeric = [i for i, ln in enumerate(lines) if ": " in ln and _is_number(ln.split(": ", 1)[1].split("#")[0].strip())]
            i = rng.choice(numeric)
            key = lines[i].split(": ", 1)[0]
            lines[i] = f"{key}: {rng.choice(['1e308', '1e0', '2e1', '1e-3', '5e2', '1e999'])}"
            text = "\n".join(lines) + "\n"
        elif how == "syntax":
            lines = text.splitlines()
            lines.insert(rng.randrange(len(lines) + 1), rng.choice(["a: b: c", "  - [x", "\tkey: 1", "\"unclosed: 1", "]"]))
            text = "\n".join(lines) + "\n"
        else:
            b = bytearray(text.encode())
            for _ in range(rng.randint(1, 5)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            text = b.decode("utf-8", "surrogateescape")
        path.write_bytes(text.encode("utf-8", "surrogateescape"))
    return Case(f"{kind}:{name}", "any", ["home", "--at-mark", "--config", str(path), "--out", str(work / "runs")], json_out=False)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _key_paths(d, prefix=()) -> list[tuple]:
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(prefix + (k,))
            out += _key_paths(v, prefix + (k,))
    return out


GENERATORS = {"caught": (_caught, 0.35), "error": (_error, 0.25), "clean": (_clean, 0.15), "any": (_any, 0.25)}


def generate(index: int, seed: int, bases: tuple[Base, Base], work: Path) -> Case:
    """Case `index`: its generator (GENERATORS' weights) and its base (v2 with V2_SHARE), from seed and index alone."""
    rng = random.Random(seed * 1_000_003 + index)
    pick = rng.random()
    base = bases[1] if rng.random() < V2_SHARE else bases[0]
    total = 0.0
    for gen, weight in GENERATORS.values():
        total += weight
        if pick < total:
            return gen(rng, base, work)
    return _any(rng, base, work)


def _alarm(signum, frame):
    raise CaseTimeout()


def run_case(argv: list[str], timeout_s: float) -> Outcome:
    """main(argv) with stdout and stderr captured, numpy's warnings recorded, and a SIGALRM watchdog."""
    out, err = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    t0 = time.perf_counter()
    status: int | None = None
    exception = ""
    hung = False
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            signal.setitimer(signal.ITIMER_REAL, timeout_s)
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                status = main(argv)
        except CaseTimeout:
            hung = True
        except SystemExit as exc:
            status = exc.code if isinstance(exc.code, int) else 1
        except BaseException as exc:  # noqa: BLE001 - a traceback is what the campaign counts
            exception = f"{type(exc).__name__}: {exc}"
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    runtime = [f"{w.category.__name__}: {w.message}" for w in caught if issubclass(w.category, RuntimeWarning)]
    return Outcome(status, out.getvalue(), err.getvalue(), time.perf_counter() - t0, exception, hung, runtime)


def judge(case: Case, o: Outcome, clean_heading: float) -> list[str]:
    """What is wrong with one outcome (empty: nothing)."""
    if o.hung:
        return ["hang"]
    if o.exception:
        return [f"traceback: {o.exception}"]
    found = []
    if o.runtime_warnings or "Warning:" in o.err:
        found.append(f"warning leaked: {(o.runtime_warnings or [o.err])[0]}")
    if o.status not in (0, 2, 3):
        found.append(f"exit status {o.status}")
    errors = [ln for ln in o.err.splitlines() if not ln.startswith("north-finder: warning: ")]
    if o.status == 2 and (len(errors) != 1 or not errors[0].startswith("north-finder: error: ")):
        found.append(f"not one error line: {o.err[:300]!r}")
    if o.status == 2 and "--config" in case.argv and case.argv[0] == "home":
        config = case.argv[case.argv.index("--config") + 1]
        message = errors[0] if errors else ""
        if config and "fuzz.yaml" in config and config not in message and "argument" not in message:
            found.append(f"config error does not name the file: {message!r}")
        if "must be a finite number, got '1e" in message and "1e999" not in message:
            found.append(f"a number in exponent notation read as text: {message!r}")
    if case.expect == "error" and o.status != 2:
        found.append(f"bad input not refused (exit {o.status})")
    answer = _answer(o.out) if case.json_out and o.status in (0, 3) else None
    if case.expect == "caught" and o.status == 0:
        if answer is None:
            found.append("corrupt data: exit 0 without a readable answer")
        elif answer.get("quality") == "ok":
            missing = {(m["lap"], m["position"]) for m in answer.get("positions_missing", [])}
            left_out = case.corrupted is not None and "positions_missing" in answer and case.corrupted <= missing
            if not left_out and case.corrupted is not None and case.chip is not None:
                named = _chip_left_out_legs(answer, case.chip)
                left_out = named is not None and len(case.corrupted - missing) <= named
            if not left_out:
                found.append("ok from corrupt data")
    if case.expect == "clean":
        if o.status != 0:
            found.append(f"false alarm: exit {o.status}: {(o.err or o.out)[:300]!r}")
        elif answer is not None and answer.get("quality") != "ok":
            found.append(f"false alarm: quality {answer.get('quality')}: {answer.get('quality_reasons')}")
        elif answer is not None and case.same_heading and case.argv[0] == "replay" and "--method" not in case.argv:
            if answer.get("heading_deg") is None or abs(answer["heading_deg"] - clean_heading) > 1e-9:
                found.append(f"benign change moved the heading: {answer.get('heading_deg')} vs {clean_heading}")
    return found


def _chip_left_out_legs(answer: dict, chip: int) -> int | None:
    """How many legs the answer's notes say chip `chip` of an array was left out of (None: not named)."""
    for note in answer.get("notes") or []:
        m = re.match(rf"gyro chip {chip} left out of (\d+) of \d+ legs", str(note))
        if m:
            return int(m.group(1))
    return None


def _answer(text: str) -> dict | None:
    try:
        d = json.loads(text)
    except ValueError:
        return None
    return d if isinstance(d, dict) else None


@dataclass
class Report:
    cases: int = 0
    seconds: float = 0.0
    by_expect: Counter = field(default_factory=Counter)
    by_kind: Counter = field(default_factory=Counter)
    status: Counter = field(default_factory=Counter)
    counts: Counter = field(default_factory=Counter)
    undetectable_ok: Counter = field(default_factory=Counter)
    slowest: tuple[float, int, str] = (0.0, -1, "")
    findings: list[dict] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"cases": self.cases, "seconds": round(self.seconds, 1), "by_expectation": dict(self.by_expect), "by_kind": dict(sorted(self.by_kind.items())),
                "exit_status": {str(k): v for k, v in sorted(self.status.items(), key=lambda kv: str(kv[0]))},
                "findings_by_rule": dict(self.counts), "undetectable_answered_ok": dict(self.undetectable_ok),
                "slowest_case": {"seconds": round(self.slowest[0], 2), "index": self.slowest[1], "argv0": self.slowest[2]},
                "findings": self.findings}


RULES = ("traceback", "hang", "warning leaked", "not one error line", "exit status", "bad input not refused", "ok from corrupt data",
         "corrupt data", "false alarm", "benign change moved the heading", "config error does not name the file",
         "a number in exponent notation read as text")


def campaign(cases: int, seed: int, first: int = 0, timeout_s: float = 60.0, progress: bool = False) -> Report:
    report = Report()
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="nf-campaign-") as tmp:
        root = Path(tmp)
        bases = make_bases(root)
        for index in range(first, first + cases):
            work = root / "case"
            shutil.rmtree(work, ignore_errors=True)
            work.mkdir()
            case = generate(index, seed, bases, work)
            o = run_case(case.argv, timeout_s)
            problems = judge(case, o, case_base_heading(case, bases))
            report.cases += 1
            report.by_expect[case.expect] += 1
            report.by_kind[case.kind.split(":")[0] + (":v2" if case.kind.endswith(":v2") else "")] += 1
            report.status["hang" if o.hung else ("traceback" if o.exception else o.status)] += 1
            if case.kind.startswith("undetectable") and o.status == 0:
                a = _answer(o.out)
                if a is not None and a.get("quality") == "ok":
                    report.undetectable_ok[case.kind] += 1
            if o.seconds > report.slowest[0]:
                report.slowest = (o.seconds, index, " ".join(case.argv[:1]))
            for p in problems:
                rule = next((r for r in RULES if p.startswith(r)), p)
                report.counts[rule] += 1
                if len(report.findings) < 200:
                    report.findings.append({"case": index, "kind": case.kind, "expect": case.expect, "argv": case.argv, "what": p})
            if progress and (index - first + 1) % 200 == 0:
                print(f"{index - first + 1} cases, {time.perf_counter() - t_start:.0f} s, findings {sum(report.counts.values())}",
                      file=sys.stderr, flush=True)
    report.seconds = time.perf_counter() - t_start
    return report


def case_base_heading(case: Case, bases: tuple[Base, Base]) -> float:
    """The clean replay heading of the base the case was made from (v2 kinds end in ':v2')."""
    return float(bases[1 if case.kind.endswith(":v2") else 0].clean["heading_deg"])


def merge_reports(paths) -> dict:
    """The sum of several --json-out reports (chunks of one campaign run side by side or in turn)."""
    total: dict = {"cases": 0, "seconds": 0.0, "chunks": []}
    counters = ("by_expectation", "by_kind", "exit_status", "findings_by_rule", "undetectable_answered_ok")
    for c in counters:
        total[c] = Counter()
    findings = []
    for path in paths:
        d = json.loads(Path(path).read_text())
        total["cases"] += d["cases"]
        total["seconds"] += d["seconds"]
        total["chunks"].append(str(path))
        for c in counters:
            total[c].update(d[c])
        findings += d["findings"]
    for c in counters:
        total[c] = dict(sorted(total[c].items()))
    total["findings"] = findings
    return total


def main_cli(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=10_000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--first", type=int, default=0, help="index of the first case (rerun one with --first i --cases 1)")
    p.add_argument("--timeout", type=float, default=60.0, help="watchdog per case, s")
    p.add_argument("--json-out", help="write the report as JSON here")
    p.add_argument("--progress", action="store_true")
    p.add_argument("--merge", nargs="+", metavar="JSON", help="instead of running: sum these --json-out reports")
    args = p.parse_args(argv)
    if args.merge:
        merged = merge_reports(args.merge)
        print(json.dumps({k: v for k, v in merged.items() if k != "findings"}, indent=1))
        for f in merged["findings"][:50]:
            print(f"case {f['case']} [{f['kind']}, {f['expect']}]: {f['what']}\n    argv: {f['argv']}")
        return 1 if merged["findings"] else 0
    report = campaign(args.cases, args.seed, args.first, args.timeout, args.progress)
    d = report.as_dict()
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(d, indent=1) + "\n")
    print(json.dumps({k: v for k, v in d.items() if k != "findings"}, indent=1))
    for f in report.findings[:50]:
        print(f"case {f['case']} [{f['kind']}, {f['expect']}]: {f['what']}\n    argv: {f['argv']}")
    return 1 if report.findings else 0


if __name__ == "__main__":
    sys.exit(main_cli())
