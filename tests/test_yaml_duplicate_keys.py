"""A key given twice in any YAML we read is an error naming the key and both lines, never the last one
silently winning (issue 14): configs, calibrations, parameter overlays, noise profiles, recordings."""

import shutil

import pytest

from companion.storage.calibration_file import load_accel_calibration
from companion.app.config import load_config
from companion.domain.exceptions import ConfigError, RecordingFormatError
from companion.storage.recording.reader import read_recording
from companion.service.params import ServiceParams, load_params_overlay
from companion.domain.shipped import shipped_config_dir
from companion.domain.yaml_fields import load_yaml_mapping
from tests_support import GOLDEN


def _refusal(load, path, text: str) -> str:
    """The ConfigError message of load(path) once path holds text."""
    path.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load(path)
    return str(exc.value)


@pytest.mark.parametrize("shipped, load, key, again", [
    ("sim.yaml", load_config, "site", "site:\n  latitude_deg: 60.0\n"),
    ("accel-table1.yaml", load_accel_calibration, "scale_intercept", "scale_intercept: [1.0, 1.0, 1.0]\n"),
])
def test_a_top_level_key_twice_in_a_config_or_calibration_names_the_key_and_both_lines(tmp_path, shipped, load, key, again):
    text = (shipped_config_dir() / shipped).read_text()
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith(f"{key}:")) + 1
    path = tmp_path / shipped
    assert _refusal(load, path, text + again) == f"{path}: line {len(lines) + 1}: duplicate key '{key}' (first at line {first})"


def test_a_nested_key_twice_is_refused_too(tmp_path):
    path = tmp_path / "nested.yaml"
    assert _refusal(load_yaml_mapping, path, "a:\n  b: 1\n  c: 2\n  b: 3\n") == f"{path}: line 4: duplicate key 'b' (first at line 2)"


def test_merge_keys_still_override_without_error(tmp_path):
    path = tmp_path / "merge.yaml"
    path.write_text("base: &b {x: 1, y: 2}\nderived:\n  <<: *b\n  y: 3\n")
    assert load_yaml_mapping(path) == {"base": {"x": 1, "y": 2}, "derived": {"x": 1, "y": 3}}


def test_a_params_overlay_with_a_key_twice_is_refused(tmp_path):
    base = ServiceParams(laps=1, target_sigma_deg=0.0, time_limit_s=0.0, method=1, auto_align=0, stationary_s=10.0,
                         mount_yaw_deg=0.0, latitude_deg=35.0, fresh_heading_s=5.0, inject=1, on_disturbance=0)
    path = tmp_path / "params.yaml"
    assert _refusal(lambda p: load_params_overlay(p, base), path,
                    "format: north-finder-params\nversion: 1\nvalues:\n  NF_LAPS: 3\n  NF_LAPS: 4\n") == (
        f"{path}: line 5: duplicate key 'NF_LAPS' (first at line 4)")


def test_a_recording_with_a_metadata_key_twice_is_refused(tmp_path):
    rec = tmp_path / "rec"
    shutil.copytree(GOLDEN, rec)
    meta = rec / "recording.yaml"
    n = len(meta.read_text().splitlines())
    meta.write_text(meta.read_text() + "latitude_deg: 60.0\n")
    with pytest.raises(RecordingFormatError) as exc:
        read_recording(rec)
    assert str(exc.value).startswith(f"{meta}: not valid YAML: line {n + 1}: duplicate key 'latitude_deg' (first at line ")
