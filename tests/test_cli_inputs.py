"""Every command's flags validated: a bad value is one line on stderr naming the flag and the problem,
exit status 2, and nothing written (issue 14). The latitude rule is one rule everywhere."""

import pytest
import yaml

from companion.app.cli import main
from companion.app.config import load_config
from companion.domain.exceptions import ConfigError, RecordingFormatError
from companion.northfinding.earth_rate import MAX_ABS_LATITUDE_DEG, horizontal_earth_rate_dps, latitude_problem
from companion.storage.recording.reader import read_recording
from companion.service.params import PARAMS
from companion.domain.shipped import shipped_config_dir

SIM = ["simulate", "--profile", "ideal", "--laps", "1", "--heading", "10", "--seed", "1", "--dwell", "2", "--sample-rate", "10"]
POLE = "90 deg is beyond +-89 deg: the horizontal Earth rate (Omega cos L) vanishes near the poles, so no heading can be found there"


def _simulate(out, *extra):
    return SIM + ["--out", str(out), *extra]


@pytest.mark.parametrize("flags, line", [
    (["--latitude", "90"], f"argument --latitude: {POLE} (see north-finder simulate --help)"),
    (["--latitude", "95"], "argument --latitude: 95 deg is beyond +-89 deg: the horizontal Earth rate (Omega cos L) vanishes near "
                           "the poles, so no heading can be found there (see north-finder simulate --help)"),
    (["--latitude", "nan"], "argument --latitude: must be a finite number, got 'nan' (see north-finder simulate --help)"),
    (["--heading", "nan"], "argument --heading: must be a finite number, got 'nan' (see north-finder simulate --help)"),
    (["--heading", "inf"], "argument --heading: must be a finite number, got 'inf' (see north-finder simulate --help)"),
    (["--heading", "1e300"], "argument --heading: must be <= 360 deg, got '1e300' (see north-finder simulate --help)"),
    (["--seed", "-1"], "argument --seed: must be a whole number in 0..9223372036854775807, got '-1' (see north-finder simulate --help)"),
    (["--seed", "1.5"], "argument --seed: must be a whole number, got '1.5' (see north-finder simulate --help)"),
    (["--dwell", "0"], "argument --dwell: must be positive, got '0' (see north-finder simulate --help)"),
    (["--dwell", "-5"], "argument --dwell: must be positive, got '-5' (see north-finder simulate --help)"),
    (["--dwell", "nan"], "argument --dwell: must be a finite number, got 'nan' (see north-finder simulate --help)"),
    (["--sample-rate", "0"], "argument --sample-rate: must be positive, got '0' (see north-finder simulate --help)"),
    (["--sample-rate", "-10"], "argument --sample-rate: must be positive, got '-10' (see north-finder simulate --help)"),
    (["--sample-rate", "1e9"], "argument --sample-rate: must be <= 4000 Hz, got '1e9' (see north-finder simulate --help)"),
    (["--missed-step-probability", "2"], "argument --missed-step-probability: must be <= 0.5, got '2' (see north-finder simulate --help)"),
    (["--missed-step-probability", "-0.1"], "argument --missed-step-probability: must be >= 0, got '-0.1' (see north-finder simulate --help)"),
    (["--base-tilt", "nan", "0"], "argument --base-tilt: must be a finite number, got 'nan' (see north-finder simulate --help)"),
    (["--base-tilt", "0", "91"], "argument --base-tilt: must be <= 90 deg, got '91' (see north-finder simulate --help)"),
    (["--laps", "0"], "argument --laps: must be a whole number in 1..10000, got '0' (see north-finder simulate --help)"),
    (["--static-s", "-1"], "argument --static-s: must be positive, got '-1' (see north-finder simulate --help)"),
    (["--dwell", "0.1"], "--dwell with --sample-rate: 0.1 s at 10 Hz gives 1 samples per position; at least 2 are needed"),
    (["--sample-rate", "4000", "--dwell", "1000"], "--dwell with --sample-rate: 1000 s at 4000 Hz is 4,000,000 samples per position; "
                                                   "the simulator holds at most 2,000,000 (about 1.5 GB)"),
    (["--static-s", "1e9"], "--static-s with --sample-rate: 1e+09 s at 10 Hz is 10,000,000,000 samples per position; the simulator "
                            "holds at most 2,000,000 (about 1.5 GB)"),
])
def test_simulate_refuses_each_bad_flag_in_one_line_and_writes_nothing(tmp_path, capsys, flags, line):
    out = tmp_path / "rec"
    assert main(_simulate(out, *flags)) == 2
    captured = capsys.readouterr()
    assert captured.err == f"north-finder: error: {line}\n"
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("inputs") / "rec"
    assert main(_simulate(out)) == 0
    return out


