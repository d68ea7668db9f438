"""`replay`/`analyze --gyro-part NAME | --gyro-g-sensitivity X` (issue 26: third-party recordings): a
recording whose `sensors` block names no gyro part and no g-sensitivity is refused with a message naming
both flags and the recording.yaml key; either flag supplies it, with the same heading as the recording
that states the same figure."""

import json
import shutil
from pathlib import Path

import pytest
import yaml

from companion.app.cli import main

DATA = Path(__file__).resolve().parent / "data"


def stripped(tmp_path: Path, name: str) -> tuple[Path, float]:
    """A copy of a golden recording without sensors.gyro_g_sensitivity_dps_per_g, and the figure it had."""
    out = tmp_path / name
    shutil.copytree(DATA / name, out)
    meta = yaml.safe_load((out / "recording.yaml").read_text())
    g = meta["sensors"].pop("gyro_g_sensitivity_dps_per_g")
    (out / "recording.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    return out, g


def replay_json(capsys, *argv) -> tuple[int, dict]:
    status = main(["replay", *argv, "--json"])
    return status, json.loads(capsys.readouterr().out)


def test_the_refusal_names_both_flags_and_the_key(tmp_path, capsys):
    rec, _ = stripped(tmp_path, "golden-recording")
    assert main(["replay", str(rec)]) == 2
    err = capsys.readouterr().err
    assert "sensors.gyro_g_sensitivity_dps_per_g" in err and "sensors.gyro " in err and "recording.yaml" in err
    assert "--gyro-g-sensitivity X" in err and "--gyro-part NAME" in err and "mpu9250, icm42688p, adis16470" in err


def test_the_figure_supplied_by_flag_gives_the_recordings_own_heading(tmp_path, capsys):
    rec, g = stripped(tmp_path, "golden-recording")
    status, own = replay_json(capsys, str(DATA / "golden-recording"))
    assert status == 0 and "gyro_prior" not in own
    status, got = replay_json(capsys, str(rec), "--gyro-g-sensitivity", repr(g))
    assert status == 0 and got["heading_deg"] == own["heading_deg"] and got["sigma_deg"] == own["sigma_deg"]
    assert got["gyro_prior"] == f"g-sensitivity prior from --gyro-g-sensitivity: {g:g} deg/s/g (the recording gives neither)"


def test_a_part_supplies_its_data_sheet_figure_and_says_so(tmp_path, capsys):
    rec, _ = stripped(tmp_path, "golden-recording")
    status, by_part = replay_json(capsys, str(rec), "--gyro-part", "ADIS16470")
    status_fig, by_figure = replay_json(capsys, str(rec), "--gyro-g-sensitivity", "0.009")
    assert status == status_fig == 0 and by_part["heading_deg"] == by_figure["heading_deg"]
    assert by_part["gyro_prior"].startswith("g-sensitivity prior from --gyro-part adis16470: ADIS16470 data sheet 0.009 deg/s/g")
    assert main(["replay", str(rec), "--gyro-part", "adis16470"]) == 0
    assert "north-finder: note: g-sensitivity prior from --gyro-part adis16470" in capsys.readouterr().err


def test_the_flag_replaces_what_the_recording_gives_and_says_what_it_gave(tmp_path, capsys):
    status, got = replay_json(capsys, str(DATA / "golden-recording"), "--gyro-g-sensitivity", "0.009")
    _, part = replay_json(capsys, str(DATA / "golden-recording"), "--gyro-part", "adis16470")
    assert status == 0 and got["heading_deg"] == part["heading_deg"]
    assert got["gyro_prior"].endswith("(the recording gives gyro_g_sensitivity_dps_per_g 0.0005773502691896258)")


@pytest.mark.parametrize("argv, message", [
    (["--gyro-part", "l3gd20"], "argument --gyro-part: unknown gyro part 'l3gd20'; known: mpu9250, icm42688p, adis16470"),
    (["--gyro-g-sensitivity", "-1"], "argument --gyro-g-sensitivity: must be >= 0 deg/s/g, got '-1'"),
    (["--gyro-g-sensitivity", "nan"], "argument --gyro-g-sensitivity: must be a finite number, got 'nan'"),
    (["--gyro-part", "mpu9250", "--gyro-g-sensitivity", "0.1"], "argument --gyro-g-sensitivity: not allowed with argument --gyro-part"),
])
def test_bad_flags_are_one_line_naming_the_flag(argv, message, capsys):
    for command in ("replay", "analyze"):
        assert main([command, str(DATA / "golden-recording"), *argv]) == 2
        assert message in capsys.readouterr().err


def test_analyze_of_a_carousel_recording_takes_the_flag(tmp_path, capsys):
    rec, g = stripped(tmp_path, "golden-recording-v2")
    assert main(["analyze", str(rec), "--no-plots", "--json", "--out", str(tmp_path / "a")]) == 2
    assert "--gyro-g-sensitivity X" in capsys.readouterr().err
    assert main(["analyze", str(rec), "--no-plots", "--json", "--out", str(tmp_path / "b"), "--gyro-g-sensitivity", repr(g)]) == 0
    got = json.loads(capsys.readouterr().out)
    assert main(["analyze", str(DATA / "golden-recording-v2"), "--no-plots", "--json", "--out", str(tmp_path / "c")]) == 0
    own = json.loads(capsys.readouterr().out)
    assert got["heading_deg"] == own["heading_deg"]
