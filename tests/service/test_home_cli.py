"""`home` takes the recordings directory as `run` does (--out, --config), and a `run --out DIR` blocked by
an unknown yaw stage names the `home` command that unblocks that directory (issue 27)."""

from svc_support import fast_config_file

from companion.app.cli import main
from companion.service.stage_state import StageState, read_stage_state, write_stage_state


def test_a_run_blocked_by_an_unknown_stage_names_the_home_command_for_its_out_dir_and_that_command_unblocks_it(tmp_path, capsys):
    cfg = fast_config_file(tmp_path, simulation={"profile": "ideal"}, auto_align=True)
    out = tmp_path / "elsewhere"
    write_stage_state(out, StageState.unknown("the service stopped (crash or power cut) while the yaw stage moved"))
    capsys.readouterr()
    assert main(["run", "--config", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"(`north-finder home --at-mark --out {out} --config {cfg}` with the service stopped" in err
    assert main(["home", "--at-mark", "--out", str(out), "--config", str(cfg)]) == 0
    said = capsys.readouterr().out
    assert said == "yaw stage homed (was unknown: the service stopped (crash or power cut) while the yaw stage moved)\n"
    assert read_stage_state(out, None).yaw_known
    assert not (tmp_path / "runs" / "stage.json").exists()  # the config's recordings_dir is left alone
    assert main(["run", "--config", str(cfg), "--out", str(out), "--json"]) == 0


def test_home_refuses_an_empty_out(tmp_path, capsys):
    assert main(["home", "--at-mark", "--out", ""]) == 2
    assert capsys.readouterr().err == "north-finder: error: argument --out: must be a path, got '' (see north-finder home --help)\n"
