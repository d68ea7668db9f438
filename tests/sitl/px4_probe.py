"""Measurements on PX4 SITL (SIH, px4_harness.py) behind the fixes of issue 28; prints JSON.

    NF_PX4=.../build/px4_sitl_default/bin/px4 PYTHONPATH=. python3 tests/sitl/px4_probe.py --out DIR [--only NAME ...]

- `link`: what the service's port (udpin 14540, PX4's onboard link) receives for --listen-s: message
  rates, the HEARTBEAT intervals, ATTITUDE roll/pitch rates and HIGHRES_IMU gyro rates on the ground
  (single samples and means over vehicle_state.STILL_WINDOW_S), read as the service reads (a poll every
  0.1 s) and with the reader held up now and then (--stall-s every 5 s), as the service's loop may be.
- `forward`: PX4's forwarding from its onboard link to its GCS link: bursts of --burst NAMED_VALUE_FLOATs
  from a companion (system 1, component 191) with a spacing of 0, 1, 2, 5, 10 ms, beside an ODOMETRY
  stream at 10 Hz as the service sends it, counted at the GCS link's remote port (a ground station that
  said HEARTBEAT first: PX4 forwards a broadcast only to a link that has seen a component).
- `realign`: EKF2's external-vision yaw: a stream of ODOMETRY (x = y = z = 0, NED) at 10 Hz with a heading,
  then a heading 90 deg away with a new reset_counter after (a) a continuous stream, (b) a gap of 1 s
  (EKF2 stops EV fusion after 400 ms), (c) a gap of 1 s with the counter changed again 1 s after the new
  heading; the time until ATTITUDE.yaw is within 1 deg of the new heading. Needs EKF2_EV_CTRL 8 and
  EKF2_MAG_TYPE 5 (set here, with a restart of PX4).
"""

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import px4_harness  # noqa: E402

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from companion.mavlink import dialect, injection  # noqa: E402
from companion.service.vehicle_state import STILL_WINDOW_S, RateWindow  # noqa: E402


def conn(url, sysid, compid):
    return mavutil.mavlink_connection(url, source_system=sysid, source_component=compid, dialect=dialect.DIALECT)


def drain(c, into=None, limit=100000):
    n = 0
    while n < limit:
        m = c.recv_msg()
        if m is None:
            break
        if m.get_type() != "BAD_DATA":
            n += 1
            if into is not None:
                into(m)
    return n


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))] if xs else None


def probe_link(listen_s: float, stall_s: float) -> dict:
    c = conn(f"udpin:127.0.0.1:{px4_harness.SERVICE_UDP_PORT}", 1, 191)
    counts: dict[str, int] = {}
    hb: list[float] = []
    att_single: list[float] = []
    att_mean: list[float] = []
    imu_single: list[float] = []
    imu_mean: list[float] = []
    aw, iw = RateWindow(), RateWindow()

    def on(m):
        t = m.get_type()
        counts[t] = counts.get(t, 0) + 1
        if t == "HEARTBEAT" and m.get_srcComponent() == 1:
            hb.append(time.monotonic())
        elif t == "ATTITUDE":
            r = (m.rollspeed, m.pitchspeed)
            att_single.append(math.degrees(max(abs(x) for x in r)))
            att_mean.append(math.degrees(aw.add(m.time_boot_ms * 1e-3, r)))
        elif t == "HIGHRES_IMU":
            r = (m.xgyro, m.ygyro, m.zgyro)
            imu_single.append(math.degrees(max(abs(x) for x in r)))
            imu_mean.append(math.degrees(iw.add(m.time_usec * 1e-6, r)))

    t0 = time.monotonic()
    next_stall = t0 + 5.0
    while time.monotonic() - t0 < listen_s:
        drain(c, on)
        c.mav.send(c.mav.heartbeat_encode(18, 8, 0, 0, 3)) if int(time.monotonic() * 10) % 10 == 0 else None
        if stall_s > 0 and time.monotonic() >= next_stall:
            time.sleep(stall_s)
            next_stall = time.monotonic() + 5.0
        time.sleep(0.1)
    dur = time.monotonic() - t0
    c.close()
    gaps = [b - a for a, b in zip(hb, hb[1:])]

    def stats(xs):
        return {"n": len(xs), "median": pct(xs, 0.5), "p99": pct(xs, 0.99), "p999": pct(xs, 0.999), "max": max(xs) if xs else None}

    return {"listen_s": round(dur, 1), "stall_s_every_5s": stall_s, "rates_hz": {k: round(v / dur, 1) for k, v in sorted(counts.items())},
            "total_hz": round(sum(counts.values()) / dur, 1),
            "heartbeat_gaps_s": {"n": len(gaps), "max": max(gaps) if gaps else None, "over_1p5": sum(g > 1.5 for g in gaps),
                                 "over_3": sum(g > 3.0 for g in gaps)},
            "attitude_rollpitch_dps_single": stats(att_single), "attitude_rollpitch_dps_window_mean": stats(att_mean),
            "highres_imu_gyro_dps_single": stats(imu_single), "highres_imu_gyro_dps_window_mean": stats(imu_mean),
            "window_s": STILL_WINDOW_S}


