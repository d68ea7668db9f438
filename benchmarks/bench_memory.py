"""Peak memory and time of `replay` (both methods), `analyze` and `allan` on a long and a short recording.

    python3 benchmarks/bench_memory.py --make /tmp/nf-bench [--laps 77 8] [--code DIR ...]
    python3 benchmarks/bench_memory.py --recordings LONG SHORT [--code DIR ...]
    python3 benchmarks/bench_memory.py --service-hours 5 1 --make /tmp/nf-bench [--service-config emulated.yaml] [--code DIR ...]
    python3 benchmarks/bench_memory.py --run-configs sim.yaml sim-paper.yaml --make /tmp/nf-bench [--code DIR ...]

--make simulates the paper-mpu9250 recordings first (`north-finder simulate`, the paper's 17 x 25 s
schedule at 100 Hz, seed 5). Each job runs as its own child process (`python -m companion ...`, so
`--code DIR` can point PYTHONPATH at another checkout, e.g. the code before a change, and the two run
side by side in one go); its peak RSS is the child's ru_maxrss from wait4. Prints one Markdown table:
peak RSS and wall time per job and recording, and the ratio of peak RSS long / short.
--service-hours LONG SHORT instead runs the service (`north-finder run`, the shipped config/sim.yaml:
simulated rig and autopilot in-process; --service-config emulated.yaml: the real drivers on emulated
registers) with its stop rule's target out of reach (target_sigma_deg 0.001), so each run lasts its time
limit, LONG and SHORT hours. --run-configs runs shipped configs as they are (`north-finder run --config`,
recordings under --make): the simulator's own jobs.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

JOBS = {
    "replay --method kalman": ["replay", "{rec}", "--json"],
    "replay --method paper": ["replay", "{rec}", "--method", "paper", "--json"],
    "analyze": ["analyze", "{rec}", "--no-plots", "--json", "--out", "{tmp}"],
    "allan": ["allan", "{rec}", "--no-plots", "--json"],
}


NEUTRAL_CWD = "/"
"""Children run from here: `python -m` and `-c` put the current directory first on sys.path, ahead of
PYTHONPATH, so run from a checkout they would import it instead of the --code one."""


def peak_rss_mb(argv: list[str], env: dict) -> tuple[float, float, float]:
    """(peak RSS in MB, wall time in s, CPU time in s) of one child process; raises if it fails."""
    t0 = time.perf_counter()
    p = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=NEUTRAL_CWD)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(argv)} failed: {err}")
    return usage.ru_maxrss / 1024.0, wall, usage.ru_utime + usage.ru_stime


def make_recording(out: Path, laps: int) -> Path:
    if not (out / "recording.yaml").exists():
        subprocess.run([sys.executable, "-m", "companion", "simulate", "--profile", "paper-mpu9250", "--laps", str(laps),
                        "--heading", "37", "--seed", "5", "--out", str(out)], check=True, stdout=subprocess.DEVNULL)
    return out


def service_config(out_dir: Path, hours: float, base: str = "sim.yaml") -> Path:
    """The shipped config `base` with a time limit of `hours` and a target sigma the run cannot reach."""
    import yaml

    from companion.domain.shipped import shipped_config_dir

    d = yaml.safe_load((shipped_config_dir() / base).read_text())
    d["procedure"].update(target_sigma_deg=0.001, time_limit_s=3600.0 * hours, laps=500)
    d["recordings_dir"] = str(out_dir / f"service-{hours:g}h-runs")
    path = out_dir / f"service-{hours:g}h.yaml"
    path.write_text(yaml.safe_dump(d))
    return path


def run_config(out_dir: Path, name: str) -> Path:
    """The shipped config `name` as it is, its recordings under out_dir."""
    import yaml

    from companion.domain.shipped import shipped_config_dir

    d = yaml.safe_load((shipped_config_dir() / name).read_text())
    d["recordings_dir"] = str(out_dir / f"{Path(name).stem}-runs")
    path = out_dir / f"as-shipped-{name}"
    path.write_text(yaml.safe_dump(d))
    return path


def run_service(cfg: Path, env: dict, out: Path) -> tuple[float, float, dict]:
    """(peak RSS in MB, wall time in s, the --json result) of one `north-finder run --config cfg`."""
    argv = [sys.executable, "-c", "import sys; from companion.app.cli import main; sys.exit(main(sys.argv[1:]))",
            "run", "--config", str(cfg), "--json"]
    with open(out, "w") as f:
        t0 = time.perf_counter()
        p = subprocess.Popen(argv, env=env, stdout=f, stderr=subprocess.DEVNULL, cwd=NEUTRAL_CWD)
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({out})")
    return usage.ru_maxrss / 1024.0, wall, json.loads(out.read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--make", type=Path, help="directory to simulate the recordings into (kept for later runs)")
    ap.add_argument("--laps", type=int, nargs=2, default=(77, 8), metavar=("LONG", "SHORT"))
    ap.add_argument("--recordings", type=Path, nargs=2, metavar=("LONG", "SHORT"))
    ap.add_argument("--code", nargs="*", default=[""], help="checkouts to run (PYTHONPATH); default: the installed package")
    ap.add_argument("--jobs", nargs="*", default=list(JOBS), choices=list(JOBS))
    ap.add_argument("--repeats", type=int, default=1, help="rounds of every job and checkout, in turn; medians are printed")
    ap.add_argument("--service-hours", type=float, nargs=2, metavar=("LONG", "SHORT"))
    ap.add_argument("--service-config", default="sim.yaml", help="shipped config the --service-hours runs start from")
    ap.add_argument("--run-configs", nargs="*", help="shipped configs to run as they are")
    args = ap.parse_args()
    if args.run_configs:
        if not args.make:
            raise SystemExit("--run-configs needs --make DIR for its configs and recordings")
        args.make.mkdir(parents=True, exist_ok=True)
        print("| `run --config` | code | peak RSS (MB) | wall (s) | heading, sigma (deg) |")
        print("|---|---|---:|---:|---|")
        for name in args.run_configs:
            cfg = run_config(args.make, name)
            for code in args.code:
                env = dict(os.environ, **({"PYTHONPATH": str(Path(code).resolve())} if code else {}))
                shutil.rmtree(args.make / f"{Path(name).stem}-runs", ignore_errors=True)
                m, w, r = run_service(cfg, env, args.make / f"{cfg.stem}-result.json")
                print(f"| {name} | {code or 'installed'} | {m:.0f} | {w:.0f} | {r['heading_deg']:.2f} +- {r['sigma_deg']:.2f} |", flush=True)
        return
    if args.service_hours:
        if not args.make:
            raise SystemExit("--service-hours needs --make DIR for its configs and recordings")
        args.make.mkdir(parents=True, exist_ok=True)
        configs = [service_config(args.make, h, args.service_config) for h in args.service_hours]
        print(f"| service ({args.service_config}) | code | peak RSS {args.service_hours[0]:g} h (MB) | wall (s) | peak RSS {args.service_hours[1]:g} h (MB) | wall (s) | RSS ratio | heading, sigma (deg) |")
        print("|---|---|---:|---:|---:|---:|---:|---|")
        for code in args.code:
            env = dict(os.environ, **({"PYTHONPATH": str(Path(code).resolve())} if code else {}))
            got, result = [], []
            for cfg, hours in zip(configs, args.service_hours):
                shutil.rmtree(args.make / f"service-{hours:g}h-runs", ignore_errors=True)
                m, w, r = run_service(cfg, env, args.make / f"{cfg.stem}-result.json")
                got.append((m, w))
                result.append(f"{r['heading_deg']:.2f} +- {r['sigma_deg']:.2f}")
            (m0, w0), (m1, w1) = got
            print(f"| `run` | {code or 'installed'} | {m0:.0f} | {w0:.0f} | {m1:.0f} | {w1:.0f} | {m0 / m1:.2f} | {' / '.join(result)} |", flush=True)
        return
    if args.recordings:
        recs = list(args.recordings)
    elif args.make:
        recs = [make_recording(args.make / f"paper-mpu9250-{n}laps", n) for n in args.laps]
    else:
        raise SystemExit("give --make DIR or --recordings LONG SHORT")
    tmp = (args.make or recs[0].parent) / "bench-analysis"
    runs: dict = {}
    for _ in range(args.repeats):
        for job in args.jobs:
            for code in args.code:
                env = dict(os.environ)
                if code:
                    env["PYTHONPATH"] = str(Path(code).resolve())
                got = []
                for rec in recs:
                    argv = [sys.executable, "-m", "companion"] + [a.format(rec=rec, tmp=tmp) for a in JOBS[job]]
                    got.append(peak_rss_mb(argv, env))
                runs.setdefault((job, code or "installed"), []).append(got)
                print(f"{job} [{code or 'installed'}]: " + ", ".join(f"{m:.0f} MB {w:.1f} s {c:.1f} s CPU" for m, w, c in got), file=sys.stderr, flush=True)
    rows = [(job, code, [tuple(statistics.median(r[i][k] for r in got) for k in (0, 1, 2)) for i in range(len(recs))])
            for (job, code), got in runs.items()]
    names = [r.name for r in recs]
    if args.repeats > 1:
        print(f"medians of {args.repeats} rounds")
    print(f"| job | code | peak RSS {names[0]} (MB) | wall {names[0]} (s) | CPU {names[0]} (s) | peak RSS {names[1]} (MB) | wall {names[1]} (s) | CPU {names[1]} (s) | RSS ratio |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for job, code, ((m0, w0, c0), (m1, w1, c1)) in rows:
        print(f"| `{job}` | {code} | {m0:.0f} | {w0:.1f} | {c0:.1f} | {m1:.0f} | {w1:.1f} | {c1:.1f} | {m0 / m1:.2f} |")


if __name__ == "__main__":
    main()
