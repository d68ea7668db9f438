"""Filesystem errors are one line naming the path, exit 2; a failed command leaves no half-written output
(issue 14). Read-only directories are tested with chmod where permissions apply to this process; as
root they do not, and the same code path is shown by a path under a regular file and one under /proc."""

import errno
import json
import os
import stat

import pytest

import companion.app.plots
from companion.app.cli import main
from companion.storage.output_files import PARTIAL_SUFFIX, check_writable_directory, staged_directory
from companion.domain.exceptions import OutputError
from companion.storage.recording.writer import RecordingWriter

SIM = ["simulate", "--profile", "tactical-mems", "--laps", "2", "--heading", "10", "--seed", "1", "--dwell", "4", "--sample-rate", "10"]


def _leftovers(directory):
    return [p.name for p in directory.rglob("*") if PARTIAL_SUFFIX in p.name]


@pytest.fixture
def read_only_dir(tmp_path):
    """A chmod 500 directory, if this process is held to permissions (root with CAP_DAC_OVERRIDE is not:
    run e.g. `capsh --drop=cap_dac_override --` to include these tests as root)."""
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        (d / "probe").write_text("x")
    except PermissionError:
        yield d
    else:
        (d / "probe").unlink()
        pytest.skip("this process writes into a chmod 500 directory anyway (root); the path-under-a-file and /proc tests cover this path")
    finally:
        d.chmod(stat.S_IRWXU)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "rec"
    assert main(SIM + ["--out", str(out)]) == 0
    return out


def _no_space(path):
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


def _disk_full_at_plot(monkeypatch, name_part: str) -> None:
    """The disk fills up when the plot whose name contains name_part is saved ('' for the first)."""
    real = companion.app.plots._save

    def save(fig, path):
        if name_part in path.name:
            raise _no_space(path)
        return real(fig, path)

    monkeypatch.setattr(companion.app.plots, "_save", save)