@pytest.mark.parametrize("argv, line", [
    (["analyze", "{rec}", "--reference-deg", "nan"], "argument --reference-deg: must be a finite number, got 'nan' (see north-finder analyze --help)"),
    (["analyze", "{rec}", "--reference-deg", "inf"], "argument --reference-deg: must be a finite number, got 'inf' (see north-finder analyze --help)"),
    (["analyze", "{rec}", "--reference-deg", "-400"], "argument --reference-deg: must be >= -360 deg, got '-400' (see north-finder analyze --help)"),
    (["analyze", "{rec}", "--threshold-deg", "0"], "argument --threshold-deg: must be positive, got '0' (see north-finder analyze --help)"),
    (["analyze", "{rec}", "--threshold-deg", "nan"], "argument --threshold-deg: must be a finite number, got 'nan' (see north-finder analyze --help)"),
    (["analyze", "{rec}", "--max-laps", "0"], "argument --max-laps: must be a whole number in 1..200, got '0' (see north-finder analyze --help)"),
    (["analyze", "{rec}", "--max-laps", "1000000"], "argument --max-laps: must be a whole number in 1..200, got '1000000' (see north-finder analyze --help)"),
    (["replay", "{rec}", "--method", "bogus"], "argument --method: invalid choice: 'bogus' (choose from 'paper', 'kalman') (see north-finder replay --help)"),
    (["run", "--laps", "0"], "argument --laps: must be a whole number in 1..1000, got '0' (see north-finder run --help)"),
    (["run", "--inject-for", "nan"], "argument --inject-for: must be a finite number, got 'nan' (see north-finder run --help)"),
    (["run", "--inject-for", "9e18"], "argument --inject-for: must be <= 2.592e+06 s, got '9e18' (see north-finder run --help)"),
    (["setup-autopilot", "--timeout", "-1"], "argument --timeout: must be positive, got '-1' (see north-finder setup-autopilot --help)"),
    (["calibrate", "--samples", "0"], "argument --samples: must be a whole number in 1..10000, got '0' (see north-finder calibrate --help)"),
    (["calibrate", "--step", "-3"], "argument --step: must be a whole number in 1..1000000, got '-3' (see north-finder calibrate --help)"),
    (["bogus"], "argument command: invalid choice: 'bogus' (choose from 'run', 'simulate', 'replay', 'analyze', 'allan', 'calibrate', "
                "'setup-autopilot', 'check-config', 'hw-check', 'bench', 'home') (see north-finder --help)"),
])
def test_other_commands_refuse_each_bad_flag_in_one_line(recording, tmp_path, capsys, argv, line):
    before = sorted(p.name for p in recording.iterdir())
    assert main([a.format(rec=recording) for a in argv]) == 2
    assert capsys.readouterr().err == f"north-finder: error: {line}\n"
    assert sorted(p.name for p in recording.iterdir()) == before


def test_calibrate_refuses_a_step_too_coarse_for_the_fit(tmp_path, capsys):
    config = shipped_config_dir() / "emulated.yaml"
    assert main(["calibrate", "--config", str(config), "--out", str(tmp_path / "cal.yaml"), "--step", "100000"]) == 2
    assert capsys.readouterr().err == ("north-finder: error: --step 100000: gives 1 x 1 = 1 sweep points on 512-step roll/pitch "
                                       "stages; the ellipsoid fit (Eq. A1) needs a step of at most a third of a turn, 4 positions "
                                       "per stage: use 1..170\n")
    assert not (tmp_path / "cal.yaml").exists()


