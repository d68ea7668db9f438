"""The simulator's logs keep their most recent entries, not a whole run's."""

from sim.recent import append_recent


def test_a_log_is_cut_back_to_its_most_recent_entries():
    log = []
    for i in range(1000):
        append_recent(log, i, limit=10)
    assert 10 <= len(log) <= 20 and log[-1] == 999 and log == list(range(1000 - len(log), 1000))
