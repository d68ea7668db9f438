"""The bad-input campaign (benchmarks/mutation_campaign.py) finds nothing: no traceback, no hang, no
leaked RuntimeWarning, every error one line, every bad input refused, no `ok` from corrupt data, no
false alarm on a benign change. 50 cases here; 500 under -m slow; docs/reliability.md has the 10^4 run."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("mutation_campaign", ROOT / "benchmarks" / "mutation_campaign.py")
assert _spec is not None and _spec.loader is not None
campaign = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(campaign)


def _assert_nothing_found(report):
    assert report.findings == [], "\n".join(f"case {f['case']} [{f['kind']}]: {f['what']} {f['argv']}" for f in report.findings)
    assert report.status.get("traceback", 0) == 0 and report.status.get("hang", 0) == 0


def test_fifty_cases_of_the_campaign_find_nothing():
    report = campaign.campaign(50, seed=7, timeout_s=60.0)
    _assert_nothing_found(report)
    assert report.cases == 50 and set(report.by_expect) == {"caught", "error", "clean", "any"}


@pytest.mark.slow
def test_five_hundred_cases_of_the_campaign_find_nothing():
    report = campaign.campaign(500, seed=11, timeout_s=60.0)
    _assert_nothing_found(report)


def test_the_judge_counts_an_ok_from_corrupt_data_a_traceback_a_hang_and_a_false_alarm():
    """The rules themselves, on made-up outcomes (a campaign that cannot fail would prove nothing)."""
    corrupt = campaign.Case("gyro_cell", "caught", ["replay", "r", "--json"], frozenset({(0, 3)}))
    ok_used = campaign.Outcome(0, '{"quality": "ok", "positions_missing": []}', "", 0.1)
    ok_left_out = campaign.Outcome(0, '{"quality": "ok", "positions_missing": [{"lap": 0, "position": 3}]}', "", 0.1)
    assert campaign.judge(corrupt, ok_used, 0.0) == ["ok from corrupt data"]
    assert campaign.judge(corrupt, ok_left_out, 0.0) == []
    assert campaign.judge(corrupt, campaign.Outcome(None, "", "", 1.0, exception="ValueError: x"), 0.0) == ["traceback: ValueError: x"]
    assert campaign.judge(corrupt, campaign.Outcome(None, "", "", 60.0, hung=True), 0.0) == ["hang"]
    bad = campaign.Case("bad_cell", "error", ["replay", "r", "--json"])
    assert campaign.judge(bad, campaign.Outcome(0, '{"quality": "ok"}', "", 0.1), 0.0) == ["bad input not refused (exit 0)"]
    assert campaign.judge(bad, campaign.Outcome(2, "", "north-finder: error: a\nmore\n", 0.1), 0.0)[0].startswith("not one error line")
    benign = campaign.Case("gzip", "clean", ["replay", "r", "--json"], same_heading=True)
    assert campaign.judge(benign, campaign.Outcome(0, '{"quality": "ok", "heading_deg": 1.5}', "", 0.1), 1.5) == []
    assert campaign.judge(benign, campaign.Outcome(0, '{"quality": "ok", "heading_deg": 1.6}', "", 0.1), 1.5)[0].startswith("benign change moved")
    assert campaign.judge(benign, campaign.Outcome(3, "{}", "", 0.1), 1.5)[0].startswith("false alarm")


def test_the_watchdog_stops_a_case_that_runs_too_long(monkeypatch):
    import time

    monkeypatch.setattr(campaign, "main", lambda argv: time.sleep(5) or 0)
    o = campaign.run_case(["replay", "x"], timeout_s=0.2)
    assert o.hung and o.seconds < 2.0


def test_a_case_is_generated_from_its_index_alone(tmp_path):
    bases = campaign.make_bases(tmp_path)
    def argv(i, name):
        work = tmp_path / name
        return [a.replace(str(work), "WORK") for a in campaign.generate(i, 3, bases, work).argv]

    assert [argv(i, f"a{i}") for i in range(8)] == [argv(i, f"b{i}") for i in range(8)]


def test_the_v2_base_is_a_carousel_of_a_gyro_array_and_its_cases_are_drawn(tmp_path):
    v1, v2 = campaign.make_bases(tmp_path)
    assert (v1.version, len(v1.chips)) == (1, 1)
    assert (v2.version, len(v2.chips)) == (2, 2) and "table_rate_dps" in v2.col
    kinds = [campaign.generate(i, 3, (v1, v2), tmp_path / f"c{i}").kind for i in range(60)]
    assert 5 < sum(k.endswith(":v2") for k in kinds) < 40


def test_a_chip_of_an_array_left_out_of_the_corrupted_legs_and_named_meets_caught():
    corrupt = campaign.Case("gyro_stuck:v2", "caught", ["replay", "r", "--json"], frozenset({(0, 0), (0, 1), (1, 0)}), chip=1)
    named = '{"quality": "ok", "positions_missing": [], "notes": ["gyro chip 1 left out of 3 of 3 legs (first lap 0 leg 0: ...)"]}'
    too_few = '{"quality": "ok", "positions_missing": [], "notes": ["gyro chip 1 left out of 2 of 3 legs (first lap 0 leg 0: ...)"]}'
    other_chip = '{"quality": "ok", "positions_missing": [], "notes": ["gyro chip 0 left out of 3 of 3 legs (first lap 0 leg 0: ...)"]}'
    assert campaign.judge(corrupt, campaign.Outcome(0, named, "", 0.1), 0.0) == []
    assert campaign.judge(corrupt, campaign.Outcome(0, too_few, "", 0.1), 0.0) == ["ok from corrupt data"]
    assert campaign.judge(corrupt, campaign.Outcome(0, other_chip, "", 0.1), 0.0) == ["ok from corrupt data"]
