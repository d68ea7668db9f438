"""Long computations off the service's loop: the estimate after each lap and at the end of a run runs on a
worker thread while the service's thread keeps polling the link (acks, heartbeats, status, commands).

Why: QGroundControl gives up on a command when no ack came for 1.2 s (MavCommandQueue.cc), and the service
acks a running start with IN_PROGRESS every 0.5 s. An estimate that holds the loop for longer made QGC
report "Vehicle did not respond" in the middle of a run that was going well: on ArduSub SITL (a loaded
two-core x86 machine) the service's own tlog showed gaps of 1.8-2.4 s between IN_PROGRESS acks at the lap
ends; a Pi Zero 2 W computes several times slower. The work must be pure (it reads its inputs and returns
a value): everything it would say goes out from the service's thread, after it returns.

The service's time must move on while the worker computes: the reporter acks, heartbeats and injects by
the service clock. On the Pi's wall clock it does by itself; the simulated rig in real time
(simulation.real_time, sim/clock.py PacedClock) is a virtual clock that moves only when slept, so a wait
in wall time left it standing: on PX4 SITL the service sent no IN_PROGRESS ack and no ODOMETRY for
1.46-1.48 s at each lap end (its tlog, 2026-12-24; EKF2 stops EV fusion after 0.4 s). Given the clock's
sleep, the wait is a sleep of the service clock when that takes wall time (probed once with
SLEEP_PROBE_S); a purely virtual clock, whose sleep takes none, is waited for in wall time as before.
"""

import threading
import time
from typing import Callable, TypeVar

T = TypeVar("T")

POLL_WHILE_COMPUTING_S = 0.1
"""Wall time between polls while the worker computes: well inside the ack period of 0.5 s."""
SLEEP_PROBE_S = 0.002
"""The service-clock sleep that tells a clock keeping wall time from a virtual one (which it advances by this)."""


def run_responsive(work: Callable[[], T], poll: Callable[[], None], poll_every_s: float = POLL_WHILE_COMPUTING_S,
                   sleep: Callable[[float], None] | None = None) -> T:
    """work() on a worker thread, poll() on this thread every poll_every_s until it returns; its value, or
    its exception re-raised here (with its own traceback). sleep: the service clock's sleep_s (the module
    docstring), used for the waits after the first when it takes wall time."""
    outcome: list[tuple[bool, object]] = []

    def target() -> None:
        try:
            outcome.append((True, work()))
        except BaseException as exc:  # handed to the service's thread, which raises it
            outcome.append((False, exc))

    worker = threading.Thread(target=target, name="north-finder-estimate", daemon=True)
    worker.start()
    clock_sleeps: bool | None = None if sleep is not None else False
    while True:
        if clock_sleeps:
            sleep(poll_every_s)  # type: ignore[misc]  # clock_sleeps is True only with a sleep
        else:
            worker.join(poll_every_s)
        if not worker.is_alive():
            break
        if clock_sleeps is None:                # the work is a long one: does the service clock keep wall time?
            t0 = time.monotonic()
            sleep(SLEEP_PROBE_S)  # type: ignore[misc]
            clock_sleeps = time.monotonic() - t0 >= 0.5 * SLEEP_PROBE_S
        poll()
    ok, value = outcome[0]
    if not ok:
        raise value  # type: ignore[misc]
    return value  # type: ignore[return-value]
