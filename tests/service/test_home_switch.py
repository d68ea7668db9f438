"""The yaw stage's home switch from the service: HOMED param1 = 2, the real gpiod driver on an emulated
line, `north-finder home`, a switch that is never found, and the switch's repeatability in sigma."""

import math

import pytest
import yaml
from svc_support import after, bundle, fast_config_file, serve_until

from companion.app.cli import main
from companion.app.config import load_config
from companion.hardware.home_switch import GpioHomeSwitch
from companion.mavlink import enums as mavlink
from companion.northfinding.circular import wrap_180
from companion.app.runner import build_service
from companion.service.stage_state import StageState, read_stage_state, write_stage_state
from companion.domain.shipped import shipped_config_dir

SWITCH = {"yaw": {"offset_steps": 40, "window_steps": 30, "repeatability_sd_steps": 0.1}}


def _unknown(tmp_path):
    write_stage_state(tmp_path / "runs", StageState.unknown("never homed"))


def test_homed_2_runs_the_switch_search_then_a_run_is_right_and_sigma_has_the_switch_s_repeatability(tmp_path):
    _unknown(tmp_path)
    b = bundle(tmp_path, simulation={"profile": "ideal", "yaw_backlash_steps": 3, "home_switches": SWITCH})
    try:
        s = b.service
        b.rig.world.yaw.motor_steps, b.rig.world.yaw.output_steps = 700, 700.0
        assert s.state == "stage_unknown"
        after(b, 1.0, lambda now: b.ground_station.homed(2.0))
        serve_until(b, lambda x: x.stage.known and not x.running, max_s=120.0)
        serve_until(b, lambda x: False, max_s=2.0)
        results = [m.result for _, m in b.ground_station.acks]
        assert results == [mavlink.MAV_RESULT_IN_PROGRESS, mavlink.MAV_RESULT_ACCEPTED] and s.state == "idle" and s.stage.state.homed_by == "switch"
        assert any("homing" in t for _, _, t in b.ground_station.texts)
        assert (b.rig.world.yaw.output_steps + 3.0) % 2048 == 0 and read_stage_state(tmp_path / "runs", None).yaw_index == 0
        b.ground_station.start(laps=1)
        serve_until(b, lambda x: x.alignment_done(), max_s=3600.0)
        out = s.outcomes[-1]
        assert out.ok and abs(wrap_180(out.heading_deg - b.autopilot.true_yaw_deg)) < 0.05
        assert out.sigma_parts_deg["home_repeatability"] == 360.0 * 0.1 / 2048
    finally:
        b.close()


@pytest.mark.parametrize("param1,text", [(2.0, "no yaw home switch"), (0.5, "homed: param1 1 (at mark) or 2 (switch)")])
def test_homed_2_without_a_switch_or_a_bad_param1_is_denied(tmp_path, param1, text):
    b = bundle(tmp_path)
    try:
        after(b, 1.0, lambda now: b.ground_station.homed(param1))
        serve_until(b, lambda x: False, max_s=3.0)
        assert [m.result for _, m in b.ground_station.acks] == [mavlink.MAV_RESULT_DENIED]
        assert any(text in t for _, _, t in b.ground_station.texts)
    finally:
        b.close()


def test_a_switch_never_found_leaves_the_stage_unknown_and_nothing_injected(tmp_path):
    _unknown(tmp_path)
    b = bundle(tmp_path, simulation={"profile": "ideal", "home_switches": SWITCH},
               service={"auto_align": {"enabled": True, "stationary_s": 5.0}})
    try:

        class Dead:
            def active(self):
                return False

        spec = b.rig.home_switches["yaw"][1]
        b.rig.home_switches["yaw"] = (Dead(), spec)
        serve_until(b, lambda x: bool(x.outcomes), max_s=600.0)
        out = b.service.outcomes[-1]
        assert not out.ok and "home switch not found" in out.reason
        assert b.service.state == "stage_unknown" and not b.service.stage.known and len(b.autopilot.log.vpe) == 0
        steps = b.rig.world.yaw.motor_steps
        serve_until(b, lambda x: False, max_s=120.0)
        assert len(b.service.outcomes) == 1 and b.rig.world.yaw.motor_steps == steps, "automatic starts tried the dead switch again"
    finally:
        b.close()


def _emulated_config(tmp_path):
    def edit(d):
        d["pi"]["sample_rate_hz"] = 20.0
        d["pi"]["steppers"]["yaw"]["home_switch"] = {"line": 26, "offset_steps": 40, "repeatability_sd_deg": 0.02}

    return fast_config_file(tmp_path, "emulated.yaml", simulation={"home_switches": SWITCH}, auto_align=True, edit=edit, name="emu.yaml")


def test_the_real_gpiod_driver_homes_an_emulated_rig_at_the_start_of_a_run(tmp_path):
    """(tactical-mems: the emulated ideal profile reads as a stuck gyro to the sampler's check)"""
    cfg = _emulated_config(tmp_path)
    _unknown(tmp_path)
    b = build_service(load_config(cfg))
    try:
        switch, spec = b.rig.home_switches["yaw"]
        assert isinstance(switch, GpioHomeSwitch) and spec.repeatability_sd_deg == 0.02
        b.rig.world.yaw.motor_steps, b.rig.world.yaw.output_steps = 1500, 1500.0
        serve_until(b, lambda x: x.alignment_done(), max_s=3600.0)
        out = b.service.outcomes[-1]
        assert out.ok and abs(wrap_180(out.heading_deg - b.autopilot.true_yaw_deg)) < 3 * out.sigma_deg
        assert b.service.stage.state.homed_by == "switch" and (b.rig.world.yaw.output_steps + 3.0) % 2048 == 0
        assert switch.request.reads > 100
        assert out.sigma_parts_deg["home_repeatability"] == 0.02
    finally:
        b.close()


