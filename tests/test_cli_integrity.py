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
