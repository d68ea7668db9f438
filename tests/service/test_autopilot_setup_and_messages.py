"""setup-autopilot, the dialect's ids, and the injection messages for both autopilots."""

import math
import re
from pathlib import Path

import pymavlink
import pytest
import yaml
from svc_support import after, bundle, serve_until

from companion.app.cli import main
from companion.mavlink import dialect, injection
from companion.mavlink import enums as mavlink
from companion.domain.shipped import shipped_config_dir


def factory_config(tmp_path):
    d = yaml.safe_load((shipped_config_dir() / "sim.yaml").read_text())
    d["simulated_autopilot"]["params"] = "factory"
    p = tmp_path / "factory.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_setup_autopilot_reads_and_only_sets_when_asked(tmp_path, capsys):
    cfg = factory_config(tmp_path)
    assert main(["setup-autopilot", "--config", str(cfg)]) == 3
    out = capsys.readouterr().out
    assert "WRONG VISO_TYPE" in out and "--apply" in out
    assert main(["setup-autopilot", "--config", str(cfg), "--apply"]) == 0
    out = capsys.readouterr().out
    assert "(set to 6)" in out and "reboot the autopilot" in out


def test_the_service_reports_wrong_autopilot_parameters(tmp_path):
    b = bundle(tmp_path, autopilot={"params": "factory"})
    try:
        serve_until(b, lambda s: False, max_s=4.0)
        assert set(b.service.autopilot_param_problems) == {"VISO_TYPE", "EK3_SRC1_YAW", "EK3_SRC2_YAW", "VISO_YAW_M_NSE"}
        assert any("VISO_TYPE=0" in t for _, _, t in b.ground_station.texts)
    finally:
        b.close()


def test_a_rebooted_autopilot_takes_our_yaw_again(tmp_path):
    b = bundle(tmp_path)
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda s: s.alignment_done())
        after(b, 5.0, lambda now: b.autopilot.reboot(now))
        serve_until(b, lambda s: False, max_s=30.0)
        assert b.autopilot.boots == 2 and b.autopilot.ekf.aligned
        assert abs(b.autopilot.ekf.yaw_deg - b.service.carried.heading_deg()) < 0.5
        assert any("rebooted" in e for e in b.events)
    finally:
        b.close()


def test_dialect_ids_do_not_collide_with_any_shipped_dialect():
    d = dialect.load()
    ours_msgs = {d.MAVLINK_MSG_ID_NORTH_FINDER_STATUS}
    ours_cmds = {d.MAV_CMD_NORTH_FINDER_START}
    xml_dir = Path(pymavlink.__file__).parent / "dialects" / "v20"
    for xml in xml_dir.glob("*.xml"):
        text = xml.read_text()
        msgs = {int(m) for m in re.findall(r'<message id="(\d+)"', text)}
        assert not (msgs & ours_msgs), xml.name
        for block in re.findall(r'<enum name="MAV_CMD">(.*?)</enum>', text, re.S):
            assert not ({int(v) for v in re.findall(r'value="(\d+)"', block)} & ours_cmds), xml.name
    assert d.MAVLink_command_cancel_message.id == d.MAVLINK_MSG_ID_COMMAND_CANCEL


def test_vision_position_estimate_content():
    mav = dialect.load().MAVLink(None, 1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
    msg = injection.vision_position_estimate(mav, 123456, 350.0, 2.0, 3)
    assert (msg.x, msg.y, msg.z, msg.roll, msg.pitch) == (0, 0, 0, 0, 0)
    assert math.isclose(msg.yaw, math.radians(-10.0))
    assert math.isclose(msg.covariance[20], math.radians(2.0) ** 2, rel_tol=1e-6)
    assert all(c == 0 for i, c in enumerate(msg.covariance) if i != 20) and msg.reset_counter == 3 and msg.usec == 123456


def test_px4_command_and_odometry_content():
    mav = dialect.load().MAVLink(None, 1, mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
    c = injection.external_attitude_command(mav, 1, 1, 101.25, 0.8)
    assert c.command == mavlink.MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE and c.param3 == 101.25 and math.isclose(c.param7, 0.8, rel_tol=1e-6)
    o = injection.odometry(mav, 5, 90.0, 1.0, 2)
    assert o.frame_id == mavlink.MAV_FRAME_LOCAL_NED and o.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_VISION and (o.x, o.y, o.z) == (0, 0, 0)   # finite: PX4's NED frame
    assert math.isclose(o.q[0], math.cos(math.radians(45))) and math.isclose(o.q[3], math.sin(math.radians(45)))
    assert math.isclose(o.pose_covariance[20], math.radians(1.0) ** 2, rel_tol=1e-6) and math.isnan(o.pose_covariance[0])


def test_run_with_px4_says_once_at_start_what_px4_sitl_did_not_show(tmp_path):
    b = bundle(tmp_path, service={"autopilot": "px4"})
    try:
        serve_until(b, lambda s: False, max_s=2.0)
        said = [e for e in b.events if "PX4 SITL" in e]
        assert said == ["service.autopilot px4: tested against PX4 SITL (SIH on the ground, the carried heading for an hour), not on a "
                        "vehicle; service.stillness must sit above the vehicle's rate noise and EKF2's velocity wander (docs/service.md, "
                        "Measured on PX4 SITL)"]
    finally:
        b.close()


@pytest.mark.parametrize("autopilot,says,not_says", [("px4", "PX4 EKF2", "ArduSub"), ("ardupilot", "ArduSub EKF3", "PX4")])
def test_stopping_while_injecting_says_what_this_autopilot_s_ekf_does_next(tmp_path, autopilot, says, not_says):
    """Seen on PX4 SITL: the stop's log line spoke of ArduSub's EKF3 to a PX4 operator."""
    b = bundle(tmp_path, service={"autopilot": autopilot})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda s: s.carried is not None, max_s=600.0)
        b.service.shutdown("SIGTERM")
        stop = [e for e in b.events if e.startswith("service stopping (SIGTERM)")]
        assert len(stop) == 1 and says in stop[0] and not_says not in stop[0]
    finally:
        b.close()


def test_run_with_ardupilot_has_no_firmware_caveat(tmp_path):
    b = bundle(tmp_path)
    try:
        serve_until(b, lambda s: False, max_s=2.0)
        assert not [e for e in b.events if "not tested against" in e]
    finally:
        b.close()
