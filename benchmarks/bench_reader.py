"""Reader throughput against pandas.read_csv (C engine) on the same samples.csv, side by side in one run.

    python3 -m pip install -e '.[bench]'    # pandas: a benchmark reference only, not a dependency
    python3 benchmarks/bench_reader.py RECORDING_DIR [--repeats 5] [--baseline DIR]

Each repeat times, in turn: pandas.read_csv(samples.csv, engine="c") (parse only: no validation,
everything held in memory), and our streaming reader over the same file (parse, every check of
docs/recording-format.md, the dwells assembled one by one and dropped). Prints MB/s of each (median
over repeats, file size over wall time) and the ratio ours / pandas; > 1 means ours is faster.
--baseline DIR also times DIR's `read_recording` (another checkout, e.g. the code before a change) in a
child process, in the same round.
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


def time_ours(directory: Path) -> float:
    t0 = time.perf_counter()
    n = 0
    for d in open_recording(directory).dwells():
        n += d.n_samples
    return time.perf_counter() - t0


def time_pandas(path: Path) -> float:
    import pandas as pd

    t0 = time.perf_counter()
    pd.read_csv(path, engine="c")
    return time.perf_counter() - t0


def time_baseline(code: Path, directory: Path) -> float:
    """Seconds for `read_recording(directory)` of the checkout at `code`, timed inside a child process."""
    prog = ("import sys, time; from companion.storage.recording.reader import read_recording; t0 = time.perf_counter(); "
            "read_recording(sys.argv[1]); print(time.perf_counter() - t0)")
    env = {**os.environ, "PYTHONPATH": str(code.resolve())}
    return float(subprocess.run([sys.executable, "-c", prog, str(directory)], env=env, check=True, capture_output=True, text=True).stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recording", type=Path)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline", type=Path, help="another checkout whose read_recording is timed too")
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
    o, p = statistics.median(ours), statistics.median(theirs)
    print(f"| reader | MB/s on {path} ({mb:.0f} MB), median of {args.repeats} |")
    print("|---|---:|")
    print(f"| pandas.read_csv (C engine) | {mb / p:.0f} |")
    print(f"| north-finder streaming reader (validated) | {mb / o:.0f} |")
    if before:
        print(f"| baseline read_recording ({args.baseline}) | {mb / statistics.median(before):.0f} |")
    print(f"| ratio ours / pandas | {p / o:.2f} |")


if __name__ == "__main__":
    main()
