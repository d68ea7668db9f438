"""Side by side in one run: the paper's method and ours ("kalman") on the same fresh simulations.

    python3 benchmarks/compare_methods.py [--profile tactical-mems] [--laps 17] [--runs 40] [--processes 2]

Paper schedule (17 x 25 s), heading 101.25 deg at 35.26 N, base tilted (2, -1.5) deg. For k = 1, 2, 5,
10, 17 laps prints each method's RMS error, our mean reported sigma, the s.d. of error/sigma and the
95 % coverage, and the white-noise Cramér-Rao bound (profile N, both axes) for the same dwell time.
"""

import argparse
import time

import numpy as np

from companion.northfinding.cramer_rao import white_noise_bound_deg
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from sim.monte_carlo import MonteCarloSpec, monte_carlo
from sim.noise_profile import load_noise_profile
from sim.scenario import SimScenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="tactical-mems")
    ap.add_argument("--laps", type=int, default=17)
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    sc = SimScenario(latitude_deg=35.26, true_heading_deg=101.25, profile=args.profile, seed=0, base_tilt_deg=(2.0, -1.5))
    t0 = time.perf_counter()
    res, lap_s = monte_carlo(MonteCarloSpec(sc, args.laps, args.runs, methods=("paper", "kalman")), args.processes)
    e_ours, s_ours = res["kalman"]
    e_paper, _ = res["paper"]
    g = load_noise_profile(args.profile).gyro
    a = horizontal_earth_rate_dps(35.26)
    print(f"{args.profile}: {args.runs} runs x {args.laps} laps, lap {lap_s:.0f} s, {time.perf_counter() - t0:.0f} s wall")
    print(f"{'laps':>4} {'hours':>6} {'paper RMS':>10} {'ours RMS':>9} {'ours sigma':>11} {'sd(err/sigma)':>14} {'cover95':>8} {'CRB gx+gy':>10}")
    for k in (1, 2, 5, 10, 17, 20, 30, 40):
        if k > args.laps:
            break
        i = k - 1
        z = e_ours[:, i] / s_ours[:, i]
        crb1 = white_noise_bound_deg(g.white_noise_dps_rthz[0], a, k * 17 * 25.0)
        crb2 = 1.0 / np.sqrt(1.0 / crb1**2 + 1.0 / white_noise_bound_deg(g.white_noise_dps_rthz[1], a, k * 17 * 25.0) ** 2)
        print(f"{k:>4} {k * lap_s / 3600:>6.2f} {np.sqrt(np.nanmean(e_paper[:, i] ** 2)):>10.2f} {np.sqrt(np.nanmean(e_ours[:, i] ** 2)):>9.2f} "
              f"{np.nanmean(s_ours[:, i]):>11.2f} {np.nanstd(z):>14.2f} {np.nanmean(np.abs(z) < 1.96):>8.2f} {crb2:>10.2f}")


if __name__ == "__main__":
    main()