def test_the_latitude_rule_is_one_rule_for_cli_config_params_recordings_and_estimators(recording, tmp_path, capsys):
    assert latitude_problem(90.0) == POLE and latitude_problem(MAX_ABS_LATITUDE_DEG) is None
    nf_lat = next(p for p in PARAMS if p.name == "NF_LAT")
    assert (nf_lat.low, nf_lat.high) == (-MAX_ABS_LATITUDE_DEG, MAX_ABS_LATITUDE_DEG)

    cfg = yaml.safe_load((shipped_config_dir() / "sim.yaml").read_text())
    cfg["site"]["latitude_deg"] = 90
    (tmp_path / "polar.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError) as exc:
        load_config(tmp_path / "polar.yaml")
    assert str(exc.value) == f"{tmp_path / 'polar.yaml'}: site.latitude_deg: {POLE}"

    meta = yaml.safe_load((recording / "recording.yaml").read_text())
    meta["latitude_deg"] = 90
    polar = tmp_path / "polar-rec"
    polar.mkdir()
    (polar / "recording.yaml").write_text(yaml.safe_dump(meta))
    (polar / "samples.csv").write_bytes((recording / "samples.csv").read_bytes())
    with pytest.raises(RecordingFormatError) as exc:
        read_recording(polar)
    assert str(exc.value) == f"{polar / 'recording.yaml'}: latitude_deg {POLE}"
    for command in (["replay", str(polar), "--method", "paper"], ["analyze", str(polar), "--no-plots"]):
        assert main(command) == 2
        assert capsys.readouterr().err == f"north-finder: error: {polar / 'recording.yaml'}: latitude_deg {POLE}\n"

    with pytest.raises(ValueError, match=r"^latitude_deg 90 deg is beyond \+-89 deg"):
        horizontal_earth_rate_dps(90.0)


def test_the_edge_of_the_latitude_rule_is_accepted_end_to_end(tmp_path, capsys):
    out = tmp_path / "north"
    assert main(_simulate(out, "--latitude", "89", "--dwell", "5")) == 0
    assert read_recording(out).meta.latitude_deg == 89.0
    assert main(["replay", str(out)]) == 0
    assert "heading" in capsys.readouterr().out


@pytest.mark.parametrize("given, truth", [("-90", 270.0), ("-1e-20", 0.0), ("360", 0.0)])
def test_a_heading_within_the_limits_is_wrapped_into_0_360(tmp_path, given, truth):
    out = tmp_path / "rec"
    assert main(SIM[:5] + [f"--heading={given}"] + SIM[7:] + ["--out", str(out)]) == 0
    assert read_recording(out).meta.truth_heading_deg == pytest.approx(truth, abs=1e-9)


@pytest.mark.parametrize("argv, flag", [
    (["replay", ""], "directory"), (["analyze", " "], "directory"), (["allan", ""], "source"),
    (["simulate", "--profile", "ideal", "--laps", "1", "--heading", "0", "--seed", "1", "--out", ""], "--out"),
    (["simulate", "--profile", "", "--laps", "1", "--heading", "0", "--seed", "1", "--out", "x"], "--profile"),
    (["replay", ".", "--accel-calibration", ""], "--accel-calibration"), (["run", "--config", ""], "--config"),
    (["analyze", ".", "--out", ""], "--out"), (["home", "--at-mark", "--config", ""], "--config"),
])
def test_an_empty_path_is_refused_not_read_as_the_current_directory(argv, flag, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"north-finder: error: argument {flag}: must be a path, got ") and err.count("\n") == 1


def test_a_path_with_a_nul_character_is_refused(capsys):
    assert main(["replay", "a\0b"]) == 2
    assert "argument directory: a path cannot hold a NUL character" in capsys.readouterr().err
