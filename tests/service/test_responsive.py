"""run_responsive: the work runs on a worker while the caller keeps polling; its value or its exception."""

import threading
from types import SimpleNamespace

import pytest

from companion.procedure.stop_rule import StopRule
from companion.service.responsive import run_responsive


def test_the_link_is_polled_while_the_work_runs_and_its_value_comes_back():
    polled = []
    released = threading.Event()

    def poll():
        polled.append(threading.current_thread().name)
        if len(polled) == 3:
            released.set()

    def work():
        assert released.wait(30.0), "the caller did not poll while the work ran"
        return threading.current_thread().name, 42

    worker_name, value = run_responsive(work, poll, poll_every_s=0.01)
    assert value == 42 and worker_name == "north-finder-estimate"
    assert len(polled) >= 3 and set(polled) == {threading.current_thread().name}


def test_an_exception_of_the_work_is_raised_on_the_callers_thread():
    def work():
        raise ValueError("no dwells")

    with pytest.raises(ValueError, match="no dwells"):
        run_responsive(work, lambda: None, poll_every_s=0.01)


def test_the_stop_rule_runs_its_estimate_through_compute_and_decides_on_its_own_thread():
    class Clock:
        def monotonic_s(self):
            return 0.0

    class Collector:
        dwells = ()

    ran, decided = [], []

    def compute(work):
        ran.append(True)
        return work()

    rule = StopRule("kalman", 35.0, None, Collector(), Clock(), max_laps=2, target_sigma_deg=1.0,
                    on_decision=lambda d: decided.append(threading.current_thread().name), compute=compute)
    assert rule(1) is False
    assert ran == [True] and decided == [threading.current_thread().name]
    assert rule.last.sigma_deg is None and len(rule.last.quality_reasons) == 1     # no dwells: the method's refusal, said


def test_the_polling_clock_sleeps_in_slices_and_polls_after_each():
    from companion.service.guards import PollingClock
    from sim.clock import VirtualClock

    clock = VirtualClock()
    seen = []
    pc = PollingClock(clock, SimpleNamespace(checkpoint=lambda: seen.append(clock.monotonic_s())), 0.1)
    pc.sleep_s(1.0)
    assert clock.monotonic_s() == pytest.approx(1.0) and len(seen) == 10 and seen[0] == pytest.approx(0.1)
    pc.sleep_s(0.0)
    assert len(seen) == 10
    with pytest.raises(ValueError, match="negative or NaN"):
        pc.sleep_s(float("nan"))


class _Clock:
    """A virtual clock that sleeps wall time too (sim PacedClock) or not (VirtualClock)."""

    def __init__(self, wall: bool):
        self.now, self.wall = 0.0, wall

    def sleep_s(self, d):
        self.now += d
        if self.wall:
            import time

            time.sleep(d)


@pytest.mark.parametrize("wall", [True, False])
def test_a_clock_that_keeps_wall_time_moves_on_while_the_work_runs_and_a_virtual_one_does_not(wall):
    """The simulated rig in real time stood still through each lap-end estimate on PX4 SITL: no ack, no
    ODOMETRY for 1.46 s (responsive.py); a virtual clock is not advanced by the wall time of the work."""
    import time

    clock = _Clock(wall)
    seen = []

    def work():
        time.sleep(0.6)
        return 1

    assert run_responsive(work, lambda: seen.append(clock.now), poll_every_s=0.1, sleep=clock.sleep_s) == 1
    if wall:
        assert len(seen) >= 3 and seen == sorted(seen) and seen[-1] - seen[0] >= 0.2 and clock.now >= 0.4
    else:
        assert len(seen) >= 3 and clock.now <= 0.0021       # the one probe sleep, nothing more
