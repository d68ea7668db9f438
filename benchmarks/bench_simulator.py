"""Speed of the simulator: the paper's data set (77 laps x 17 positions x 25 s at 100 Hz, ~10 simulated h).

    python3 benchmarks/bench_simulator.py [--laps 77] [--profile datasheet-mpu9250] [--keep DIR]

Times simulate_recording() end to end (leveling, moves, sensor physics, durable CSV writing) and the
validating read of the result, and prints simulated hours per wall second.
"""

import argparse
import tempfile
import time
from pathlib import Path

from companion.storage.recording import read_recording
from sim.rig import simulate_recording
from sim.scenario import SimScenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--laps", type=int, default=77)
    ap.add_argument("--profile", default="datasheet-mpu9250")
    ap.add_argument("--keep", help="write the recording here instead of a temporary directory")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.keep) if args.keep else Path(tmp) / "rec"
        scenario = SimScenario(latitude_deg=35.26, true_heading_deg=101.25, profile=args.profile, seed=77, base_tilt_deg=(2.0, -1.5))
        t0 = time.perf_counter()
        run = simulate_recording(scenario, args.laps, out)
        sim_wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        rec = read_recording(out)
        read_wall = time.perf_counter() - t0
        size_mb = sum(p.stat().st_size for p in out.iterdir()) / 1e6
    simulated_h = (run.ended_s - run.started_s) / 3600
    print(f"{args.laps} laps, {rec.n_samples:,} samples, {simulated_h:.2f} simulated h, {size_mb:.0f} MB")
    print(f"simulate + write: {sim_wall:.1f} s wall ({simulated_h * 3600 / sim_wall:,.0f}x real time)")
    print(f"validated read:   {read_wall:.1f} s wall ({rec.n_samples / read_wall:,.0f} rows/s)")


if __name__ == "__main__":
    main()
