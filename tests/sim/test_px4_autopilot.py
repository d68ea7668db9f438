"""The simulated PX4 (sim/px4_autopilot.py) does what PX4's source does, and what our earlier PX4 path
sent fails against it: a REAL32 PARAM_SET of an INT32 parameter, an ODOMETRY with a NaN position."""

import math
import struct
import sys
import time
from pathlib import Path

import yaml

from companion.app.cli import main
from companion.domain.shipped import shipped_config_dir
from companion.mavlink import dialect, enums as mavlink, injection
from sim.px4_autopilot import HDG_GATE_SD, Ekf2EvYaw

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "service"))
from svc_support import after, bundle, serve_until  # noqa: E402


def px4_factory_config(tmp_path):
    d = yaml.safe_load((shipped_config_dir() / "sim.yaml").read_text())
    d["simulated_autopilot"]["params"] = "factory"
    d["service"]["autopilot"] = "px4"
    p = tmp_path / "px4-factory.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_setup_autopilot_sets_ekf2s_integer_parameters_with_their_own_type(tmp_path, capsys):
    cfg = px4_factory_config(tmp_path)
    assert main(["setup-autopilot", "--config", str(cfg)]) == 3
    out = capsys.readouterr().out
    assert "WRONG EKF2_EV_CTRL" in out and "WRONG EKF2_MAG_TYPE" in out and "ok    EKF2_EV_NOISE_MD" in out
    assert main(["setup-autopilot", "--config", str(cfg), "--apply"]) == 0
    out = capsys.readouterr().out
    assert "EKF2_EV_CTRL            8  wanted 8 (set to 8)" in out and "reboot the autopilot for EKF2_MAG_TYPE to take effect" in out


def test_px4_refuses_a_real32_set_of_an_int32_parameter_and_takes_it_bytewise(tmp_path):
    """What setup-autopilot used to send (REAL32 8.0): PX4 drops it and answers nothing."""
    b = bundle(tmp_path, service={"autopilot": "px4"}, autopilot={"params": "factory"})
    try:
        gcs = b.ground_station
        gcs.target_component = mavlink.MAV_COMP_ID_AUTOPILOT1
        after(b, 1.0, lambda now: gcs.param_set("EKF2_EV_CTRL", 8.0, mavlink.MAV_PARAM_TYPE_REAL32))
        serve_until(b, lambda s: False, max_s=2.0)
        assert b.autopilot.px4_params["EKF2_EV_CTRL"][1] == 0 and b.autopilot.refused_param_sets == ["EKF2_EV_CTRL"]
        after(b, 0.5, lambda now: gcs.param_set("EKF2_EV_CTRL", struct.unpack("<f", struct.pack("<i", 8))[0], mavlink.MAV_PARAM_TYPE_INT32))
        serve_until(b, lambda s: False, max_s=1.5)
        assert b.autopilot.px4_params["EKF2_EV_CTRL"][1] == 8
    finally:
        b.close()


def test_ekf2_refuses_yaw_in_a_frame_other_than_ned_on_a_gps_vehicle_aligned_by_its_compass():
    """A NaN position (our earlier ODOMETRY) leaves the sample's frame FRD: refused; a finite one is NED."""
    e = Ekf2EvYaw()
    e.align_from_mag(100.0)
    e.sample(9.9, 101.0, math.radians(0.5) ** 2, frame_ned=True, reset_counter=1, gps=True)      # the stream's first: no start
    e.sample(10.0, 101.0, math.radians(0.5) ** 2, frame_ned=False, reset_counter=1, gps=True)
    assert e.refused_frame == 1 and not e.ev_yaw and e.yaw_deg == 100.0
    e.sample(10.1, 101.0, math.radians(3.0) ** 2, frame_ned=True, reset_counter=1, gps=True)
    assert e.ev_yaw and e.fused == 1 and 100.0 < e.yaw_deg < 101.0


