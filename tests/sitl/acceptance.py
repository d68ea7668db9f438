"""The service against a real ArduSub SITL, end to end; prints and writes the measured figures.

    NF_ARDUSUB=.../build/sitl/bin/ardusub NF_MAVPROXY=.../mavproxy.py \\
        python3 tests/sitl/acceptance.py --out DIR --carry-s 3600

Phases (docs/service.md "Measured on ArduSub SITL"): setup-autopilot --apply and a restart of SITL;
the service (`north-finder run`, simulated rig in wall time whose truth is SITL's SIMSTATE) on 5760;
a ground station behind MAVProxy behind ArduPilot's routing: the yaw stage starts unknown and
MAV_CMD_NORTH_FINDER_HOMED param1 = 2 homes it with its switch; start then cancel; start and a full
alignment (time until ATTITUDE.yaw is within 1 deg of ours); the carried heading for --carry-s on the
static vehicle (|EKF - ours|, |ours - truth| against our sigma); a 90 deg re-alignment (NF_MOUNT_YAW
-90, then start: time to 1 deg, overshoot); SIGTERM (journal and STATUSTEXT).
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import harness  # noqa: E402

from companion.domain import live_settings  # noqa: E402
from companion.mavlink import enums as mavlink  # noqa: E402
from sim.ground_station import qgc_action_message  # noqa: E402

TARGET = (1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
QGC_ACTIONS = Path(__file__).resolve().parents[2] / "deploy" / "qgc" / "north-finder-actions.json"


def qgc_actions() -> dict:
    """The shipped QGC actions by label."""
    return {a["label"]: a for a in json.loads(QGC_ACTIONS.read_text())["actions"]}


def wrap180(x: float) -> float:
    return (x + 180.0) % 360.0 - 180.0


def is_heading_text(text: str) -> bool:
    """The service's "NF: heading 86.90 +- 5.29 deg (ok)", not "NF: heading dropped: ..." (the 2026-12-24 PX4
    run's re-alignment was timed from a drop 5 min before its heading: no time to 1 deg came out)."""
    rest = text[len("NF: heading "):] if text.startswith("NF: heading ") else ""
    return rest[:1].isdigit()


def wait_for(pred, timeout_s: float, what: str, poll_s: float = 0.2):
    end = time.time() + timeout_s
    while time.time() < end:
        v = pred()
        if v:
            return v
        time.sleep(poll_s)
    raise TimeoutError(f"{what}: not within {timeout_s:g} s")


def ack(gcs, command: int, result: int, since: float):
    return next((a for a in gcs.seen.acks if a[0] >= since and a[1] == command and a[2] == result), None)


def latest(series, t_max=None):
    pts = [p for p in series if t_max is None or p[0] <= t_max]
    return pts[-1] if pts else None


