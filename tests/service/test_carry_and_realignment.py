"""The heading after an alignment: carried by the turntable's gyro (no feedback from the EKF), a
re-alignment that takes on EKF3, stillness that the EKF's yaw rate does not fool; against the simulated
autopilot, whose EKF model is what ArduSub SITL showed (sim/ekf3_yaw.py)."""

import dataclasses
import math

import pytest
from svc_support import bundle, finished, serve_until

from companion.northfinding.circular import wrap_180
from companion.mavlink import enums as mavlink
from sim.ekf3_yaw import Ekf3Yaw


def truth_error(b) -> float:
    return wrap_180(b.service.carried.heading_deg() - b.autopilot.true_yaw_deg)


def ekf_error(b) -> float:
    return wrap_180(b.autopilot.ekf.yaw_deg - b.service.carried.heading_deg())


def test_todays_carry_logic_runs_away_on_the_ekf_model():
    """Integrating ATTITUDE.yawspeed into what we inject (the carry before issue 18) on a static vehicle,
    after a 90 deg change of our heading: the EKF's yaw rate absorbs the change, the integral feeds it
    back, and the heading we inject ends tens of degrees from where it should stay. The assertion the
    new carry meets (within 1 deg) fails by far for the old logic."""
    ekf = Ekf3Yaw()
    ekf.see_yaw_source(6.0)
    ekf.fuse(100.0)
    injected, dt = 190.0, 0.1
    for _ in range(int(120 / dt)):
        ekf.predict(0.0, dt)
        ekf.fuse(injected)
        injected += ekf.reported_rate_dps(0.0) * dt
    assert abs(wrap_180(injected - 190.0)) > 20.0


@pytest.fixture
def aligned(tmp_path):
    b = bundle(tmp_path, procedure={"laps": 2})
    b.service.pending_start = None
    from companion.mavlink import commands as cmd

    b.service.run_alignment(cmd.StartRequest(1, None, None, None, "test"))
    serve_until(b, finished, max_s=60.0)
    yield b
    b.close()


def test_the_carried_heading_holds_on_a_static_vehicle_for_half_an_hour(aligned):
    b = aligned
    out = b.service.outcomes[-1]
    assert out.ok and out.accepted
    sigma0 = out.sigma_deg
    worst_ekf = 0.0
    for _ in range(30):
        serve_until(b, lambda s: False, max_s=60.0)
        worst_ekf = max(worst_ekf, abs(ekf_error(b)))
    now = b.service.clock.monotonic_s()
    sigma = b.service.injector.sigma_deg(now)
    carry_only = math.sqrt(sigma**2 - sigma0**2)
    drift = wrap_180(b.service.carried.heading_deg() - out.heading_deg)
    assert abs(truth_error(b)) < 3 * sigma and worst_ekf < 3 * sigma and worst_ekf < 0.5
    assert abs(drift) < 3 * carry_only and 0.3 < carry_only < 3.0
    assert abs(math.degrees(b.autopilot.ekf.core.reported_rate_dps(0.0) * math.pi / 180)) < 0.05
    vpe = b.autopilot.log.vpe
    assert vpe[-1][0] > now - 1.0


def test_the_carried_heading_follows_a_turning_vehicle_through_our_gyro(aligned):
    b = aligned
    ap = b.autopilot
    ap.rate_dps, ap.rate_until_s = 3.0, b.service.clock.monotonic_s() + 30.0
    serve_until(b, lambda s: False, max_s=60.0)
    out = b.service.outcomes[-1]
    turned = wrap_180(b.service.carried.heading_deg() - out.heading_deg)
    assert turned == pytest.approx(90.0, abs=0.5)
    assert abs(truth_error(b)) < 3 * b.service.injector.sigma_deg(b.service.clock.monotonic_s())
    assert abs(ekf_error(b)) < 1.0


def test_a_realignment_snaps_the_ekf_through_a_source_set_switch(aligned):
    b = aligned
    s = b.service
    s.params = dataclasses.replace(s.params, mount_yaw_deg=-90.0)
    first = s.outcomes[-1]
    b.ground_station.start(laps=1)
    serve_until(b, lambda x: len(x.outcomes) == 2, max_s=600.0)
    second = s.outcomes[-1]
    assert wrap_180(second.heading_deg - first.heading_deg) == pytest.approx(90.0, abs=3 * second.sigma_deg + 1)
    t_new = s.clock.monotonic_s()
    track = []
    while s.clock.monotonic_s() - t_new < 20.0:
        serve_until(b, lambda x: False, max_s=0.1)
        track.append((s.clock.monotonic_s() - t_new, wrap_180(b.autopilot.ekf.yaw_deg - second.heading_deg)))
    t_in = next(t for t, e in track if abs(e) <= 1.0)
    assert t_in < 1.5 and max(abs(e) for t, e in track if t >= t_in) < 1.0
    sets = [p for _, c, p in b.autopilot.log.commands if c == mavlink.MAV_CMD_SET_EKF_SOURCE_SET]
    assert sets[-2:] == [2.0, 1.0]
    assert s.outcomes[-1].accepted


