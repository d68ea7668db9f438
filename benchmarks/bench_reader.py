"""Reader throughput against pandas.read_csv (C engine) on the same samples.csv, side by side in one run.

    python3 -m pip install -e '.[bench]'    # pandas: a benchmark reference only, not a dependency
    python3 benchmarks/bench_reader.py RECORDING_DIR [--repeats 5] [--baseline DIR]

Each repeat times, in turn: pandas.read_csv(samples.csv, engine="c") (parse only: no validation,
everything held in memory), and our streaming reader over the same file (parse, every check of
docs/recording-format.md, the dwells assembled one by one and dropped). Prints MB/s of each (median
over repeats, file size over wall time, and over the process's CPU time: other work on the machine
slows the wall clock, not the CPU time) and the ratios ours / pandas; > 1 means ours is faster.
--baseline DIR also times DIR's reader (another checkout, e.g. the code before a change) in a child
process, in the same round.
"""

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from companion.storage.recording.reader import open_recording
from companion.storage.recording.schema import SAMPLES_FILE


def time_ours(directory: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of one pass of our reader."""
    t0, c0 = time.perf_counter(), time.process_time()
    n = 0
    for d in open_recording(directory).dwells():
        n += d.n_samples
    return time.perf_counter() - t0, time.process_time() - c0


def time_pandas(path: Path) -> tuple[float, float]:
    import pandas as pd

    t0, c0 = time.perf_counter(), time.process_time()
    pd.read_csv(path, engine="c")
    return time.perf_counter() - t0, time.process_time() - c0


def time_baseline(code: Path, directory: Path) -> tuple[float, float]:
    """(wall, CPU) seconds for one pass of the reader of the checkout at `code` (its streaming
    `open_recording(d).dwells()`, or `read_recording(d)` where it has none), timed inside a child process."""
    prog = ("import sys, time; from companion.storage.recording import reader as r; t0, c0 = time.perf_counter(), time.process_time(); "
            "n = sum(d.n_samples for d in r.open_recording(sys.argv[1]).dwells()) if hasattr(r, 'open_recording') else r.read_recording(sys.argv[1]); "
            "print(time.perf_counter() - t0, time.process_time() - c0)")
    env = {**os.environ, "PYTHONPATH": str(code.resolve())}
    out = subprocess.run([sys.executable, "-c", prog, str(directory)], env=env, check=True, capture_output=True, text=True, cwd="/").stdout
    wall, cpu = out.split()
    return float(wall), float(cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recording", type=Path)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline", type=Path, help="another checkout whose reader is timed too")
    args = ap.parse_args()
    path = args.recording / SAMPLES_FILE
    if not path.is_file():
        raise SystemExit(f"{path}: the benchmark reads a plain {SAMPLES_FILE}")
    mb = path.stat().st_size / 1e6
    ours, theirs, before = [], [], []
    for _ in range(args.repeats):
        theirs.append(time_pandas(path))
        ours.append(time_ours(args.recording))
        if args.baseline:
            before.append(time_baseline(args.baseline, args.recording))
    def med(runs, k):
        return statistics.median(r[k] for r in runs)

    print(f"| reader, on {path} ({mb:.0f} MB), median of {args.repeats} | MB/s (wall) | MB/s (CPU) |")
    print("|---|---:|---:|")
    print(f"| pandas.read_csv (C engine) | {mb / med(theirs, 0):.0f} | {mb / med(theirs, 1):.0f} |")
    print(f"| north-finder streaming reader (validated) | {mb / med(ours, 0):.0f} | {mb / med(ours, 1):.0f} |")
    if before:
        print(f"| baseline reader ({args.baseline}) | {mb / med(before, 0):.0f} | {mb / med(before, 1):.0f} |")
    print(f"| ratio ours / pandas | {med(theirs, 0) / med(ours, 0):.2f} | {med(theirs, 1) / med(ours, 1):.2f} |")


if __name__ == "__main__":
    main()
