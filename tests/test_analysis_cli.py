import json

import pytest

from companion.app.cli import main


@pytest.fixture(scope="module")
def six_laps(tmp_path_factory):
    out = tmp_path_factory.mktemp("an") / "rec"
    assert main(["simulate", "--profile", "tactical-mems", "--laps", "6", "--heading", "101.25", "--seed", "5",
                 "--out", str(out), "--dwell", "10", "--sample-rate", "20"]) == 0
    return out


def test_analyze_writes_summary_and_plots(six_laps, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["analyze", str(six_laps), "--out", str(out), "--max-laps", "6"]) == 0
    text = capsys.readouterr().out
    assert "paper bootstrap RMS" in text and "distinct-lap RMS" in text
    for f in ("summary.json", "per_lap.png", "histograms.png", "rms_vs_laps.png"):
        assert (out / f).stat().st_size > 0
    s = json.loads((out / "summary.json").read_text())
    assert s["reference_source"] == "simulation truth" and len(s["bootstrap"]["azimuth_deg"]) == 5000
    assert len(s["paper_bootstrap_rms_deg"]) == 6 and s["distinct_laps"]["laps"] == [1, 2, 3, 4, 5, 6]
    assert s["distinct_laps"]["degrees_of_freedom"][0] == 6
    assert s["cramer_rao_deg"]["one_axis_gx"][0] > s["cramer_rao_deg"]["one_axis_gx"][-1]
    assert 0.0015 < s["white_noise_dps_rthz"]["gx"] < 0.004


def test_analyze_with_a_reference_and_json(six_laps, tmp_path, capsys):
    assert main(["analyze", str(six_laps), "--reference-deg", "90", "--json", "--no-plots", "--out", str(tmp_path / "r"), "--max-laps", "3"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["reference_deg"] == 90.0 and s["reference_source"] == "reference"


def test_allan_on_a_static_simulated_record(tmp_path, capsys):
    rec = tmp_path / "static"
    assert main(["simulate", "--profile", "tactical-mems", "--laps", "1", "--heading", "90", "--seed", "2",
                 "--out", str(rec), "--static-s", "3600", "--sample-rate", "10"]) == 0
    capsys.readouterr()
    assert main(["allan", str(rec), "--json", "--out", str(tmp_path / "plots")]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r["axes"]) == {"gx", "gy", "gz", "ax", "ay", "az"}
    gx = r["axes"]["gx"]
    assert gx["unit"] == "deg/s" and gx["white_noise"] == pytest.approx(2.5e-3, rel=0.1)
    assert (tmp_path / "plots" / "allan_gyro.png").exists()
    assert main(["allan", str(rec / "samples.csv"), "--no-plots"]) == 0
    assert "gx" in capsys.readouterr().out
