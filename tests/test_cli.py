"""The command line end to end (in-process, virtual time)."""

import json

from companion.app.cli import main


def test_simulate_then_replay_json(tmp_path, capsys):
    out = tmp_path / "rec"
    assert main(["simulate", "--profile", "tactical-mems", "--laps", "2", "--heading", "101.25", "--seed", "3",
                 "--out", str(out), "--dwell", "5", "--sample-rate", "20"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["replay", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("heading_deg", "laps", "per_lap_heading_deg", "method", "sigma_deg", "truth_heading_deg"):
        assert key in d
    assert d["method"] == "kalman" and d["laps"] == 2 and d["quality"] == "ok" and d["quality_reasons"] == []
    assert main(["replay", str(out), "--json", "--method", "paper"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["method"] == "paper" and d["quality"] == "ok" and d["sigma_deg"] > 0
    assert main(["replay", str(out)]) == 0
    text = capsys.readouterr().out
    assert "heading" in text and "truth" in text


def test_replay_of_a_bad_recording_exits_2_with_a_clear_message(tmp_path, capsys):
    (tmp_path / "r").mkdir()
    assert main(["replay", str(tmp_path / "r")]) == 2
    assert "recording.yaml: missing" in capsys.readouterr().err


def test_simulate_refuses_bad_arguments(tmp_path, capsys):
    assert main(["simulate", "--profile", "nope", "--laps", "1", "--heading", "0", "--seed", "1", "--out", str(tmp_path / "x")]) == 2
    assert "unknown noise profile" in capsys.readouterr().err
    assert main(["simulate", "--profile", "ideal", "--laps", "0", "--heading", "0", "--seed", "1", "--out", str(tmp_path / "y")]) == 2


def test_run_on_the_default_config_prints_heading_and_sigma(tmp_path, capsys, monkeypatch):
    """The default config end to end (one lap of it: the text, not the accuracy, is what is checked here)."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--laps", "1"]) == 0
    out = capsys.readouterr().out
    assert "heading" in out and "+-" in out and "truth" in out
    assert list((tmp_path / "north-finder-runs").glob("run-*/recording.yaml"))


def test_run_json(tmp_path, capsys):
    assert main(["run", "--laps", "1", "--json", "--out", str(tmp_path / "r")]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["recording"].startswith(str(tmp_path / "r")) and "heading_deg" in d
    assert d["autopilot_accepted"] is True and d["hardware"] == "sim"


def test_run_inject_for_keeps_injecting_then_says_the_yaw_is_unaided(tmp_path, capsys):
    assert main(["run", "--laps", "1", "--out", str(tmp_path / "r"), "--inject-for", "120"]) == 0
    out = capsys.readouterr().out
    assert "injecting the carried heading for 120 s; no further alignment" in out
    assert out.rstrip().splitlines()[-1].startswith("service stopping (done): injection ends")
    tlog = next((tmp_path / "r").glob("run-*/telemetry.tlog"))
    assert tlog.stat().st_size > 0


def test_run_inject_for_refuses_a_negative_time(tmp_path, capsys):
    assert main(["run", "--inject-for", "-1", "--out", str(tmp_path / "r")]) == 2
    assert capsys.readouterr().err == "north-finder: error: argument --inject-for: must be >= 0 s, got '-1' (see north-finder run --help)\n"


def test_long_commands_draw_progress_only_on_a_terminal(capsys, monkeypatch, tmp_path):
    from tests_support import GOLDEN, Terminal

    import companion.app.progress

    assert main(["replay", str(GOLDEN)]) == 0 and "\r" not in capsys.readouterr().err

    term = Terminal()
    monkeypatch.setattr(companion.app.progress.sys, "stderr", term)
    assert main(["allan", str(GOLDEN), "--no-plots", "--json"]) == 0
    assert term.text == ""
    assert main(["allan", str(GOLDEN), "--no-plots"]) == 0
    assert "allan: reading" in term.text and "100.0 %" in term.text
