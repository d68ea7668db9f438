"""What crosses ArduPilot's routing (our simulated autopilot drops ids outside its dialect, as ArduPilot does),
status a ground station can see, and one body with SITL's truth."""

import math

from svc_support import after, bundle, serve_until

from sim.vehicle_heading import BaseHeading, sitl_truth_listener
from companion.mavlink import enums as mavlink


def test_command_cancel_is_dropped_by_the_router_and_the_cancel_command_is_not(tmp_path):
    b = bundle(tmp_path, procedure={"laps": 3})
    try:
        seen = {}
        after(b, 1.0, lambda now: b.ground_station.start(laps=3))
        after(b, 30.0, lambda now: b.ground_station.command_cancel())
        after(b, 60.0, lambda now: seen.update(running=b.service.running, dropped=dict(b.autopilot.log.dropped_unknown)))
        after(b, 61.0, lambda now: b.ground_station.cancel())
        serve_until(b, lambda s: bool(s.outcomes), max_s=600.0)
        serve_until(b, lambda s: False, max_s=1.0)
        assert seen["running"] and "COMMAND_CANCEL" in seen["dropped"]
        assert "cancelled" in b.service.outcomes[-1].reason and b.service.clock.monotonic_s() < 70.0
        results = {(m.command, m.result) for _, m in b.ground_station.acks}
        assert (b.service.mav_cmds[1], mavlink.MAV_RESULT_ACCEPTED) in results and (b.service.mav_cmd_start, mavlink.MAV_RESULT_CANCELLED) in results
    finally:
        b.close()


def test_a_cancel_with_no_run_fails_with_a_reason(tmp_path):
    b = bundle(tmp_path)
    try:
        after(b, 1.0, lambda now: b.ground_station.cancel())
        serve_until(b, lambda s: False, max_s=3.0)
        assert [(m.command, m.result) for _, m in b.ground_station.acks] == [(b.service.mav_cmds[1], mavlink.MAV_RESULT_FAILED)]
        assert any("no run in progress" in t for _, _, t in b.ground_station.texts)
    finally:
        b.close()


def test_a_pause_is_announced_to_the_ground_station(tmp_path):
    b = bundle(tmp_path, service={"auto_align": {"enabled": False, "on_disturbance": "pause"}},
               autopilot={"events": [{"t_s": 30.0, "action": "arm"}, {"t_s": 50.0, "action": "disarm"}]})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda s: bool(s.outcomes), max_s=600.0)
        serve_until(b, lambda s: False, max_s=1.0)
        texts = [t for _, _, t in b.ground_station.texts]
        paused = [t for t in texts if t.startswith("NF: paused")]
        assert paused and "still" in paused[0]
        assert texts.index(paused[0]) < texts.index("NF: acquiring", texts.index(paused[0]))
        assert b.service.outcomes[-1].ok
    finally:
        b.close()


def test_sitl_truth_turns_the_simulated_rig():
    from pymavlink.dialects.v20 import ardupilotmega as apm

    truth = BaseHeading(101.25)
    listen = sitl_truth_listener(truth, mount_yaw_offset_deg=10.0)
    mav = apm.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = mav.simstate_encode(0.0, 0.0, math.radians(-30.0), 0.0, 0.0, 9.8, 0.0, 0.0, math.radians(2.0), 0, 0)
    msg._header = apm.MAVLink_header(msg.id, srcSystem=1, srcComponent=1)
    listen(msg)
    assert truth.heading_deg == 340.0 and abs(truth.rate_dps - 2.0) < 1e-12 and truth.source == "SIMSTATE"
    from sim.scenario import SimScenario
    from sim.world import SimWorld

    world = SimWorld(SimScenario(latitude_deg=35.26, true_heading_deg=101.25, profile="ideal", seed=1, sample_rate_hz=10.0),
                     base_heading=truth)
    assert abs(world.sensor_heading_deg() - 340.0) < 0.5
    block = world.acquire(10, 10.0)
    assert abs(block.gyro_dps[:, 2].mean() - (2.0 - 360.0 / 86164.0905 * math.sin(math.radians(35.26)))) < 1e-3
