"""The format rules of docs/recording-format.md as the reader enforces them (issue 27): a samples line is at
most MAX_LINE_BYTES wherever it is and whatever the block size; `version` is the integer 1 or 2; a
recording.yaml that is not YAML is one line naming file:line:column."""

import pytest
import yaml

from companion.domain.exceptions import RecordingFormatError
from companion.storage.recording import read_recording, reader
from companion.storage.recording.schema import MAX_LINE_BYTES


def _long_line_at(path, index: int, length: int) -> None:
    lines = (path / "samples.csv").read_text().splitlines(keepends=True)
    f = lines[index].rstrip("\n").split(",")
    f[4] = f[4] + "0" * (length - len(lines[index].rstrip("\n")))  # trailing zeros: still the same number
    lines[index] = ",".join(f) + "\n"
    assert len(lines[index]) - 1 == length
    (path / "samples.csv").write_text("".join(lines))


@pytest.mark.parametrize("block_bytes", [reader.READ_BLOCK_BYTES, 333, 5000])
@pytest.mark.parametrize("length", [MAX_LINE_BYTES + 1, 1200, 200_000])
def test_a_samples_line_longer_than_the_limit_is_refused_naming_its_line(golden_copy, monkeypatch, block_bytes, length):
    monkeypatch.setattr(reader, "READ_BLOCK_BYTES", block_bytes)
    _long_line_at(golden_copy, 5, length)
    with pytest.raises(RecordingFormatError) as exc:
        read_recording(golden_copy)
    assert str(exc.value) == f"{golden_copy / 'samples.csv'}: line 6: longer than {MAX_LINE_BYTES} bytes (docs/recording-format.md: a samples line is at most that)"


def test_a_line_of_exactly_the_limit_is_read(golden_copy):
    before = read_recording(golden_copy).n_samples
    _long_line_at(golden_copy, 5, MAX_LINE_BYTES)
    assert read_recording(golden_copy).n_samples == before


def test_an_earlier_error_is_reported_before_a_later_long_line(golden_copy):
    lines = (golden_copy / "samples.csv").read_text().splitlines(keepends=True)
    f = lines[2].split(",")
    f[4] = "abc"
    lines[2] = ",".join(f)
    (golden_copy / "samples.csv").write_text("".join(lines))
    _long_line_at(golden_copy, 5, 2000)
    with pytest.raises(RecordingFormatError, match=r"line 3, column gx_dps: 'abc' is not a number"):
        read_recording(golden_copy)


@pytest.mark.parametrize("version", ["1.0", "2.0", "true", "'1'", "1e0"])
def test_a_version_that_is_not_the_integer_1_or_2_is_refused(golden_copy, version):
    meta = golden_copy / "recording.yaml"
    meta.write_text(meta.read_text().replace("version: 1\n", f"version: {version}\n"))
    with pytest.raises(RecordingFormatError, match=r"unsupported version .* \(this reader knows versions 1 and 2, written as integers\)"):
        read_recording(golden_copy)


def test_recording_yaml_that_is_not_yaml_is_one_line_with_file_line_and_column(golden_copy):
    meta = golden_copy / "recording.yaml"
    meta.write_text(meta.read_text() + "units: [gyro\n")
    with pytest.raises(RecordingFormatError) as exc:
        read_recording(golden_copy)
    text = str(exc.value)
    assert "\n" not in text and text.startswith(f"{meta}:") and ": not valid YAML: " in text
    with pytest.raises(yaml.YAMLError) as raw:
        yaml.safe_load(meta.read_text())
    mark = raw.value.problem_mark
    assert text.startswith(f"{meta}:{mark.line + 1}:{mark.column + 1}: not valid YAML: ")
