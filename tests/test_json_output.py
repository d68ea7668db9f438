"""Valid JSON always: a value that is not finite is null, with the reason, never a NaN token (issue 14)."""

import json
import math

import numpy as np
import pytest

import companion.app.analysis
from companion.app.cli import main
from companion.app.json_output import json_text


def strict_json(text: str):
    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_values_become_null_with_the_reason():
    d = strict_json(json_text({"a": math.nan, "b": {"c": np.float64(np.inf)}, "d": [1.0, np.nan, -np.inf, np.nan], "e": np.int64(3),
                               "f": np.array([0.5, 2.0]), "g": np.bool_(True)}))
    assert d == {"a": None, "b": {"c": None}, "d": [1.0, None, None, None], "e": 3, "f": [0.5, 2.0], "g": True,
                 "null_reasons": {"a": "not a finite number: nan", "b.c": "not a finite number: inf",
                                  "d[]": "not a finite number: 2 x nan, -inf"}}


def test_finite_output_has_no_null_reasons():
    assert json_text({"x": [1.0, 2]}, indent=None) == '{"x": [1.0, 2]}'


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("json") / "rec"
    assert main(["simulate", "--profile", "tactical-mems", "--laps", "2", "--heading", "40", "--seed", "4", "--dwell", "4",
                 "--sample-rate", "10", "--out", str(out)]) == 0
    return out


def test_analyze_json_and_summary_json_stay_valid_when_a_figure_is_not_finite(recording, tmp_path, capsys, monkeypatch):
    real = companion.app.analysis.analyze

    def with_holes(*args, **kwargs):
        summary = real(*args, **kwargs)
        summary["white_noise_dps_rthz"]["gx"] = math.nan
        summary["cramer_rao_deg"]["one_axis_gx"][0] = math.inf
        return summary

    monkeypatch.setattr(companion.app.analysis, "analyze", with_holes)
    capsys.readouterr()
    assert main(["analyze", str(recording), "--json", "--no-plots", "--max-laps", "2", "--out", str(tmp_path / "r")]) == 0
    for text in (capsys.readouterr().out, (tmp_path / "r" / "summary.json").read_text()):
        s = strict_json(text)
        assert s["white_noise_dps_rthz"]["gx"] is None and s["cramer_rao_deg"]["one_axis_gx"][0] is None
        assert s["null_reasons"] == {"white_noise_dps_rthz.gx": "not a finite number: nan",
                                     "cramer_rao_deg.one_axis_gx[]": "not a finite number: inf"}


def test_every_json_command_prints_strict_json(recording, capsys):
    for argv in (["replay", str(recording), "--json"], ["replay", str(recording), "--json", "--method", "paper"],
                 ["allan", str(recording), "--json", "--no-plots"], ["analyze", str(recording), "--json", "--no-plots", "--max-laps", "2"]):
        capsys.readouterr()
        assert main(argv) == 0
        assert isinstance(strict_json(capsys.readouterr().out), dict)