def test_with_the_same_yaw_source_in_both_sets_the_ekf_only_slews(tmp_path):
    """EK3_SRC2_YAW = 6 (what setup-autopilot used to set): the switch resets nothing; the operator is
    told at connect that the parameter is wrong, and the EKF's reported yaw rate on the static vehicle
    does not count as motion."""
    from sim.autopilot import CONFIGURED_PARAMS

    b = bundle(tmp_path)
    try:
        b.autopilot.params = {**CONFIGURED_PARAMS, "EK3_SRC2_YAW": 6.0}
        from companion.mavlink import commands as cmd

        serve_until(b, lambda s: False, max_s=3.0)
        assert "EK3_SRC2_YAW" in b.service.autopilot_param_problems
        b.service.run_alignment(cmd.StartRequest(1, None, None, None, "test"))
        serve_until(b, finished, max_s=60.0)
        s = b.service
        s.params = dataclasses.replace(s.params, mount_yaw_deg=-90.0)
        still_before = s.vehicle.still_for_s(s.clock.monotonic_s())
        s.run_alignment(cmd.StartRequest(1, None, None, None, "test"))
        worst_rate = 0.0
        t0 = s.clock.monotonic_s()
        while s.clock.monotonic_s() - t0 < 20.0:
            serve_until(b, lambda x: False, max_s=0.5)
            worst_rate = max(worst_rate, abs(b.autopilot.ekf.core.reported_rate_dps(0.0)))
        assert abs(ekf_error(b)) > 10.0 and worst_rate > 1.0
        assert s.vehicle.still_for_s(s.clock.monotonic_s()) > still_before + 20.0
    finally:
        b.close()


def test_motion_while_the_turntable_turns_drops_the_heading(aligned):
    """A new alignment holds the heading (the turntable turns, our gyro cannot carry); the vehicle turns
    meanwhile: the held heading is dropped and nothing is injected until the new one."""
    b = aligned
    s = b.service
    b.ground_station.start(laps=1)
    t0 = s.clock.monotonic_s()
    b.autopilot.rate_dps, b.autopilot.rate_until_s = 2.0, t0 + 25.0
    serve_until(b, lambda x: len(x.outcomes) == 2, max_s=600.0)
    serve_until(b, lambda x: False, max_s=2.0)
    dropped = [t for t, _, text in b.ground_station.texts if "heading dropped" in text]
    assert len(dropped) == 1 and any("the vehicle moved while the turntable was turning" in e for e in b.events)
    new = next(t for t, _, text in b.ground_station.texts if t > dropped[0] and text.startswith("NF: heading"))
    sent = [v[0] for v in b.autopilot.log.vpe if dropped[0] + 0.3 < v[0] < new - 0.3]
    assert sent == [] and new - dropped[0] > 30.0
    assert s.outcomes[-1].ok and s.carried is not None


def test_noise_free_carry_does_not_move_the_heading(tmp_path):
    b = bundle(tmp_path, simulation={"profile": "ideal"})
    try:
        from companion.mavlink import commands as cmd

        b.service.run_alignment(cmd.StartRequest(1, None, None, None, "test"))
        serve_until(b, finished, max_s=60.0)
        h0 = b.service.carried.heading_deg()
        serve_until(b, lambda s: False, max_s=600.0)
        assert abs(wrap_180(b.service.carried.heading_deg() - h0)) < 1e-3
    finally:
        b.close()


@pytest.mark.parametrize("backlash_steps", [0, 3, 10])
def test_noise_free_with_backlash_tilt_and_temperature_the_vehicle_heading_is_right(tmp_path, backlash_steps):
    """The yaw-0 mark is the output shaft after a positive approach (the first move approaches too, from
    an unknown gear side); the vehicle's truth (the simulated autopilot's) does not follow the stage.
    Tolerance: a quarter of a yaw step (0.044 deg), the stage's resolution."""
    b = bundle(tmp_path, simulation={"profile": "ideal", "yaw_backlash_steps": backlash_steps})
    try:
        from companion.mavlink import commands as cmd

        out = b.service.run_alignment(cmd.StartRequest(1, None, None, None, "test"))
        step_deg = 360.0 / b.rig.world.yaw.steps_per_rev
        assert abs(wrap_180(out.heading_deg - b.autopilot.true_yaw_deg)) < step_deg / 4
        assert abs(wrap_180(out.heading_deg - out.truth_heading_deg)) < step_deg / 4
    finally:
        b.close()
