"""Homing a stage with its home (index) switch: a search move from either side, then a fine positive approach.

The switch is active while the stage's output shaft is within a small window. Its edge met moving
positively is the reference: the output only moves positively once the gear train's backlash is taken
up, so that edge is found with the backlash on the same side as at every dwell (turntable.py). The mark
(index 0) is `offset_steps` further on.

1. On the switch already: back off negatively until it clears.
2. Else search: positively up to `search_steps`, then negatively back through the start to
   -`search_steps` (so a stage with limited travel, a tilt stage, is searched on both sides of where it
   stands; a yaw stage with search_steps of one turn finds it on the first sweep).
3. Back off a further `clearance_steps` negatively (more than backlash plus the switch's hysteresis), then
   step positively one step at a time until the switch becomes active: that motor position is the edge.

The result is where the edge was found, counted from where the stage stood, so a caller that knew the
stage's index can check it for missed steps.
"""

from dataclasses import dataclass

from companion.domain.exceptions import TurntableError
from companion.domain.homing import HomingSpec
from companion.domain.ports import HomeSwitch, Stepper


class HomingFailed(TurntableError):
    """The switch was not found, or behaved as no switch can (stuck, lost on the fine approach)."""


@dataclass(frozen=True)
class HomingResult:
    """edge_from_start_steps: the positive edge's motor position counted from where the stage stood;
    moved_steps: the steps made in all."""

    edge_from_start_steps: int
    moved_steps: int


class _Counted:
    def __init__(self, stepper: Stepper):
        self.stepper = stepper
        self.position = 0
        self.moved = 0

    def move(self, steps: int) -> None:
        self.stepper.move(steps)
        self.position += steps
        self.moved += abs(steps)


def find_home_edge(stepper: Stepper, switch: HomeSwitch, spec: HomingSpec, name: str = "yaw") -> HomingResult:
    """Steps 1-3 above; the stage ends at the edge, approached positively."""
    m = _Counted(stepper)
    if not switch.active() and not _step_until(m, switch, +1, True, spec.search_steps, None) \
            and not _step_until(m, switch, -1, True, 2 * spec.search_steps, None):
        raise HomingFailed(f"{name} home switch not found within {spec.search_steps} steps either side: check its wiring, "
                           f"its magnet and search_steps")
    _step_until(m, switch, -1, False, spec.search_steps, f"{name} home switch stays active over {spec.search_steps} steps: stuck or wired wrong")
    m.move(-int(spec.clearance_steps))
    if switch.active():
        raise HomingFailed(f"{name} home switch active again {spec.clearance_steps} steps below its edge: a second magnet, or noise on its line")
    reach = 2 * int(spec.clearance_steps) + spec.search_steps
    _step_until(m, switch, +1, True, reach, f"{name} home switch lost on the fine approach (not active within {reach} steps)")
    return HomingResult(m.position, m.moved)


def _step_until(m: _Counted, switch: HomeSwitch, direction: int, want: bool, limit: int, failure: str | None) -> bool:
    """Step one step at a time in `direction` until switch.active() == want, at most `limit` steps."""
    for _ in range(int(limit)):
        m.move(direction)
        if switch.active() == want:
            return True
    if failure is not None:
        raise HomingFailed(failure)
    return False


def measure_turn_steps(stepper: Stepper, switch: HomeSwitch, believed_steps_per_rev: float, name: str = "yaw") -> int:
    """Steps in one turn of the output, to a step: from the switch's edge (find_home_edge first), positively
    off the switch, on to 90 % of a turn, then one step at a time until the edge trips again; then back to
    the edge the way it came. The gear ratio is this over the nominal steps per turn, times 64."""
    m = _Counted(stepper)
    limit = int(believed_steps_per_rev)
    _step_until(m, switch, +1, False, limit, f"{name} home switch stays active over {limit} steps: stuck or wired wrong")
    bulk = int(0.9 * believed_steps_per_rev) - m.position
    if bulk > 0:
        m.move(bulk)
    if switch.active():
        raise HomingFailed(f"{name} home switch active {m.position} steps into a turn: a second magnet, or a gear far from its ratio")
    _step_until(m, switch, +1, True, limit // 5, f"{name} home switch not met again within 110 % of a turn")
    turn = m.position
    m.move(-turn)
    return turn
