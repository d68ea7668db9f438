"""The typed YAML loader reads numbers as YAML 1.2 does and says where a file stops being YAML (issue 27):
PyYAML implements YAML 1.1, where `1e308` (no dot) is text; a parse error is one line FILE:LINE:COL."""

import pytest

from companion.app.config import load_config
from companion.domain.exceptions import ConfigError
from companion.domain.shipped import shipped_config_dir


def _config_with_latitude(tmp_path, value: str):
    text = (shipped_config_dir() / "sim.yaml").read_text()
    start = text.index("  latitude_deg: ")
    end = text.index("\n", start)
    p = tmp_path / "c.yaml"
    p.write_text(text[:start] + f"  latitude_deg: {value}" + text[end:])
    return p


@pytest.mark.parametrize("value, degrees", [("1e1", 10.0), ("-1E+1", -10.0), ("3.5e1", 35.0), ("35e-1", 3.5), (".5e2", 50.0)])
def test_a_number_in_exponent_notation_without_a_dot_is_a_number(tmp_path, value, degrees):
    assert load_config(_config_with_latitude(tmp_path, value)).latitude_deg == degrees


def test_1e308_is_read_as_the_number_it_is_and_refused_by_the_range_rule(tmp_path):
    p = _config_with_latitude(tmp_path, "1e308")
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    assert str(exc.value).startswith(f"{p}: site.latitude_deg: 1e+308 deg is beyond +-89 deg")


@pytest.mark.parametrize("value, shown", [("1e999", "'1e999'"), (".inf", "inf"), ("-.inf", "-inf"), ("1e", "'1e'"), ("e5", "'e5'")])
def test_infinite_or_malformed_numbers_are_refused_naming_the_key(tmp_path, value, shown):
    p = _config_with_latitude(tmp_path, value)
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    assert str(exc.value) == f"{p}: site.latitude_deg: must be a finite number, got {shown}"


@pytest.mark.parametrize("text, line, col", [("site:\n  latitude_deg: [1,\n", 3, 1), ("a: b: c\n", 1, 5), ('a: "x\n', 2, 1)])
def test_a_yaml_parse_error_is_one_line_naming_file_line_and_column(tmp_path, text, line, col):
    p = tmp_path / "broken.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    message = str(exc.value)
    assert "\n" not in message and message.startswith(f"{p}:{line}:{col}: not valid YAML: ")