def probe_forward(burst: int, rounds: int) -> dict:
    comp = conn(f"udpin:127.0.0.1:{px4_harness.SERVICE_UDP_PORT}", 1, 191)
    gcs = conn(f"udpin:127.0.0.1:{px4_harness.GCS_REMOTE_PORT}", 255, 190)
    # the companion is heard by PX4 (its onboard link needs a partner address), the GCS link sees a component
    t_end = time.monotonic() + 4.0
    while time.monotonic() < t_end:
        drain(comp)
        drain(gcs)
        comp.mav.send(comp.mav.heartbeat_encode(18, 8, 0, 0, 3))
        gcs.mav.send(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4))
        time.sleep(0.2)
    out = {}
    seq = 0
    for spacing_ms in (0, 1, 2, 5, 10):
        for with_odometry in (False, True):
            got, sent = 0, 0
            for r in range(rounds):
                seen: set[int] = set()

                def on(m, seen=seen):
                    if m.get_type() == "NAMED_VALUE_FLOAT" and m.get_srcComponent() == 191:
                        seen.add(int(m.time_boot_ms))

                ids = []
                next_odo = time.monotonic()
                for i in range(burst):
                    seq += 1
                    ids.append(seq)
                    comp.mav.send(comp.mav.named_value_float_encode(seq, b"NF_PROBE", float(i)))
                    sent += 1
                    if with_odometry and time.monotonic() >= next_odo:
                        next_odo += 0.1
                        comp.mav.send(injection.odometry(comp.mav, int(time.monotonic() * 1e6), 10.0, 1.0, 1))
                    if spacing_ms:
                        time.sleep(spacing_ms / 1000.0)
                t_wait = time.monotonic() + 1.0
                while time.monotonic() < t_wait:
                    drain(comp)
                    drain(gcs, on)
                    time.sleep(0.02)
                got += len(seen & set(ids))
                gcs.mav.send(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4))
            out[f"spacing_{spacing_ms}ms" + ("_with_odometry_10hz" if with_odometry else "")] = {"sent": sent, "at_gcs": got}
    comp.close()
    gcs.close()
    return {"burst": burst, "rounds": rounds, "results": out}


def probe_realign(sitl) -> dict:
    c = conn(f"udpin:127.0.0.1:{px4_harness.SERVICE_UDP_PORT}", 1, 191)
    state = {"yaw": None, "texts": []}

    def on(m):
        if m.get_type() == "ATTITUDE":
            state["yaw"] = math.degrees(m.yaw) % 360.0
        elif m.get_type() == "STATUSTEXT":
            state["texts"].append(m.text)

    def wait_hb():
        t = time.monotonic() + 30
        while time.monotonic() < t:
            drain(c, on)
            c.mav.send(c.mav.heartbeat_encode(18, 8, 0, 0, 3))
            if state["yaw"] is not None:
                return
            time.sleep(0.1)

    wait_hb()
    for name, value in (("EKF2_EV_CTRL", 8), ("EKF2_MAG_TYPE", 5)):
        sitl.shell("param", "set", name, str(value))
    sitl.restart()
    state["yaw"] = None
    wait_hb()
    counter = [0]

    def stream(heading, seconds, bump_at=None):
        t0 = time.monotonic()
        reached = None
        bumped = False
        while time.monotonic() - t0 < seconds:
            if bump_at is not None and not bumped and time.monotonic() - t0 >= bump_at:
                counter[0] += 1
                bumped = True
            c.mav.send(injection.odometry(c.mav, int(time.monotonic() * 1e6), heading, 0.5, counter[0]))
            time.sleep(0.1)
            drain(c, on)
            y = state["yaw"]
            if reached is None and y is not None and abs((y - heading + 180) % 360 - 180) <= 1.0:
                reached = time.monotonic() - t0
        return reached

    out = {}
    heading = 30.0
    counter[0] = 1
    out["first"] = stream(heading, 8.0)
    for case, gap_s, rebump in (("continuous", 0.0, None), ("after_1s_gap", 1.0, None), ("after_1s_gap_counter_again_at_1s", 1.0, 1.0)):
        stream(heading, 4.0)                                   # settled, stream running
        if gap_s:
            t = time.monotonic() + gap_s
            while time.monotonic() < t:
                drain(c, on)
                time.sleep(0.05)
        heading = (heading + 90.0) % 360.0
        counter[0] += 1
        out[case] = {"new_heading": heading, "time_to_1deg_s": stream(heading, 12.0, rebump), "yaw_at_end": state["yaw"]}
    out["px4_texts"] = [t for t in state["texts"] if "yaw" in t.lower() or "vision" in t.lower()][:20]
    c.close()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--only", nargs="*", default=["link", "forward", "realign"])
    ap.add_argument("--listen-s", type=float, default=120.0)
    ap.add_argument("--stall-s", type=float, default=0.0)
    ap.add_argument("--burst", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args(argv)
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    sitl = px4_harness.Px4Sitl(out / "px4")
    res: dict = {}
    try:
        sitl.start(wipe=True)
        if "link" in a.only:
            res["link"] = probe_link(a.listen_s, 0.0)
            print(json.dumps(res["link"]), flush=True)
            if a.stall_s > 0:
                res["link_stalled"] = probe_link(a.listen_s, a.stall_s)
                print(json.dumps(res["link_stalled"]), flush=True)
        if "forward" in a.only:
            res["forward"] = probe_forward(a.burst, a.rounds)
            print(json.dumps(res["forward"]), flush=True)
        if "realign" in a.only:
            res["realign"] = probe_realign(sitl)
            print(json.dumps(res["realign"]), flush=True)
    finally:
        (out / "probe.json").write_text(json.dumps(res, indent=1))
        sitl.stop()
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
