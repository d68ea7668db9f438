"""What `replay` says about recordings whose gyro misbehaves: a faulty dwell left out, or no heading (exit 3)."""

import json

import pytest

from companion.app.cli import EXIT_REJECTED, main


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "r"
    assert main(["simulate", "--profile", "tactical-mems", "--laps", "2", "--heading", "101.25", "--seed", "3",
                 "--out", str(out), "--dwell", "10", "--sample-rate", "20"]) == 0
    return out


def _edited(recording, tmp_path, edit):
    import shutil

    dst = tmp_path / "edited"
    shutil.copytree(recording, dst)
    lines = (dst / "samples.csv").read_text().splitlines()
    header = lines[0].split(",")
    rows = [edit(i, dict(zip(header, line.split(",")))) for i, line in enumerate(lines[1:])]
    (dst / "samples.csv").write_text("\n".join([lines[0]] + [",".join(r[h] for h in header) for r in rows]) + "\n")
    return dst


def _huge_in_dwell_three(i, row):
    if row["lap"] == "0" and row["position"] == "3" and i % 7 == 0:
        row["gx_dps"] = "1e308"
    return row


def test_huge_gyro_cells_leave_their_dwell_out_of_our_estimate(recording, tmp_path, capsys):
    rec = _edited(recording, tmp_path, _huge_in_dwell_three)
    capsys.readouterr()
    assert main(["replay", str(rec), "--json"]) == 0
    captured = capsys.readouterr()
    d = json.loads(captured.out)
    assert d["quality"] == "ok" and isinstance(d["heading_deg"], float) and d["sigma_deg"] > 0
    (missing,) = d["positions_missing"]
    assert (missing["lap"], missing["position"]) == (0, 3) and missing["reason"].startswith("sensor fault: gyro x: ")
    assert "RuntimeWarning" not in captured.err


def test_huge_gyro_cells_reject_the_paper_method_which_cannot_leave_a_dwell_out(recording, tmp_path, capsys):
    rec = _edited(recording, tmp_path, _huge_in_dwell_three)
    capsys.readouterr()
    assert main(["replay", str(rec), "--method", "paper"]) == EXIT_REJECTED
    out = capsys.readouterr().out
    assert out.startswith("heading: none - the estimate is rejected  [method paper]\n")
    assert "because method paper used 1 dwell(s) with sensor faults (it cannot leave them out); first: lap 0 position 3: gyro x:" in out


@pytest.mark.parametrize("method", ["kalman", "paper"])
def test_a_stuck_gyro_gives_no_heading(recording, tmp_path, capsys, method):
    def stuck(i, row):
        row["gx_dps"], row["gy_dps"] = "0.125", "-0.0625"
        return row

    rec = _edited(recording, tmp_path, stuck)
    capsys.readouterr()
    assert main(["replay", str(rec), "--method", method, "--json"]) == EXIT_REJECTED
    d = json.loads(capsys.readouterr().out)
    assert d["heading_deg"] is None and d["sigma_deg"] is None and d["quality"] == "rejected"
    assert d["quality_reasons"][0] == "gyro x is stuck: 0.125 deg/s in every sample of all 34 dwells"


def _huge_ax_once_per_dwell(i, row):
    if i % 200 == 0:  # 200 samples per dwell (10 s at 20 Hz)
        row["ax_mps2"] = "1e308"
    return row


def test_one_impossible_accelerometer_cell_leaves_its_dwell_out_and_names_it(recording, tmp_path, capsys):
    """The heading and sigma are those of the recording without that dwell: the cell moves nothing else."""
    import shutil

    def one_cell(i, row):
        if i == 450:
            row["ax_mps2"] = "1e308"
        return row

    rec = _edited(recording, tmp_path, one_cell)
    without = tmp_path / "without"
    shutil.copytree(recording, without)
    lines = (without / "samples.csv").read_text().splitlines(keepends=True)
    (without / "samples.csv").write_text("".join(line for line in lines if line.split(",")[1:3] != ["0", "2"]))
    capsys.readouterr()
    assert main(["replay", str(without), "--json"]) == 0
    reference = json.loads(capsys.readouterr().out)
    assert main(["replay", str(rec), "--json"]) == 0
    captured = capsys.readouterr()
    d = json.loads(captured.out)
    (missing,) = d["positions_missing"]
    assert (missing["lap"], missing["position"]) == (0, 2)
    assert missing["reason"] == "sensor fault: accelerometer ax_mps2: 1 sample(s) beyond +-157 m/s^2 (+-16 g)"
    assert d["quality"] == "ok"
    assert (d["heading_deg"], d["sigma_deg"]) == pytest.approx((reference["heading_deg"], reference["sigma_deg"]), rel=1e-9)
    assert "RuntimeWarning" not in captured.err


def test_an_impossible_accelerometer_cell_in_every_dwell_gives_no_heading_and_says_why(recording, tmp_path, capsys):
    rec = _edited(recording, tmp_path, _huge_ax_once_per_dwell)
    capsys.readouterr()
    assert main(["replay", str(rec)]) == 2
    err = capsys.readouterr().err
    assert err == ("north-finder: error: method 'kalman' needs usable dwells at 3 or more distinct headings; 34 of 34 dwell(s) left out, "
                   "first lap 0 position 0: sensor fault: accelerometer ax_mps2: 1 sample(s) beyond +-157 m/s^2 (+-16 g)\n")
    assert main(["replay", str(rec), "--method", "paper"]) == EXIT_REJECTED
    assert "first: lap 0 position 0: accelerometer ax_mps2: 1 sample(s) beyond" in capsys.readouterr().out