def settle_figures(att, t0: float, target_deg: float, start_deg: float, window_s: float = 60.0) -> dict:
    """Time until ATTITUDE.yaw is within 1 deg of target and stays so within the window; overshoot
    past the target in the direction of the change."""
    pts = [(t - t0, y) for t, y, _ in att if t0 <= t <= t0 + window_s]
    direction = math.copysign(1.0, wrap180(target_deg - start_deg)) if abs(wrap180(target_deg - start_deg)) > 1 else 1.0
    t_in = None
    for i, (dt, y) in enumerate(pts):
        if all(abs(wrap180(yy - target_deg)) <= 1.0 for _, yy in pts[i:]):
            t_in = dt
            break
    first_in = next((dt for dt, y in pts if abs(wrap180(y - target_deg)) <= 1.0), None)
    over = max([direction * wrap180(y - target_deg) for dt, y in pts if first_in is not None and dt >= first_in] or [0.0])
    return {"time_to_1deg_s": t_in, "first_within_1deg_s": first_in, "overshoot_deg": max(0.0, over), "samples": len(pts)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--carry-s", type=float, default=300.0)
    ap.add_argument("--profile", default="tactical-mems")
    ap.add_argument("--autopilot", choices=("ardusub", "px4"), default="ardusub",
                    help="ardusub: harness.py (NF_ARDUSUB); px4: px4_harness.py (NF_PX4, SIH)")
    a = ap.parse_args(argv)
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    figures: dict = {"carry_s": a.carry_s, "profile": a.profile, "autopilot": a.autopilot}
    if a.autopilot == "px4":
        import px4_harness

        harness.require_free_udp_ports(px4_harness.GCS_UDP_PORT, px4_harness.OBSERVER_UDP_PORT, px4_harness.SERVICE_UDP_PORT,
                                       px4_harness.GCS_REMOTE_PORT)
        sitl = px4_harness.Px4Sitl(out / "px4")
        cfg = harness.service_config(out / "service.yaml", out / "runs", out / "params.yaml", profile=a.profile,
                                     link=f"udpin:127.0.0.1:{px4_harness.SERVICE_UDP_PORT}", autopilot="px4",
                                     max_rate_dps=px4_harness.STILL_MAX_RATE_DPS, max_speed_mps=px4_harness.STILL_MAX_SPEED_MPS)
        observer_url, start_router = f"udpin:127.0.0.1:{px4_harness.OBSERVER_UDP_PORT}", px4_harness.start_mavproxy
    else:
        harness.require_free_udp_ports(harness.GCS_UDP_PORT)
        sitl = harness.Sitl(out / "sitl")
        cfg = harness.service_config(out / "service.yaml", out / "runs", out / "params.yaml", profile=a.profile)
        observer_url, start_router = f"tcp:127.0.0.1:{harness.OBSERVER_PORT}", harness.start_mavproxy
    service = mavproxy = observer = gcs = None
    try:
        sitl.start(wipe=True)
        rc = harness.run_cli(["setup-autopilot", "--config", cfg, "--apply"], out, "setup.log", timeout_s=120)
        figures["setup_autopilot_rc"] = rc
        sitl.restart()
        rc = harness.run_cli(["setup-autopilot", "--config", cfg], out, "setup.log", timeout_s=120)
        figures["setup_autopilot_after_restart_rc"] = rc
        sitl.restart()
        from companion.service.stage_state import StageState, write_stage_state

        write_stage_state(out / "runs", StageState.unknown("acceptance: the stage starts unknown, homed by HOMED param1 = 2"))
        service = harness.run_cli(["--log-level", "info", "run", "--config", cfg], out, "service.log", background=True)
        time.sleep(3.0)
        observer = harness.Listener(observer_url, 254, 1, heartbeat=True)
        mavproxy = start_router(out)
        time.sleep(3.0)
        gcs = harness.Listener(f"udpin:127.0.0.1:{harness.GCS_UDP_PORT}", 255, mavlink.MAV_COMP_ID_MISSIONPLANNER, heartbeat=True)
        from companion.mavlink import dialect

        d = dialect.load()
        start_cmd, cancel_cmd = d.MAV_CMD_NORTH_FINDER_START, d.MAV_CMD_NORTH_FINDER_CANCEL
        wait_for(lambda: gcs.seen.named.get("NF_STATE"), 60, "NF_STATE at the ground station")
        wait_for(lambda: observer.seen.simstate, 30, "SIMSTATE (ArduSub) / HIL_STATE_QUATERNION (PX4 SIH): the truth")

        actions = qgc_actions()

        def start():
            """The shipped QGC action "Start north-finding": the configured laps, target and method."""
            t = time.time()
            gcs.send(qgc_action_message(gcs.mav, TARGET[0], actions["Start north-finding"]))
            return t

        # ---- the yaw stage starts unknown: a start is refused, HOMED 2 homes it with its switch --------
        homed_cmd = d.MAV_CMD_NORTH_FINDER_HOMED
        t_home = time.time()
        gcs.send(gcs.mav.command_long_encode(*TARGET, homed_cmd, 0, 2, 0, 0, 0, 0, 0, 0))
        wait_for(lambda: ack(gcs, homed_cmd, 0, t_home), 120, "ACCEPTED for HOMED 2")
        t_accepted = ack(gcs, homed_cmd, 0, t_home)[0]
        wait_for(lambda: any(t >= t_accepted and v == mavlink.NORTH_FINDER_STATE_IDLE for t, v in gcs.seen.named.get("NF_STATE", [])), 10,
                 "NF_STATE idle (0) after the homing (status goes out at 1 Hz)")
        states = [v for t, v in gcs.seen.named.get("NF_STATE", []) if t >= t_home - 3.0]
        figures["homing"] = {"in_progress_ack": ack(gcs, homed_cmd, 5, t_home) is not None,
                             "accepted_after_s": ack(gcs, homed_cmd, 0, t_home)[0] - t_home,
                             "nf_states_seen": sorted({int(v) for v in states}),
                             "homing_text": any(x[3].startswith("NF: homing") for x in gcs.seen.texts if x[0] >= t_home)}
        print("homing:", figures["homing"], flush=True)

        # ---- a refused start: its reason, longer than one STATUSTEXT, arrives whole (chunks) ----------
        t_bad = time.time()
        gcs.send(gcs.mav.command_long_encode(*TARGET, start_cmd, 0, 5000, 0, 0, 0, 0, 0, 0))
        wait_for(lambda: ack(gcs, start_cmd, 2, t_bad), 30, "DENIED for a start with 5000 laps")
        wait_for(lambda: any(x[0] >= t_bad and x[2] == 191 and "param1" in x[3] for x in gcs.seen.texts), 10, "the refusal's STATUSTEXT")
        refusal = next(x[3] for x in gcs.seen.texts if x[0] >= t_bad and x[2] == 191 and "param1" in x[3])
        figures["long_statustext"] = {"text": refusal, "bytes": len(refusal.encode()), "chunks_at_gcs": gcs.seen.text_chunks}
        print("long statustext:", figures["long_statustext"], flush=True)

        # ---- QGC's broadcast parameter list (PARAM_REQUEST_LIST to component 0) ----------------
        t_list = time.time()
        gcs.send(gcs.mav.param_request_list_encode(1, 0))
        try:
            wait_for(lambda: len({i for tt, c, n, i, k in gcs.seen.params if tt >= t_list and c == TARGET[1]}) >= len(live_settings.LIVE_SETTINGS),
                     60, "every NF_* PARAM_VALUE after a PARAM_REQUEST_LIST to component 0")
            complete = True
        except TimeoutError as exc:     # recorded (the tests assert the whole list), and the later phases still run
            print(exc, flush=True)
            complete = False
        ours = [(n, i, k) for tt, c, n, i, k in gcs.seen.params if tt >= t_list and c == TARGET[1]]
        figures["param_list_broadcast"] = {"complete": complete, "names": sorted({n for n, _, _ in ours}), "indices": sorted({i for _, i, _ in ours}),
                                           "counts": sorted({k for _, _, k in ours}),
                                           "autopilot_params": len({n for tt, c, n, i, k in gcs.seen.params if tt >= t_list and c == 1})}
        print("param list (broadcast):", figures["param_list_broadcast"], flush=True)

        # ---- start, then cancel, with the shipped QGroundControl actions, through MAVProxy and ArduPilot ----
        t = time.time()
        gcs.send(qgc_action_message(gcs.mav, TARGET[0], actions["Start, 1 deg target"]))
        wait_for(lambda: ack(gcs, start_cmd, 5, t), 30, "IN_PROGRESS for the 1 deg target start action")
        t_cancel = time.time()
        gcs.send(qgc_action_message(gcs.mav, TARGET[0], actions["Cancel"]))
        wait_for(lambda: ack(gcs, start_cmd, 6, t_cancel), 30, "CANCELLED for the start")
        figures["cancel"] = {"cancelled_ack_s": ack(gcs, start_cmd, 6, t_cancel)[0] - t_cancel,
                             "cancel_ack_result": (ack(gcs, cancel_cmd, mavlink.MAV_RESULT_ACCEPTED, t_cancel) or [None] * 3)[2],
                             "actions": sorted(actions)}
        time.sleep(5.0)

        # ---- first alignment -----------------------------------------------------------------
        t = start()
        done = wait_for(lambda: ack(gcs, start_cmd, mavlink.MAV_RESULT_ACCEPTED, t), 1800, "ACCEPTED for the first alignment", poll_s=1.0)
        t_acc, heading1 = done[0], done[4] / 100.0
        time.sleep(10.0)
        progress = [p for tt, c, r, p, _ in gcs.seen.acks if tt >= t and c == start_cmd and r == mavlink.MAV_RESULT_IN_PROGRESS]
        progress_t = [tt for tt, c, r, p, _ in gcs.seen.acks if tt >= t and c == start_cmd and r == mavlink.MAV_RESULT_IN_PROGRESS]
        first_vpe_text = next((tt for tt, s, c, x in observer.seen.texts if tt >= t and c == TARGET[1] and is_heading_text(x)), t_acc)
        figures["first_alignment"] = {
            "heading_deg": heading1, "alignment_wall_s": t_acc - t,
            **settle_figures(observer.seen.attitude, first_vpe_text, heading1, heading1),
            "aligned_text": any("yaw aligned" in x for tt, s, c, x in observer.seen.texts if tt >= t),
            "progress_acks": len(progress), "progress_monotone": progress == sorted(progress),
            "progress_first_last": [progress[0], progress[-1]] if progress else None,
            "progress_distinct": sorted(set(progress)),
            # QGroundControl gives up on a command after 1.2 s without an ack (MavCommandQueue::_ackTimeoutMSecs)
            "progress_max_gap_s": max((b - a for a, b in zip(progress_t, progress_t[1:])), default=None),
        }
        texts_gcs = [x for tt, s, c, x in gcs.seen.texts if c == TARGET[1]]
        figures["gcs_saw"] = {"statustexts_from_service": len(texts_gcs), "state_texts": [x for x in texts_gcs if x.startswith("NF: ")][:30],
                              "named_values": sorted(gcs.seen.named)}

        # ---- the carried heading on a static vehicle ------------------------------------------
        t_c0 = time.time()
        series = []
        while time.time() - t_c0 < a.carry_s:
            time.sleep(min(10.0, max(0.0, a.carry_s - (time.time() - t_c0))))
            now = time.time()
            ours, sig = latest(observer.seen.named.get("NF_HDG", [])), latest(observer.seen.named.get("NF_SIG", []))
            att, truth = latest(observer.seen.attitude), latest(observer.seen.simstate)
            if ours and sig and att and truth:
                series.append({"t_s": now - t_acc, "ours_deg": ours[1], "sigma_deg": sig[1], "ekf_deg": att[1], "ekf_rate_dps": att[2],
                               "truth_deg": truth[1]})
        (out / "carry.json").write_text(json.dumps(series))
        if series:
            last = series[-1]
            figures["carry"] = {
                "duration_s": last["t_s"], "sigma_end_deg": last["sigma_deg"], "sigma_start_deg": series[0]["sigma_deg"],
                "ours_minus_truth_end_deg": wrap180(last["ours_deg"] - last["truth_deg"]),
                "ours_drift_deg": wrap180(last["ours_deg"] - series[0]["ours_deg"]),
                "max_abs_ekf_minus_ours_deg": max(abs(wrap180(p["ekf_deg"] - p["ours_deg"])) for p in series),
                "max_abs_ekf_rate_dps": max(abs(p["ekf_rate_dps"]) for p in series),
                "max_abs_ours_minus_truth_over_sigma": max(abs(wrap180(p["ours_deg"] - p["truth_deg"])) / p["sigma_deg"] for p in series),
                "max_abs_ekf_minus_ours_over_sigma": max(abs(wrap180(p["ekf_deg"] - p["ours_deg"])) / p["sigma_deg"] for p in series),
            }

        # ---- a 90 deg re-alignment -----------------------------------------------------------
        gcs.send(gcs.mav.param_set_encode(*TARGET, b"NF_MOUNT_YAW", -90.0, mavlink.MAV_PARAM_TYPE_REAL32))
        time.sleep(3.0)
        before = latest(observer.seen.attitude)[1]
        t = start()
        done = wait_for(lambda: ack(gcs, start_cmd, mavlink.MAV_RESULT_ACCEPTED, t), 1800, "ACCEPTED for the re-alignment", poll_s=1.0)
        heading2 = done[4] / 100.0
        t_text = next((tt for tt, s, c, x in observer.seen.texts if tt >= t and c == TARGET[1] and is_heading_text(x)), done[0])
        time.sleep(65.0)
        figures["realignment"] = {"heading_deg": heading2, "ekf_before_deg": before, "change_deg": wrap180(heading2 - before),
                                  "dropped_before": [x for tt, s, c, x in observer.seen.texts if tt >= t and c == TARGET[1] and "dropped" in x],
                                  **settle_figures(observer.seen.attitude, t_text, heading2, before),
                                  "texts": [x for tt, s, c, x in observer.seen.texts if tt >= t and ("EKF" in x or "source" in x)][:10]}
        gcs.send(gcs.mav.param_set_encode(*TARGET, b"NF_MOUNT_YAW", 0.0, mavlink.MAV_PARAM_TYPE_REAL32))
        time.sleep(2.0)

        # ---- SIGTERM ----------------------------------------------------------------------------
        t = time.time()
        rc = harness.stop_process(service)
        time.sleep(2.0)
        from companion.storage.recording.journal import read_journal

        journals = {p.name: read_journal(p).state for p in sorted((out / "runs").iterdir()) if (p / "journal.json").exists()}
        figures["sigterm"] = {"rc": rc, "journals": journals,
                              "texts": [x for tt, s, c, x in observer.seen.texts if tt >= t and c == TARGET[1]]}
        figures["north_finder_status_received"] = {"gcs": gcs.seen.nf_status, "observer": observer.seen.nf_status}
        log_text = (out / "service.log").read_text(errors="replace")
        figures["service_pauses"] = {"paused": log_text.count("event paused: "),
                                     "reasons": sorted({ln.split("event paused: ", 1)[1].strip() for ln in log_text.splitlines()
                                                        if "event paused: " in ln})}
    finally:
        (out / "figures.json").write_text(json.dumps(figures, indent=1))
        harness.tear_down((gcs, observer), (service, mavproxy), sitl)
    print(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