def test_with_the_compass_on_a_heading_outside_the_gate_creeps_in_clipped_to_it_and_without_it_snaps():
    """On the ground EKF2 fuses a gated-out yaw once a second with its innovation clipped to the gate
    (yaw_fusion.cpp): EV yaw starts, the yaw moves a little toward it, no snap."""
    e = Ekf2EvYaw()
    e.align_from_mag(0.0)                                  # the compass aligned the yaw (5 deg sigma)
    sigma_rad = math.radians(3.0)
    off_deg = math.degrees(HDG_GATE_SD * math.sqrt(e.var_rad2 + sigma_rad ** 2)) + 5.0
    for t in (9.9, 10.0):
        e.sample(t, off_deg, sigma_rad ** 2, frame_ned=True, reset_counter=1, gps=True)
    assert e.ev_yaw and e.rejected == 1 and e.forced == 1 and e.resets == 0 and 0.0 < e.yaw_deg < off_deg - 5.0
    m = Ekf2EvYaw()                                        # EKF2_MAG_TYPE 5: nothing else aligned the yaw
    for t in (9.9, 10.0):
        m.sample(t, off_deg, sigma_rad ** 2, frame_ned=True, reset_counter=1, gps=True)
    assert m.ev_yaw and m.yaw_align and m.resets == 1 and m.yaw_deg == off_deg


def stream(e, t0, t1, yaw_deg, counter, dt=0.1):
    t = t0
    while t < t1 - 1e-9:
        e.predict(t, dt)
        e.sample(t, yaw_deg, 0.05 ** 2, frame_ned=True, reset_counter=counter, gps=True)
        t += dt


def test_a_new_reset_counter_snaps_ekf2s_yaw_in_a_continuous_stream_and_an_old_one_is_gated():
    e = Ekf2EvYaw()
    stream(e, 9.9, 10.05, 10.0, 1)
    stream(e, 10.1, 18.0, 100.0, 1)                       # 90 deg, same counter: no reset in 8 s (as on SITL), a creep
    assert e.ev_yaw and e.resets == 1 and e.rejected > 70 and 10.0 < e.yaw_deg < 40.0
    stream(e, 18.0, 18.15, 100.0, 2)                      # a new alignment's counter
    assert e.yaw_deg == 100.0 and e.resets == 2


def test_after_a_gap_of_400_ms_a_new_counter_alone_snaps_nothing_and_a_second_one_a_second_later_does():
    e = Ekf2EvYaw()
    stream(e, 9.9, 12.0, 10.0, 1)
    e.predict(12.5, 0.5)                                  # no sample for 0.6 s: EV yaw stops
    assert not e.ev_yaw and e.stops == 1
    stream(e, 12.5, 14.0, 100.0, 2)                       # what the service sent: the new counter once
    assert e.resets == 1 and abs(wrap(e.yaw_deg - 100.0)) > 45.0 and e.ev_yaw   # restarted by a clipped fusion, not reset
    stream(e, 14.0, 14.15, 100.0, 3)                      # the counter changed again (autopilots.YAW_RESET_AGAIN_S)
    assert e.resets == 2 and e.yaw_deg == 100.0


def wrap(x):
    return (x + 180.0) % 360.0 - 180.0


PX4_STILLNESS = {"max_rate_dps": 1.0, "max_speed_mps": 0.3}   # above PX4 SIH's windowed rate noise and EKF2's velocity wander (px4_harness.py)


def test_the_service_reads_the_simulated_px4_as_still_at_the_sitl_limits_and_not_at_the_shipped_speed(tmp_path):
    """The shipped configs wait for 10 s of stillness (auto_align.stationary_s) before they move the stages;
    sample by sample (before issue 28) PX4's noise needed 2 deg/s, over the window 1 deg/s reads still; EKF2's
    velocity of the static vehicle wanders over the shipped 0.05 m/s (the re-alignment on SITL paused on it)."""
    c = bundle(tmp_path, service={"autopilot": "px4", "stillness": PX4_STILLNESS})
    try:
        serve_until(c, lambda s: False, max_s=60.0)
        assert c.service.vehicle.still_for_s(c.service.clock.monotonic_s()) > 50.0
    finally:
        c.close()
    (tmp_path / "b").mkdir()
    d = bundle(tmp_path / "b", service={"autopilot": "px4", "stillness": {"max_rate_dps": 1.0}})
    longest = {"s": 0.0}

    def watch(s):
        longest["s"] = max(longest["s"], s.vehicle.still_for_s(s.clock.monotonic_s()))
        return False

    try:
        serve_until(d, watch, max_s=60.0)
        assert longest["s"] < 50.0
    finally:
        d.close()