@pytest.mark.parametrize("method, status", [("kalman", 2), ("paper", EXIT_REJECTED)])
def test_an_accelerometer_reading_zero_is_refused_by_both_methods(recording, tmp_path, capsys, method, status):
    def zero(i, row):
        row["ax_mps2"] = row["ay_mps2"] = row["az_mps2"] = "0"
        return row

    rec = _edited(recording, tmp_path, zero)
    capsys.readouterr()
    assert main(["replay", str(rec), "--method", method]) == status
    captured = capsys.readouterr()
    assert ("accelerometer: the still dwell's mean specific force is 0 g, outside 0.7-1.3 g (a still sensor reads gravity, 1 g)"
            in captured.out + captured.err)


def test_a_huge_temperature_cell_leaves_its_dwell_out_naming_the_column_without_overflow_warnings(recording, tmp_path, capsys):
    def hot(i, row):
        if i == 450:
            row["temp_c"] = "1e308"
        return row

    rec = _edited(recording, tmp_path, hot)
    capsys.readouterr()
    assert main(["replay", str(rec), "--json"]) == 0
    captured = capsys.readouterr()
    (missing,) = json.loads(captured.out)["positions_missing"]
    assert (missing["lap"], missing["position"], missing["reason"]) == (
        0, 2, "sensor fault: temperature temp_c: 1 sample(s) not finite or beyond +-200 degC")
    assert "Warning" not in captured.err


def test_a_gyro_frozen_part_way_has_those_dwells_left_out_as_stuck(recording, tmp_path, capsys):
    def frozen_from_lap_1(i, row):
        if row["lap"] == "1":
            row["gx_dps"], row["gy_dps"] = "0.0123", "-0.0045"
        return row

    rec = _edited(recording, tmp_path, frozen_from_lap_1)
    capsys.readouterr()
    assert main(["replay", str(rec), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["quality"] == "ok" and d["positions_used"] == 17
    assert [(m["lap"], m["position"]) for m in d["positions_missing"]] == [(1, p) for p in range(17)]
    assert {m["reason"] for m in d["positions_missing"]} == {
        "sensor fault: gyro x and y stuck: one value (0.0123, -0.0045 deg/s) in all 200 samples, while the gyro varies within other dwells"}
    assert "gyro stuck in 17 dwell(s), lap 1 position 0 to lap 1 position 16: left out" in d["notes"]
    assert main(["replay", str(rec), "--method", "paper"]) == EXIT_REJECTED
    assert "used 17 dwell(s) with sensor faults (it cannot leave them out); first: lap 1 position 0: gyro x and y stuck" in capsys.readouterr().out


def _stuck(i, row):
    row["gx_dps"], row["gy_dps"] = "0.125", "-0.0625"
    return row


def test_allan_of_a_stuck_gyro_gives_replays_verdict_a_warning_and_exit_3(recording, tmp_path, capsys):
    import warnings

    rec = _edited(recording, tmp_path, _stuck)
    capsys.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["allan", str(rec), "--no-plots", "--json"]) == EXIT_REJECTED
    captured = capsys.readouterr()
    d = json.loads(captured.out)
    reason = "gyro x is stuck: 0.125 deg/s in every sample of all 34 dwells: the Allan figures describe no live sensor"
    assert (d["quality"], d["quality_reasons"]) == ("rejected", [reason])
    assert captured.err == f"north-finder: warning: {reason}\n"
    assert [w for w in caught if issubclass(w.category, RuntimeWarning)] == []


def test_allan_of_a_live_gyro_is_ok_and_exits_0(recording, capsys):
    capsys.readouterr()
    assert main(["allan", str(recording), "--no-plots", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert (d["quality"], d["quality_reasons"]) == ("ok", [])


def test_analyze_of_a_stuck_gyro_exits_3_as_replay_does_without_runtime_warnings(recording, tmp_path, capsys):
    import warnings

    rec = _edited(recording, tmp_path, _stuck)
    capsys.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["analyze", str(rec), "--no-plots", "--max-laps", "2", "--out", str(tmp_path / "an"), "--json"]) == EXIT_REJECTED
    d = json.loads(capsys.readouterr().out)
    assert d["quality"] == "rejected" and d["quality_reasons"][0] == "gyro x is stuck: 0.125 deg/s in every sample of all 34 dwells"
    assert (tmp_path / "an" / "summary.json").is_file()
    assert [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)] == []


def test_allan_refusing_a_1e308_accelerometer_cell_names_its_axis_dwell_and_column(recording, tmp_path, capsys):
    def one_cell(i, row):
        if i == 450:
            row["ax_mps2"] = "1e308"
        return row

    rec = _edited(recording, tmp_path, one_cell)
    capsys.readouterr()
    assert main(["allan", str(rec), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"north-finder: error: {rec}: the Allan deviation is not finite at tau = ")
    assert err.endswith("(axis ax; lap 0 position 2: accelerometer ax_mps2: 1 sample(s) beyond +-157 m/s^2 (+-16 g))\n")
