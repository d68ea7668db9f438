"""`north-finder check-config` (companion/app/check_config.py): every problem of a config, each naming its
key, exit 0 / 2, --json, and nothing opened or written (issue 26: tools people expect)."""

import json
import os
from pathlib import Path

import pytest
import yaml

from companion.app.check_config import check_config
from companion.app.cli import main
from companion.domain.shipped import shipped_config_dir

SHIPPED = sorted(p.name for p in shipped_config_dir().glob("*.yaml") if p.name != "accel-table1.yaml")


def write(tmp_path: Path, base: str, change) -> Path:
    data = yaml.safe_load((shipped_config_dir() / base).read_text())
    change(data)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def seven_problems(d):
    d["site"]["latitude_deg"] = 95
    d["procedure"]["laps"] = 0
    d["procedure"]["lapz"] = 3
    del d["recordings_dir"]
    d["service"]["nmea"] = {"udp": "nohostport", "rate_hz": 50}
    d["service"]["web"] = {"port": "x"}


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_config_checks_ok(name, capsys):
    assert main(["check-config", "--config", str(shipped_config_dir() / name)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{shipped_config_dir() / name}: ok (hardware ")


def test_every_problem_is_reported_with_its_key_and_no_other(tmp_path, capsys):
    path = write(tmp_path, "sim.yaml", seven_problems)
    assert main(["check-config", "--config", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [
        f"{path}: site.latitude_deg: 95 deg is beyond +-89 deg: the horizontal Earth rate (Omega cos L) vanishes near the poles, so no heading can be found there",
        f"{path}: procedure.laps: must be >= 1, got 0",
        f"{path}: unknown key(s) procedure.lapz",
        f"{path}: service.nmea.rate_hz: must be <= 10.0, got 50",
        f"{path}: service.nmea.udp: must be HOST:PORT (port 1..65535) or null, got 'nohostport'",
        f"{path}: service.web.port: must be an integer, got 'x'",
        f"{path}: missing key recordings_dir",
        f"{path}: 7 problems",
    ]


def test_json_lists_the_keys(tmp_path, capsys):
    path = write(tmp_path, "sim.yaml", seven_problems)
    assert main(["check-config", "--config", str(path), "--json"]) == 2
    d = json.loads(capsys.readouterr().out)
    assert d["ok"] is False and d["complete"] is True and d["summary"] is None and d["north_finder_version"]
    assert [p["key"] for p in d["problems"]] == ["site.latitude_deg", "procedure.laps", "procedure.lapz", "service.nmea.rate_hz",
                                                "service.nmea.udp", "service.web.port", "recordings_dir"]
    assert main(["check-config", "--json"]) == 0
    ok = json.loads(capsys.readouterr().out)
    assert ok["ok"] is True and ok["problems"] == [] and ok["summary"]["hardware"] == "sim" and ok["summary"]["link"] == "sim"


def test_one_problem_is_the_same_message_run_gives(tmp_path, capsys):
    path = write(tmp_path, "sim.yaml", lambda d: d["procedure"].update(method="magic"))
    assert main(["check-config", "--config", str(path)]) == 2
    checked = capsys.readouterr().err.splitlines()
    assert main(["run", "--config", str(path)]) == 2
    assert capsys.readouterr().err.strip() == f"north-finder: error: {checked[0]}"
    assert checked[1] == f"{path}: 1 problem"


def test_a_section_that_is_not_a_mapping_and_missing_sections_are_each_reported(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("site: {latitude_deg: 48.0}\nprocedure: [1, 2]\nhardware: sim\n")
    report = check_config(path)
    assert report.complete and [(p.key, p.message) for p in report.problems] == [
        ("procedure", f"{path}: procedure must be a mapping, got list"),
        ("simulation", f"{path}: missing key simulation"),
        ("service", f"{path}: missing key service"),
        ("recordings_dir", f"{path}: missing key recordings_dir"),
    ]


def test_a_problem_of_a_whole_section_stops_the_check_and_says_so(tmp_path, capsys):
    """A real autopilot with a simulated rig in virtual time: the problem is the `simulation` section with
    `service.link`, no one key to repair; the check stops there and says more may follow."""
    path = write(tmp_path, "sim.yaml", lambda d: (d["service"].update(link="udpin:127.0.0.1:14550"), d["site"].update(latitude_deg=95)))
    report = check_config(path)
    assert not report.complete and [p.key for p in report.problems] == ["site.latitude_deg", "simulation"]
    assert main(["check-config", "--config", str(path)]) == 2
    assert capsys.readouterr().err.splitlines()[-1] == f"{path}: 2 problems; the check stopped there, more problems may follow it"
    path.write_text("site: [\n")
    report = check_config(path)
    assert not report.complete and len(report.problems) == 1 and "not valid YAML" in report.problems[0].message


def test_a_pi_config_is_checked_without_hardware_and_nothing_is_written(tmp_path, monkeypatch):
    """pi.yaml names a gyro on SPI, steppers on GPIO and a serial autopilot: none of them exists here, and
    none is opened; the recordings folder is not created."""
    import companion.app.cli as cli

    def refuse(*a, **k):
        raise AssertionError("check-config opened hardware or a link")

    for name in ("open_configured_rig", "open_link", "build_service", "open_gyro_bus", "open_accel_bus", "request_stepper_lines"):
        monkeypatch.setattr(cli, name, refuse)
    rec = tmp_path / "recordings"
    path = write(tmp_path, "pi.yaml", lambda d: d.update(recordings_dir=str(rec)))
    monkeypatch.chdir(tmp_path)
    before = sorted(os.listdir(tmp_path))
    assert main(["check-config", "--config", str(path)]) == 0
    assert sorted(os.listdir(tmp_path)) == before and not rec.exists()
