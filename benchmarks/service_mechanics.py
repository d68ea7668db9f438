"""The whole service on the simulator with the default mechanics: is the heading right, and is its sigma honest?

    python3 benchmarks/service_mechanics.py [--runs 8] [--profile tactical-mems] [--processes 2]

config/sim.yaml as shipped (ordered schedule, stop at sigma < 1 deg, 3-step yaw backlash, base tilted
(2, -1.5) deg, sensor mount tilt, warm-up and drift, coils released while dwelling), through the service,
its simulated autopilot and ground station, in virtual time. First the noise-free profile (`ideal`: any
error is systematic), then `--runs` seeds of a noisy profile: error, reported sigma, error / sigma and
its s.d. (1.0 for an honest sigma); the noise-free run also with a 63.684:1 yaw gear (stated in the config).
"""

import argparse
import math
import tempfile
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import yaml

from companion.app.config import load_config
from companion.northfinding.circular import wrap_180
from companion.app.runner import build_service
from companion.domain.shipped import shipped_config_dir


def one_run(args) -> tuple[float, float]:
    profile, seed, gear = args
    with tempfile.TemporaryDirectory() as tmp:
        d = yaml.safe_load((shipped_config_dir() / "sim.yaml").read_text())
        d["simulation"].update({"profile": profile, "seed": int(seed), "yaw_gear_ratio": gear})
        d["recordings_dir"] = str(Path(tmp) / "runs")
        p = Path(tmp) / "c.yaml"
        p.write_text(yaml.safe_dump(d))
        b = build_service(load_config(p))
        try:
            b.service.serve(until=lambda s: s.alignment_done(), max_s=6 * 3600.0)
            out = b.service.outcomes[-1]
            if not out.ok:
                return math.nan, math.nan
            return wrap_180(out.heading_deg - b.autopilot.true_yaw_deg), out.sigma_deg
        finally:
            b.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--profile", default="tactical-mems")
    ap.add_argument("--processes", type=int, default=2)
    a = ap.parse_args()
    jobs = [("ideal", 1, 64.0), ("ideal", 1, 63.68395)] + [(a.profile, s, 64.0) for s in range(1, a.runs + 1)]
    with get_context("spawn").Pool(a.processes) as pool:
        results = pool.map(one_run, jobs)
    print("| profile | yaw gear | runs | error, deg (each) | sigma, deg (median) | sd(error / sigma) |")
    print("|---|---|---|---|---|---|")
    for profile, gear in (("ideal", 64.0), ("ideal", 63.68395), (a.profile, 64.0)):
        r = [res for job, res in zip(jobs, results) if job[0] == profile and job[2] == gear]
        e = np.array([x[0] for x in r])
        s = np.array([x[1] for x in r])
        z = e / s
        sd = f"{np.std(z, ddof=1):.2f}" if len(z) > 1 else "-"
        print(f"| {profile} | {gear:g} | {len(r)} | {', '.join(f'{x:+.2f}' for x in e)} | {np.median(s):.3f} | {sd} |")
        if len(z) > 1:
            print(f"  within 1 sigma {np.mean(np.abs(z) < 1):.0%}, within 2 sigma {np.mean(np.abs(z) < 2):.0%}, max |z| {np.max(np.abs(z)):.2f}")


if __name__ == "__main__":
    main()