def test_simulate_into_a_path_under_a_file_or_proc_is_one_line(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(SIM + ["--out", str(tmp_path / "file" / "rec")]) == 2
    f = tmp_path / "file"
    assert capsys.readouterr().err == f"north-finder: error: {f / 'rec'}: cannot create the recording: {f} is not a directory\n"
    assert main(SIM + ["--out", "/proc/north-finder-test/rec"]) == 2
    assert capsys.readouterr().err == ("north-finder: error: /proc/north-finder-test/rec: cannot create the recording: "
                                       "No such file or directory\n")


def test_simulate_into_a_read_only_directory_is_one_line(read_only_dir, capsys):
    assert main(SIM + ["--out", str(read_only_dir / "rec")]) == 2
    assert capsys.readouterr().err == f"north-finder: error: {read_only_dir / 'rec'}: cannot create the recording: Permission denied\n"
    assert list(read_only_dir.iterdir()) == []


def test_a_full_disk_during_simulate_leaves_nothing_and_the_rerun_works(tmp_path, capsys, monkeypatch):
    real = RecordingWriter.write_dwell
    calls = []

    def fill_up(self, dwell):
        calls.append(dwell.position)
        if len(calls) == 3:
            raise _no_space(self.directory / "samples.csv")
        return real(self, dwell)

    monkeypatch.setattr(RecordingWriter, "write_dwell", fill_up)
    out = tmp_path / "rec"
    assert main(SIM + ["--out", str(out)]) == 2
    assert capsys.readouterr().err == f"north-finder: error: {out / 'samples.csv'}: cannot write the recording: No space left on device\n"
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(RecordingWriter, "write_dwell", real)
    assert main(SIM + ["--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["recording.yaml", "samples.csv"]


def test_simulate_still_refuses_to_overwrite_a_recording(recording, capsys):
    assert main(SIM + ["--out", str(recording)]) == 2
    assert capsys.readouterr().err == f"north-finder: error: {recording}: exists and is not an empty directory: refusing to overwrite\n"


def test_a_failing_analyze_keeps_the_previous_report_whole(recording, tmp_path, capsys, monkeypatch):
    report = tmp_path / "report"
    assert main(["analyze", str(recording), "--out", str(report), "--max-laps", "1"]) == 0
    before = {p.name: p.read_bytes() for p in report.iterdir()}
    assert sorted(before) == ["histograms.png", "per_lap.png", "rms_vs_laps.png", "summary.json"]
    _disk_full_at_plot(monkeypatch, "histograms")
    capsys.readouterr()
    assert main(["analyze", str(recording), "--out", str(report), "--max-laps", "1", "--reference-deg", "50"]) == 2
    assert capsys.readouterr().err == f"north-finder: error: {report / 'histograms.png'}: cannot write the analysis report: No space left on device\n"
    assert {p.name: p.read_bytes() for p in report.iterdir()} == before


def test_a_failing_analyze_into_a_new_directory_leaves_no_directory(recording, tmp_path, capsys, monkeypatch):
    _disk_full_at_plot(monkeypatch, "")
    assert main(["analyze", str(recording), "--out", str(tmp_path / "new" / "report"), "--max-laps", "1"]) == 2
    assert capsys.readouterr().err.startswith(f"north-finder: error: {tmp_path / 'new' / 'report' / 'per_lap.png'}: cannot write")
    assert not (tmp_path / "new" / "report").exists()


def test_analyze_and_allan_out_under_a_file_or_proc_are_one_line(recording, tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    f = tmp_path / "file"
    assert main(["analyze", str(recording), "--out", str(f / "a"), "--max-laps", "1"]) == 2
    assert capsys.readouterr().err == f"north-finder: error: {f / 'a'}: cannot create the directory for the analysis report: {f} is not a directory\n"
    assert main(["allan", str(recording), "--out", "/proc/north-finder-test/a"]) == 2
    assert capsys.readouterr().err == ("north-finder: error: /proc/north-finder-test/a: cannot create the directory for the Allan plots: "
                                       "No such file or directory\n")


def test_analyze_and_allan_into_a_read_only_directory_are_one_line(recording, read_only_dir, capsys):
    assert main(["analyze", str(recording), "--out", str(read_only_dir), "--max-laps", "1"]) == 2
    assert capsys.readouterr().err.startswith(f"north-finder: error: {read_only_dir}/")
    assert main(["allan", str(recording), "--out", str(read_only_dir)]) == 2
    assert "Permission denied" in capsys.readouterr().err
    assert list(read_only_dir.iterdir()) == []


def test_a_failing_allan_leaves_no_half_written_plot(recording, tmp_path, capsys, monkeypatch):
    _disk_full_at_plot(monkeypatch, "accel")
    out = tmp_path / "allan"
    out.mkdir()
    assert main(["allan", str(recording), "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"north-finder: error: {out / 'allan_accel.png'}: cannot write the Allan plots: No space left on device\n"
    assert list(out.iterdir()) == []


def test_run_refuses_an_unwritable_recordings_dir_at_startup(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    f = tmp_path / "file"
    assert main(["run", "--laps", "1", "--out", str(f / "runs")]) == 2
    assert capsys.readouterr().err == (f"north-finder: error: {f / 'runs'}: cannot write the service's recordings (recordings_dir) there: "
                                       f"{f} is not a directory\n")
    assert main(["run", "--laps", "1", "--out", "/proc/north-finder-test/runs"]) == 2
    assert capsys.readouterr().err == ("north-finder: error: /proc/north-finder-test/runs: cannot write the service's recordings "
                                       "(recordings_dir) there: No such file or directory\n")


def test_run_refuses_a_read_only_recordings_dir_at_startup(read_only_dir, capsys):
    assert main(["run", "--laps", "1", "--out", str(read_only_dir)]) == 2
    assert capsys.readouterr().err == (f"north-finder: error: {read_only_dir}: cannot write the service's recordings (recordings_dir) there: "
                                       "Permission denied\n")


def test_the_writability_check_reports_a_full_disk(tmp_path, monkeypatch):
    def full(fd):
        raise _no_space(tmp_path)

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError) as exc:
        check_writable_directory(tmp_path / "runs", "recordings")
    assert str(exc.value) == f"{tmp_path / 'runs'}: cannot write recordings there: No space left on device"
    monkeypatch.undo()
    assert list((tmp_path / "runs").iterdir()) == []


def test_a_staged_directory_appears_only_when_complete(tmp_path):
    final = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with staged_directory(final, "the thing") as partial:
            (partial / "a.txt").write_text("half")
            assert not final.exists()
            raise RuntimeError("a bug mid-write")
    assert list(tmp_path.iterdir()) == []
    with staged_directory(final, "the thing") as partial:
        (partial / "a.txt").write_text("whole")
    assert (final / "a.txt").read_text() == "whole" and _leftovers(tmp_path) == []
    assert json.dumps(sorted(p.name for p in tmp_path.iterdir())) == '["out"]'


@pytest.mark.parametrize("command", ["analyze", "allan"])
def test_without_matplotlib_the_report_comes_without_plots_and_one_note(command, recording, tmp_path, capsys, monkeypatch):
    """README: on a plain install (no `plots` extra) `analyze DIR` and `allan DIR` give their report, no PNG,
    and one note saying why, with exit status 0; matplotlib is hidden here as a plain install lacks it."""
    import sys

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    extra = ["--max-laps", "1"] if command == "analyze" else []
    assert main([command, str(recording), "--out", str(tmp_path / "report"), *extra]) == 0
    err = capsys.readouterr().err
    assert err == ("north-finder: note: no plots: matplotlib is not installed (a plain install leaves it out; "
                   "pip install 'north-finder[plots]' adds it)\n")
    written = sorted(p.name for p in (tmp_path / "report").iterdir()) if (tmp_path / "report").exists() else []
    assert not [n for n in written if n.endswith(".png")]
    assert written == (["summary.json"] if command == "analyze" else [])