def test_the_service_feeds_the_simulated_px4s_ekf2_through_odometry_after_620_is_unsupported(tmp_path):
    b = bundle(tmp_path, service={"autopilot": "px4", "stillness": PX4_STILLNESS})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda s: s.alignment_done())
        serve_until(b, lambda s: False, max_s=10.0)
        ap = b.autopilot
        assert any(c == mavlink.MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE for _, c, _ in ap.log.commands)
        assert ap.ekf2.ev_yaw and ap.ekf2.yaw_align and ap.ekf2.refused_frame == 0 and ap.ekf2.resets >= 1   # NED: an earth heading
        assert abs((ap.ekf2.yaw_deg - b.service.carried.heading_deg() + 180.0) % 360.0 - 180.0) < 1.0
    finally:
        b.close()


def test_our_odometry_has_the_finite_position_px4_needs_for_ned():
    mav = dialect.load().MAVLink(None, 1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
    o = injection.odometry(mav, 5, 90.0, 1.0, 2)
    assert all(math.isfinite(v) for v in (o.x, o.y, o.z)) and o.frame_id == mavlink.MAV_FRAME_LOCAL_NED


# ---- issue 28: what PX4 SITL showed (tests/sitl/px4_probe.py), and what the service now does about it ----

class _Links:
    """A link stub for the Injector: what it sends, fed to EKF2's EV yaw at the time it is sent."""

    def __init__(self, ekf2):
        self.mav = dialect.load().MAVLink(None, 1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
        self.ekf2 = ekf2
        self.now = 0.0

    def send(self, msg):
        if msg.get_type() == "ODOMETRY":
            w, _, _, z = msg.q
            yaw = math.degrees(2.0 * math.atan2(z, w))
            self.ekf2.sample(self.now, yaw, max(msg.pose_covariance[20], 0.05 ** 2), frame_ned=True, reset_counter=msg.reset_counter, gps=True)


def _px4_injector(strategy, ekf2):
    from types import SimpleNamespace

    from companion.northfinding.heading_carry import CarryModel, VerticalRateOffset
    from companion.service.injector import Injector

    settings = SimpleNamespace(injection_rate_hz=10.0, carry=CarryModel(1e-4, 1e-3, 1e-6), confirm_tolerance_deg=1.0, confirm_timeout_s=30.0)
    vehicle = SimpleNamespace(sysid=1, compid=1, attitude_yaw_rad=None, attitude_time_s=None, statustexts=[], moved_since=lambda t: False)
    link = _Links(ekf2)
    inj = Injector(settings, link, vehicle, lambda sev, text: None, lambda ok, detail: None, strategy)
    inj.px4_command_ok = False                          # PX4 answered 620 UNSUPPORTED: ODOMETRY
    return inj, link, VerticalRateOffset(0.0, 1e-5, 17)


def _run(inj, link, t0, t1, dt=0.1):
    t = t0
    while t < t1 - 1e-9:
        link.now = t
        link.ekf2.predict(t, dt)
        inj.periodic(t, inject=True)
        t += dt


def test_a_new_heading_after_a_gap_in_the_stream_reaches_ekf2_only_with_the_second_counter_change():
    """EKF2 stops EV yaw after 400 ms without a sample and resets to a new counter only while it fuses:
    what the service sent (one counter change) left a 90 deg change creeping; the second change 1 s later
    (autopilots.YAW_RESET_AGAIN_S) snaps it (SITL: 1.22 s to 1 deg, px4_probe.py realign)."""
    from companion.service.autopilots import PX4

    old = PX4()
    old.yaw_reset_again_s = None                         # the service before issue 28
    for strategy, snaps in ((old, False), (PX4(), True)):
        e = Ekf2EvYaw()
        inj, link, offset = _px4_injector(strategy, e)
        inj.new_heading(10.0, 0.5, offset, 0.0, "ok")
        _run(inj, link, 0.0, 10.0)
        assert abs(wrap(e.yaw_deg - 10.0)) < 0.1
        inj.drop("the vehicle moved while the turntable was turning")     # the stream stops: EV yaw stops
        _run(inj, link, 10.0, 11.0)
        assert not e.ev_yaw
        inj.new_heading(100.0, 0.5, offset, 11.0, "ok")
        _run(inj, link, 11.0, 14.0)
        assert (abs(wrap(e.yaw_deg - 100.0)) < 1.0) is snaps, (strategy.yaw_reset_again_s, e.yaw_deg)


def test_px4s_forwarding_buffer_drops_a_burst_and_passes_the_same_messages_paced():
    """PX4 passes what we send to the ground station's link through a buffer of two messages, one out per
    pass of that link's loop (sim ForwardBuffer, a radio link's 10 ms): a PARAM_REQUEST_LIST's 11 values
    beside an ODOMETRY and the status burst, sent at once (the service before issue 28), lose some;
    paced (autopilots.SEND_SPACING_S) all arrive."""
    from pymavlink import mavutil

    from companion.mavlink.link import MavlinkLink
    from companion.service.autopilots import SEND_SPACING_S
    from companion.service.param_server import ParamServer
    from companion.service.params import PARAMS, ServiceParams
    from sim.clock import VirtualClock
    from sim.px4_autopilot import FORWARD_PASS_RADIO_S, SimPx4Autopilot
    from sim.vehicle_heading import BaseHeading

    got = {}
    for spacing in (0.0, SEND_SPACING_S):
        link = MavlinkLink("udpin:127.0.0.1:0", 1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
        ap = SimPx4Autopilot(VirtualClock(), f"udpout:127.0.0.1:{link.bound_port}", BaseHeading(0.0), forward_pass_s=FORWARD_PASS_RADIO_S)
        gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{ap.gcs_port}", source_system=255, source_component=190, dialect=dialect.DIALECT)
        try:
            link.set_pacing(spacing)
            gcs.mav.send(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4))
            ap.poll(0.0)
            link.receive()
            params = ServiceParams(laps=1, target_sigma_deg=0.0, time_limit_s=0.0, method=1, auto_align=0, stationary_s=10.0,
                                   mount_yaw_deg=0.0, latitude_deg=45.0, fresh_heading_s=3600.0, inject=1, on_disturbance=0)
            server = ParamServer(params, None, link, lambda sev, text: None, lambda: False, lambda: 0.0, bytewise=True)
            request = gcs.mav.param_request_list_encode(1, 0)
            link.send(injection.odometry(link.mav, 1, 10.0, 1.0, 1))
            server.handle(request, allowed=True)
            for name in ("NF_STATE", "NF_PROG", "NF_QUAL", "NF_HDG", "NF_SIG", "NF_EKF_ERR"):
                link.send(link.mav.named_value_float_encode(0, name.encode(), 0.0))
            seen = set()
            t0 = time.monotonic()
            while time.monotonic() - t0 < 1.5:
                time.sleep(0.02)
                ap.poll(0.0)
                link.receive()
                while (m := gcs.recv_msg()) is not None:
                    if m.get_type() == "PARAM_VALUE" and m.get_srcComponent() == mavlink.MAV_COMP_ID_ONBOARD_COMPUTER:
                        seen.add(m.param_index)
            got[spacing] = (len(seen), ap.forward_buffer.dropped)
        finally:
            link.close()
            ap.close()
            gcs.close()
    assert got[0.0][0] < len(PARAMS) and got[0.0][1] > 0, got
    assert got[SEND_SPACING_S] == (len(PARAMS), 0), got


def _stillness_stream(events=(), seconds=30.0):
    """What the simulated PX4 sends on its companion link for `seconds`, read by a VehicleState at the
    given limit and judged sample by sample as the service did before issue 28."""
    from companion.mavlink.link import MavlinkLink
    from sim.autopilot import AutopilotEvent
    from sim.clock import VirtualClock
    from sim.px4_autopilot import SimPx4Autopilot
    from sim.vehicle_heading import BaseHeading

    link = MavlinkLink("udpin:127.0.0.1:0", 1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
    ap = SimPx4Autopilot(VirtualClock(), f"udpout:127.0.0.1:{link.bound_port}", BaseHeading(0.0),
                         events=[AutopilotEvent(*e) for e in events])
    msgs = []
    try:
        t = 0.0
        while t < seconds:
            ap.poll(t)
            time.sleep(0.0005)
            msgs.extend((t, m) for m in link.receive())
            t += 0.1
    finally:
        link.close()
        ap.close()
    return msgs


def _judge(msgs, limit_dps):
    from companion.service.vehicle_state import StillnessLimits, VehicleState

    v = VehicleState(StillnessLimits(max_rate_dps=limit_dps, max_speed_mps=PX4_STILLNESS["max_speed_mps"]), heartbeat_timeout_s=3.0)
    single = []
    for t, m in msgs:
        v.update(m, t)
        if m.get_type() == "ATTITUDE":
            single.append((t, max(abs(m.rollspeed), abs(m.pitchspeed)) > math.radians(limit_dps)))
    return v, single


def test_px4s_rate_noise_at_1_deg_s_is_motion_sample_by_sample_and_still_over_the_window():
    """PX4 SIH on the ground: single ATTITUDE samples over 1 deg/s about one in a hundred (px4_probe.py
    link: p99 0.94, max 1.24): the service's old rule paused on them (228 pauses in a run); the mean over
    0.2 s stays under 0.6 deg/s."""
    msgs = _stillness_stream()
    v, single = _judge(msgs, 1.0)
    assert sum(m for _, m in single) > 5                   # the old rule: motion, again and again
    assert v.still_for_s(30.0) > 25.0                      # the window: still since the start (heard at once)


def test_a_turn_of_the_px4_vehicle_is_motion_on_its_raw_gyro_within_the_window():
    """Safety: a turn about the vertical at 3 deg/s for 2 s (PX4 sends no RAW_IMU: HIGHRES_IMU's z) is
    motion, and so is arming."""
    msgs = _stillness_stream(events=[(12.0, "rotate", 3.0, 2.0), (22.0, "arm", 0.0, 0.0)], seconds=25.0)
    v, _ = _judge([(t, m) for t, m in msgs if t < 20.0], 1.0)
    from companion.service.vehicle_state import STILL_WINDOW_S

    assert v.moved_since(11.9) and 14.0 <= v.last_motion_s <= 14.0 + STILL_WINDOW_S + 0.2      # to its end and the window after
    assert v.still_for_s(20.0) > 5.0
    v2, _ = _judge(msgs, 1.0)
    assert v2.armed and v2.still_for_s(25.0) == 0.0


def test_in_progress_acks_keep_coming_within_qgcs_1p2_s_while_a_run_is_paused(tmp_path):
    """The vehicle is armed for 12 s mid-run (pause policy): the service pauses ("waiting for the vehicle
    to be disarmed, still and heard") and still acks the start IN_PROGRESS every 0.5 s (QGC gives up after
    1.2 s without one)."""
    b = bundle(tmp_path, service={"autopilot": "px4", "stillness": PX4_STILLNESS, "auto_align": {"enabled": False, "on_disturbance": "pause"}},
               autopilot={"events": [{"t_s": 15.0, "action": "arm"}, {"t_s": 27.0, "action": "disarm"}]})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda s: s.alignment_done())
        assert any("paused: waiting for the vehicle to be disarmed" in e for e in b.events)
        t = [tt for tt, m in b.ground_station.acks if m.result == mavlink.MAV_RESULT_IN_PROGRESS]
        end = next(tt for tt, m in b.ground_station.acks if m.result == mavlink.MAV_RESULT_ACCEPTED)
        assert t[0] < 15.0 and t[-1] > 27.0 and end > 27.0
        assert max(y - x for x, y in zip(t, t[1:])) <= 1.2
    finally:
        b.close()


def test_a_rate_stream_without_advancing_timestamps_is_judged_sample_by_sample():
    """Safety: a stream whose time stays 0 is never averaged over its past (a turn would vanish in it)."""
    from companion.service.vehicle_state import StillnessLimits, VehicleState

    mav = dialect.load().MAVLink(None, 1, 1)
    v = VehicleState(StillnessLimits(max_rate_dps=1.0), heartbeat_timeout_s=3.0)
    v.update(mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 3), 0.0)
    for i in range(500):
        v.update(mav.raw_imu_encode(0, 0, 0, -1000, 0, 0, 1, 0, 0, 0), 0.01 * i)      # still, time_usec 0
    assert v.last_motion_s is None
    v.update(mav.raw_imu_encode(0, 0, 0, -1000, 0, 0, round(math.radians(1.5) * 1000), 0, 0, 0), 5.0)   # 1.5 deg/s
    assert v.last_motion_s == 5.0
