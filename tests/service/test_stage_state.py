"""A crash during a move leaves the yaw stage's position unknown: the service injects nothing and starts
nothing until the operator homes it; then the heading is right again."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from svc_support import fast_config_file, serve_until

from companion.app.cli import main
from companion.app.config import load_config
from companion.northfinding.circular import wrap_180
from companion.mavlink import enums as mavlink
from companion.storage.recording.journal import read_journal
from companion.app.runner import build_service
from companion.service.stage_state import StageState, read_stage_intent, read_stage_state

RUN = "import sys; from companion.app.cli import main; sys.exit(main(['run', '--config', sys.argv[1], '--json']))"


def config(tmp_path, profile="ideal"):
    return fast_config_file(tmp_path, simulation={"profile": profile}, auto_align=True)


def crash_while_moving(cfg, root):
    """SIGKILL while the yaw stage's intent is written and its arrival is not."""
    proc = subprocess.Popen([sys.executable, "-c", RUN, str(cfg)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONHASHSEED": "0"})
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None:
        for j in root.glob("run-*/journal.json"):
            try:
                d = json.loads(j.read_text())
            except ValueError:
                continue
            intent = read_stage_intent(root)
            if d["moving"] and d["positions_done"] >= 3 and intent is not None and intent[1] is not None:
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                return j.parent
        time.sleep(0.002)
    proc.kill()
    raise AssertionError("never caught the turntable moving")


def test_after_a_crash_mid_move_nothing_is_injected_until_homed_then_the_heading_is_right(tmp_path):
    cfg = config(tmp_path)
    run_dir = crash_while_moving(cfg, tmp_path / "runs")
    events = []
    b = build_service(load_config(cfg), on_event=events.append)
    try:
        s = b.service
        if s.stage.known:
            # the move arrived between the look and the kill: the stage is known where it arrived, and the
            # next alignment (automatic) is right without homing
            serve_until(b, lambda x: x.outcomes and x.alignment_done(), max_s=600.0)
            out = s.outcomes[-1]
            assert out.ok and abs(wrap_180(out.heading_deg - b.autopilot.true_yaw_deg)) < 0.05
            return
        assert "while the yaw stage moved from index" in s.stage.state.reason
        serve_until(b, lambda x: False, max_s=60.0)
        assert s.outcomes == [] and len(b.autopilot.log.vpe) == 0 and s.state == "stage_unknown"
        assert read_journal(run_dir).state == "abandoned"
        b.ground_station.start(laps=1)
        serve_until(b, lambda x: False, max_s=3.0)
        assert any("yaw stage position unknown" in t for _, _, t in b.ground_station.texts)
        assert [m.result for _, m in b.ground_station.acks] == [mavlink.MAV_RESULT_DENIED]
        named = b.ground_station.named["NF_STATE"][-1][1]
        assert named == mavlink.NORTH_FINDER_STATE_STAGE_UNKNOWN
        b.ground_station.homed()
        serve_until(b, lambda x: x.outcomes and x.alignment_done(), max_s=600.0)
        out = s.outcomes[-1]
        step_deg = 360.0 / b.rig.world.yaw.steps_per_rev
        assert out.ok and out.accepted and abs(wrap_180(out.heading_deg - b.autopilot.true_yaw_deg)) < step_deg / 4
        assert read_stage_state(tmp_path / "runs", None).yaw_known
    finally:
        b.close()


def test_homing_at_the_mark_from_the_command_line_with_the_service_stopped(tmp_path, capsys):
    cfg = config(tmp_path)
    run_dir = crash_while_moving(cfg, tmp_path / "runs")
    before = read_stage_state(tmp_path / "runs", None)
    assert main(["home", "--config", str(cfg)]) == 2
    assert "no home switch" in capsys.readouterr().err
    assert main(["home", "--config", str(cfg), "--at-mark"]) == 0
    said = "known" if before.yaw_known else "unknown: the service stopped (crash or power cut) while the yaw stage moved"
    assert f"yaw stage homed (was {said}" in capsys.readouterr().out
    assert read_journal(run_dir).state == "abandoned" and read_stage_state(tmp_path / "runs", None).yaw_known
    assert main(["run", "--config", str(cfg), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["autopilot_accepted"] and abs(wrap_180(d["heading_deg"] - d["truth_heading_deg"])) < 0.05


@pytest.mark.parametrize("corrupt", ["{", json.dumps({"format": "other", "version": 1})])
def test_an_unreadable_stage_file_counts_as_unknown(tmp_path, corrupt):
    from companion.service.stage_state import StageKeeper

    (tmp_path / "stage.json").write_text(corrupt)
    k = StageKeeper(tmp_path, "sim", lambda sev, text: None)
    assert not k.known and "unreadable" in k.state.reason


def test_a_version_1_stage_file_migrates_and_an_intent_without_arrival_reads_as_unknown(tmp_path):
    from companion.service.stage_state import StageKeeper, write_stage_state

    (tmp_path / "stage.json").write_text(json.dumps({"format": "north-finder-stage", "version": 1, "yaw_known": True,
                                                      "reason": "operator confirmation", "updated_wall_s": 1.0}))
    s = read_stage_state(tmp_path, None)
    assert s.yaw_known and s.yaw_index == 0 and s.homed_by == "operator" and s.moving_to is None
    k = StageKeeper(tmp_path, "pi", lambda sev, text: None)
    k.moving(0, 512)
    assert read_stage_intent(tmp_path) == (0, 512)
    after_crash = read_stage_state(tmp_path, None)
    assert not after_crash.yaw_known and "moved from index 0 to 512" in after_crash.reason
    k.arrived(512)
    assert read_stage_state(tmp_path, None).yaw_known and read_stage_state(tmp_path, None).yaw_index == 512
    k.lost("test")
    k.moving(512, 0)
    assert read_stage_intent(tmp_path) is None and not read_stage_state(tmp_path, None).yaw_known
    write_stage_state(tmp_path, StageState.known("x", "switch", 7))
    assert read_stage_state(tmp_path, None).yaw_index == 7


@pytest.mark.parametrize("field,value", [("yaw_index", 1.5), ("yaw_index", True), ("moving_to", "a"), ("homed_by", "magic")])
def test_a_stage_file_with_a_bad_field_is_refused_naming_it(tmp_path, field, value):
    from companion.domain.exceptions import RecordingFormatError
    from companion.service.stage_state import write_stage_state

    write_stage_state(tmp_path, StageState.known("x", "switch", 7))
    d = json.loads((tmp_path / "stage.json").read_text())
    d[field] = value
    (tmp_path / "stage.json").write_text(json.dumps(d))
    with pytest.raises(RecordingFormatError, match=field):
        read_stage_state(tmp_path, None)
