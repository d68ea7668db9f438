"""What of the service's messages reaches a ground station through PX4 SITL's forwarding and MAVProxy
(px4_harness.py topology); prints JSON. PYTHONPATH names the checkout whose service runs.

    NF_PX4=... NF_MAVPROXY=... PYTHONPATH=. python3 tests/sitl/px4_router_probe.py --out DIR [--lists 5]

The service idles (its yaw stage unknown, no run): each --gap-s a PARAM_REQUEST_LIST to component 0
(QGroundControl's) and a start with 5000 laps (refused: DENIED and a 2-chunk STATUSTEXT); counted at the
ground station: the NF_* parameters per list, the DENIED acks and refusal texts, and the service's
NAMED_VALUE_FLOATs (6 a second) and HEARTBEATs (1 a second) against what it sent.
"""

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import harness  # noqa: E402
import px4_harness  # noqa: E402

from companion.domain import live_settings  # noqa: E402
from companion.mavlink import enums as mavlink  # noqa: E402

TARGET = (1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--lists", type=int, default=5)
    ap.add_argument("--gap-s", type=float, default=12.0)
    a = ap.parse_args(argv)
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    sitl = px4_harness.Px4Sitl(out / "px4")
    cfg = harness.service_config(out / "service.yaml", out / "runs", out / "params.yaml", link=f"udpin:127.0.0.1:{px4_harness.SERVICE_UDP_PORT}",
                                 autopilot="px4", max_rate_dps=px4_harness.STILL_MAX_RATE_DPS,
                                 max_speed_mps=px4_harness.STILL_MAX_SPEED_MPS)
    service = mavproxy = gcs = None
    res: dict = {}
    try:
        sitl.start(wipe=True)
        service = harness.run_cli(["--log-level", "info", "run", "--config", cfg], out, "service.log", background=True)
        time.sleep(3.0)
        mavproxy = px4_harness.start_mavproxy(out)
        time.sleep(3.0)
        gcs = harness.Listener(f"udpin:127.0.0.1:{harness.GCS_UDP_PORT}", 255, mavlink.MAV_COMP_ID_MISSIONPLANNER, heartbeat=True)
        end = time.time() + 60
        while time.time() < end and not gcs.seen.named.get("NF_STATE"):
            time.sleep(0.5)
        from companion.mavlink import dialect

        start_cmd = dialect.load().MAV_CMD_NORTH_FINDER_START
        t0 = time.time()
        lists = []
        for i in range(a.lists):
            t = time.time()
            gcs.send(gcs.mav.param_request_list_encode(1, 0))
            time.sleep(a.gap_s / 2)
            tb = time.time()
            gcs.send(gcs.mav.command_long_encode(*TARGET, start_cmd, 0, 5000, 0, 0, 0, 0, 0, 0))
            time.sleep(a.gap_s / 2)
            ours = {idx for tt, c, n, idx, k in gcs.seen.params if t <= tt < tb and c == TARGET[1]}
            px4 = {n for tt, c, n, idx, k in gcs.seen.params if t <= tt < tb and c == 1}
            denied = sum(1 for x in gcs.seen.acks if x[0] >= tb and x[1] == start_cmd and x[2] == mavlink.MAV_RESULT_DENIED)
            texts = sum(1 for x in gcs.seen.texts if x[0] >= tb and x[2] == TARGET[1] and "param1" in x[3])
            lists.append({"nf_params": len(ours), "px4_params": len(px4), "denied_acks": denied, "refusal_texts": texts})
        t1 = time.time()
        named = sum(1 for v in gcs.seen.named.values() for tt, _ in v if t0 <= tt < t1)
        nf_state_t = [tt for tt, _ in gcs.seen.named.get("NF_STATE", []) if t0 <= tt < t1]
        res = {"lists": lists, "of_nf_params": len(live_settings.LIVE_SETTINGS), "window_s": round(t1 - t0, 1),
               "named_value_floats_at_gcs": named, "named_value_floats_sent_about": int(6 * (t1 - t0)),
               "nf_state_max_gap_s": max((b - x for x, b in zip(nf_state_t, nf_state_t[1:])), default=None)}
    finally:
        (out / "router_probe.json").write_text(json.dumps(res, indent=1))
        harness.tear_down((gcs,), (service, mavproxy), sitl)
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
