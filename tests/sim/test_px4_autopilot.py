"""The simulated PX4 (sim/px4_autopilot.py) does what PX4's source does, and what our earlier PX4 path
sent fails against it: a REAL32 PARAM_SET of an INT32 parameter, an ODOMETRY with a NaN position."""

import math
import struct
import sys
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


def test_with_the_compass_on_a_heading_outside_the_gate_never_gets_in_and_without_it_snaps():
    e = Ekf2EvYaw()
    e.align_from_mag(0.0)                                  # the compass aligned the yaw (5 deg sigma)
    sigma_rad = math.radians(3.0)
    off_deg = math.degrees(HDG_GATE_SD * math.sqrt(e.var_rad2 + sigma_rad ** 2)) + 5.0
    for t in (9.9, 10.0):
        e.sample(t, off_deg, sigma_rad ** 2, frame_ned=True, reset_counter=1, gps=True)
    assert not e.ev_yaw and e.rejected == 1 and e.yaw_deg == 0.0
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
    stream(e, 10.1, 18.0, 100.0, 1)                       # 90 deg, same counter: rejected for 8 s (as on SITL)
    assert e.ev_yaw and abs(e.yaw_deg - 10.0) < 1e-6 and e.rejected > 70
    stream(e, 18.0, 18.15, 100.0, 2)                      # a new alignment's counter
    assert e.yaw_deg == 100.0 and e.resets == 2


def test_after_a_gap_of_400_ms_a_new_counter_snaps_nothing_and_the_new_heading_is_gated():
    e = Ekf2EvYaw()
    stream(e, 9.9, 12.0, 10.0, 1)
    e.predict(12.5, 0.5)                                  # no sample for 0.6 s: EV yaw stops
    assert not e.ev_yaw and e.stops == 1
    stream(e, 12.5, 14.0, 100.0, 2)
    assert abs(e.yaw_deg - 10.0) < 1e-6 and not e.ev_yaw and e.resets == 1


PX4_STILLNESS = {"max_rate_dps": 2.0}      # above PX4 SIH's ATTITUDE rate noise (tests/sitl/px4_harness.py)


def test_with_the_default_stillness_limit_px4s_rate_noise_never_reads_as_still(tmp_path):
    """The shipped configs wait for 10 s of stillness (auto_align.stationary_s) before they move the stages."""
    b = bundle(tmp_path, service={"autopilot": "px4"})
    longest = {"s": 0.0}

    def watch(s):
        longest["s"] = max(longest["s"], s.vehicle.still_for_s(s.clock.monotonic_s()))
        return False

    try:
        serve_until(b, watch, max_s=30.0)
        assert 0.0 < longest["s"] < 10.0
    finally:
        b.close()
    (tmp_path / "b").mkdir()
    c = bundle(tmp_path / "b", service={"autopilot": "px4", "stillness": PX4_STILLNESS})
    try:
        serve_until(c, lambda s: False, max_s=20.0)
        assert c.service.vehicle.still_for_s(c.service.clock.monotonic_s()) > 10.0
    finally:
        c.close()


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