def test_north_finder_home_searches_the_switch_with_the_service_stopped(tmp_path, capsys):
    d = yaml.safe_load((shipped_config_dir() / "sim.yaml").read_text())
    d["simulation"]["home_switches"] = SWITCH
    d["recordings_dir"] = str(tmp_path / "runs")
    cfg = tmp_path / "svc.yaml"
    cfg.write_text(yaml.safe_dump(d))
    _unknown(tmp_path)
    assert main(["home", "--config", str(cfg)]) == 0
    assert "yaw stage homed (home switch, edge found after" in capsys.readouterr().out
    state = read_stage_state(tmp_path / "runs", None)
    assert state.yaw_known and state.homed_by == "switch" and state.yaw_index == 0 and state.moving_to is None
    assert not math.isnan(state.updated_wall_s)


def test_home_measure_turn_measures_a_63_684_gear_through_the_real_drivers(tmp_path, capsys):
    """The emulated rig's yaw gear is 63.684:1 (many 28BYJ-48s); the config says 64 (the data sheet)."""
    import re

    d = yaml.safe_load(_emulated_config(tmp_path).read_text())
    d["simulation"]["yaw_gear_ratio"] = 63.68395
    p = tmp_path / "gear.yaml"
    p.write_text(yaml.safe_dump(d))
    _unknown(tmp_path)
    assert main(["home", "--config", str(p), "--measure-turn"]) == 0
    said = capsys.readouterr().out
    measured = float(re.search(r"gear ratio ([0-9.]+):1", said).group(1))
    assert "one turn of the yaw stage: 2038 steps (configured 2048.0)" in said and abs(measured - 63.684) <= 64.0 / 2048
    state = read_stage_state(tmp_path / "runs", None)
    assert state.yaw_known and state.homed_by == "switch" and state.yaw_index == 0


def test_a_noise_free_run_on_a_63_684_stage_configured_so_is_right(tmp_path):
    b = bundle(tmp_path, simulation={"profile": "ideal", "yaw_backlash_steps": 3, "yaw_gear_ratio": 63.68395})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda x: x.alignment_done(), max_s=3600.0)
        out = b.service.outcomes[-1]
        assert out.ok and abs(wrap_180(out.heading_deg - b.autopilot.true_yaw_deg)) < 0.05
    finally:
        b.close()


@pytest.mark.parametrize("approach_steps,bound", [(16, None), (32, 0.05)])
def test_a_backlash_larger_than_the_yaw_approach_is_not_taken_up(tmp_path, approach_steps, bound):
    """20 steps of backlash (3.5 deg, a worn 28BYJ-48) and the ordered schedule (reversals at every other
    position): the default 16-step approach leaves the backlash on either side and the noise-free heading
    is off; procedure.yaw_approach_steps 32 takes it up."""
    def ordered(d):
        d["procedure"].pop("dwell_s")
        d["procedure"].update({"schedule": "ordered", "schedule_noise": {"white_noise_dps_rthz": 0.0025, "bias_instability_dps": 2.78e-4},
                               "yaw_approach_steps": approach_steps})

    b = build_service(load_config(fast_config_file(tmp_path, simulation={"profile": "ideal", "yaw_backlash_steps": 20}, edit=ordered)))
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda x: x.alignment_done(), max_s=3600.0)
        out = b.service.outcomes[-1]
        error = abs(wrap_180(out.heading_deg - b.autopilot.true_yaw_deg))
        assert out.ok and (error > 0.3 if bound is None else error < bound), error
    finally:
        b.close()


def test_homed_2_on_a_known_idle_stage_homes_it_and_while_a_heading_is_carried_it_is_refused(tmp_path):
    """MAV_CMD_NORTH_FINDER_HOMED 2 from any ground station at any time is checked, never a crash: on a known
    stage with nothing carried the switch search runs (idle -> homing -> idle); while a heading is carried
    (injecting) the search would turn the stage under the carry, which reads the turntable's z gyro at the
    mark, so it is refused with the reason and the heading stays. (Before: "service state idle -> homing is
    not in the transition table" killed the service; seen on PX4 SITL 2026-12-24 with HOMED 2 while injecting.)"""
    b = bundle(tmp_path, simulation={"home_switches": SWITCH}, procedure={"laps": 1})
    try:
        s = b.service
        after(b, 3.0, lambda now: b.ground_station.homed(2.0))
        serve_until(b, lambda x: len(b.ground_station.acks) >= 2 and not x.running, max_s=120.0)
        assert [m.result for _, m in b.ground_station.acks] == [mavlink.MAV_RESULT_IN_PROGRESS, mavlink.MAV_RESULT_ACCEPTED]
        assert s.state == "idle" and s.stage.known and s.stage.state.homed_by == "switch"
        b.ground_station.start(laps=1)
        serve_until(b, lambda x: x.alignment_done(), max_s=3600.0)
        assert s.state == "injecting" and s.injector.carried is not None
        heading = s.injector.carried.heading_deg()
        n = len(b.ground_station.acks)
        b.ground_station.homed(2.0)
        serve_until(b, lambda x: len(b.ground_station.acks) > n, max_s=10.0)
        serve_until(b, lambda x: False, max_s=2.0)
        assert [m.result for _, m in b.ground_station.acks[n:]] == [mavlink.MAV_RESULT_TEMPORARILY_REJECTED]
        assert any("homing refused: a heading is carried" in t for _, _, t in b.ground_station.texts)
        assert s.state == "injecting" and abs(wrap_180(s.injector.carried.heading_deg() - heading)) < 0.01
    finally:
        b.close()
