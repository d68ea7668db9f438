"""calibrate, hw-check and run through the real drivers on emulated devices (hardware: emulated)."""

import json

import pytest
import yaml

from companion.storage.calibration_file import load_accel_calibration
from companion.app.cli import main
from companion.app.config import load_config
from companion.domain.shipped import shipped_config_dir
from sim.world import SimWorld


def emulated_config(tmp_path, **procedure):
    d = yaml.safe_load((shipped_config_dir() / "emulated.yaml").read_text())
    d["simulation"]["sample_rate_hz"] = 20.0
    d["pi"]["sample_rate_hz"] = 20.0
    d["procedure"] = {"method": "kalman", "schedule": "paper", "dwell_s": 3.0, "laps": 1, "settle_s": 0.5, **procedure}
    d["recordings_dir"] = str(tmp_path / "runs")
    path = tmp_path / "emulated.yaml"
    path.write_text(yaml.safe_dump(d))
    return path


def test_hw_check_on_emulated_devices_passes(tmp_path, capsys):
    assert main(["hw-check", "--config", str(emulated_config(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "WHO_AM_I 0x71" in out and "ids 0xAD 0x1D 0xED" in out and "all parts answered" in out


def test_hw_check_refuses_the_pure_simulator(capsys):
    assert main(["hw-check"]) == 2
    assert "hardware: sim" in capsys.readouterr().err


def test_calibrate_writes_a_calibration_the_pipeline_reads_and_keeps_a_history(tmp_path, capsys):
    cfg = emulated_config(tmp_path)
    out = tmp_path / "cal" / "accel.yaml"
    assert main(["calibrate", "--config", str(cfg), "--out", str(out), "--step", "80", "--samples", "10", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["points"] == 49 and not d["slope_measured"]
    model = load_accel_calibration(out)
    truth = SimWorld(load_config(cfg).simulation).accel_model  # the emulated unit's own calibration, not Table 1
    assert truth != load_accel_calibration()
    t = d["temp_c"]
    for got, want in zip(model.offset_g(t), truth.offset_g(t)):
        assert abs(got - want) < 5e-4
    assert main(["calibrate", "--config", str(cfg), "--out", str(out), "--step", "80", "--samples", "10", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["calibrations_total"] == 2


def test_calibrate_keeps_a_corrupt_history_and_names_it(tmp_path, capsys):
    out = tmp_path / "accel.yaml"
    hist = tmp_path / "accel.history.yaml"
    hist.write_text("format: north-finder-accel-calibration-history\nversion: 1\ncalibrations: [{temp_c: hot}]\n")
    assert main(["calibrate", "--config", str(emulated_config(tmp_path)), "--out", str(out), "--step", "80"]) == 2
    assert "accel.history.yaml" in capsys.readouterr().err
    assert "hot" in hist.read_text() and not out.exists()


def test_run_through_the_drivers(tmp_path, capsys):
    assert main(["run", "--config", str(emulated_config(tmp_path)), "--json", "--out", str(tmp_path / "r")]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["hardware"] == "emulated" and d["laps"] == 1 and "sigma_deg" in d


def test_a_corrupt_calibration_is_named_and_the_previous_good_one_used(tmp_path, caplog):
    from companion.storage.calibration_file import save_accel_calibration

    out = tmp_path / "accel.yaml"
    truth = load_accel_calibration()
    save_accel_calibration(out, truth, "first")
    save_accel_calibration(out, truth, "second")
    assert (tmp_path / "accel.yaml.prev").exists()
    out.write_text("format: north-finder-accel-calibration\nversion: 1\noffset_slope_g_per_c: [oops]\n")
    model = load_accel_calibration(out)
    assert model == truth and "accel.yaml" in caplog.text and "previous good" in caplog.text


def test_the_pi_config_without_the_devices_fails_with_clear_messages(tmp_path, capsys):
    """On a machine without /dev/i2c-1, spidev or gpiochip: hw-check names each device, run and
    setup-autopilot fail with a message, never a traceback. The shipped Pi config with its writable paths
    moved under tmp_path (as root, the shipped /var/lib/north-finder paths would be created on the host)."""
    d = yaml.safe_load((shipped_config_dir() / "pi.yaml").read_text())
    d["recordings_dir"] = str(tmp_path / "runs")
    d["accel_calibration"] = str(tmp_path / "accel-calibration.yaml")
    d["service"]["params_file"] = str(tmp_path / "params.yaml")
    cfg = str(tmp_path / "pi.yaml")
    (tmp_path / "pi.yaml").write_text(yaml.safe_dump(d))
    assert main(["hw-check", "--config", cfg]) == 3
    out = capsys.readouterr().out
    assert "FAIL gyro: MPU-9250 on /dev/i2c-1" in out and "/dev/gpiochip0 lines" in out
    assert main(["run", "--config", cfg]) == 2
    assert "hw-check" in capsys.readouterr().err
    assert main(["setup-autopilot", "--config", cfg]) == 2
    assert "service.link" in capsys.readouterr().err


def test_bench_on_the_emulated_drivers_gives_one_row_per_figure_with_margins(tmp_path, capsys):
    assert main(["bench", "--config", str(emulated_config(tmp_path)), "--laps", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["hardware"] == "emulated"
    rows = {r["what"].split(" (")[0].split(":")[0]: r for r in out["rows"]}
    assert set(rows) == {"sampling loop, CPU per sample", "sampling jitter", "per-dwell statistics, ours",
                         "per-dwell statistics with the paper's Figure 2 chain", "estimator update after lap 2", "peak RSS of this process"}
    for key in ("sampling loop, CPU per sample", "per-dwell statistics, ours", "estimator update after lap 2"):
        r = rows[key]
        assert type(r["measured"]) is float and r["measured"] > 0 and r["margin"] == pytest.approx(r["budget"] / r["measured"])
    assert type(rows["peak RSS of this process"]["measured"]) is float and rows["peak RSS of this process"]["measured"] > 10


def test_bench_with_the_carousel_times_the_sampler_while_the_stage_turns(tmp_path, capsys):
    path = emulated_config(tmp_path)
    d = yaml.safe_load(path.read_text())
    d["procedure"] = {"method": "kalman", "schedule": "carousel", "laps": 1, "settle_s": 0.5}
    path.write_text(yaml.safe_dump(d))
    assert main(["bench", "--config", str(path), "--laps", "2", "--json"]) == 0
    rows = {r["what"].split(" (")[0]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    turning = rows["sampling loop while turning, CPU per sample"]
    assert type(turning["measured"]) is float and turning["measured"] > 0 and turning["margin"] == pytest.approx(turning["budget"] / turning["measured"])
    assert rows["yaw steps issued while sampling"]["measured"] == 4096  # a turn out, a turn back
    assert rows["yaw steps late by more than a step period"]["measured"] == 0


def test_calibrate_refuses_a_step_too_coarse_for_the_fit_before_moving(tmp_path, capsys):
    """--step 256 on the 512-step stages gives 2 x 2 points, too few for Eq. A1 (issue 27: it was a
    traceback after the whole sweep); 170, a third of a turn (4 x 4), is the largest step taken."""
    cfg = emulated_config(tmp_path)
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", "--config", str(cfg), "--out", str(out), "--step", "256", "--samples", "2"]) == 2
    err = capsys.readouterr().err
    assert err == ("north-finder: error: --step 256: gives 2 x 2 = 4 sweep points on 512-step roll/pitch stages; the "
                   "ellipsoid fit (Eq. A1) needs a step of at most a third of a turn, 4 positions per stage: use 1..170\n")
    assert not out.exists()
    assert main(["calibrate", "--config", str(cfg), "--out", str(out), "--step", "171", "--samples", "2"]) == 2
    assert "use 1..170" in capsys.readouterr().err
    assert main(["calibrate", "--config", str(cfg), "--out", str(out), "--step", "170", "--samples", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["points"] == 16
