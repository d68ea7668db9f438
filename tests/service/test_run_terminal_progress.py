"""`north-finder run` draws the run's progress between its event lines on a terminal, never with --json or
when stderr is not a terminal."""

from svc_support import fast_config_file
from tests_support import Terminal

import companion.app.progress
from companion.app.cli import main


def test_run_draws_progress_on_a_terminal_only(tmp_path, monkeypatch, capsys):
    cfg = fast_config_file(tmp_path, auto_align=True)
    assert main(["run", "--config", str(cfg)]) == 0
    assert "\r" not in capsys.readouterr().err
    term = Terminal()
    monkeypatch.setattr(companion.app.progress.sys, "stderr", term)
    assert main(["run", "--config", str(cfg), "--json"]) == 0
    assert term.text == ""
    assert main(["run", "--config", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert "run: acquiring, " in term.text and " %" in term.text
    assert term.text.endswith("\r\033[K"), "the bar is erased before the result is printed"
    assert "heading" in out and "\r" not in out
