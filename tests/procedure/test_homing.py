"""Homing with a home switch: from any start, on either side of the switch, the stage ends at its mark
with the backlash on the positive side, to the step; a missing or stuck switch is a clear error."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.domain.homing import HomingSpec
from companion.procedure.homing import HomingFailed, find_home_edge
from companion.procedure.turntable import Turntable
from companion.service.stage_homing import home_yaw_with_switch
from sim.clock import VirtualClock
from sim.home_switch import SimHomeSwitch, SimHomeSwitchSpec
from sim.turntable import SimStepper, StepperSpec


class _Stage:
    def __init__(self):
        self.calls = []

    def homed(self, how, homed_by, index):
        self.calls.append((homed_by, index))


def _yaw(backlash, start_steps, offset=40, sd=0.0, seed=0, window=30.0):
    clock = VirtualClock()
    motor = SimStepper("yaw", StepperSpec(2048, 0.0, backlash), clock, np.random.default_rng(seed))
    motor.motor_steps, motor.output_steps = start_steps, float(start_steps)
    switch = SimHomeSwitch(motor, SimHomeSwitchSpec(offset, window, sd), backlash, np.random.default_rng(seed + 1), wraps=True)
    tt = Turntable(SimStepper("r", StepperSpec(512, 0.0), clock, np.random.default_rng(2)),
                   SimStepper("p", StepperSpec(512, 0.0), clock, np.random.default_rng(3)), motor, clock, settle_s=0.0)
    return motor, switch, tt


@settings(max_examples=60, deadline=None)
@given(start=st.integers(-3000, 3000), backlash=st.sampled_from([0.0, 3.0, 10.0, 15.0]), offset=st.integers(-100, 100))
def test_from_any_start_the_yaw_stage_ends_at_its_mark(start, backlash, offset):
    motor, switch, tt = _yaw(backlash, start, offset)
    stage = _Stage()
    home_yaw_with_switch(tt, motor, switch, HomingSpec(offset, 2048), stage)
    assert stage.calls == [("switch", -offset)]
    turns = round((motor.output_steps + backlash) / 2048)
    assert motor.output_steps - 2048 * turns == pytest.approx(-backlash)
    assert tt.yaw_index == 0 and tt.yaw_approached


def test_a_stage_that_starts_on_its_switch_backs_off_and_approaches_positively():
    motor, switch, tt = _yaw(10.0, -30, offset=40)
    assert switch.active()
    result = find_home_edge(motor, switch, HomingSpec(40, 2048))
    assert result.edge_from_start_steps == -40 - (-30)
    assert motor.motor_steps == -40 and motor.output_steps == -50.0


def test_a_tilt_stage_with_little_travel_is_searched_on_both_sides():
    clock = VirtualClock()
    motor = SimStepper("roll", StepperSpec(512, 0.0, 2.0), clock, np.random.default_rng(0))
    motor.motor_steps, motor.output_steps = 60, 60.0
    switch = SimHomeSwitch(motor, SimHomeSwitchSpec(5, 4.0, 0.0), 2.0, np.random.default_rng(1), wraps=False)
    result = find_home_edge(motor, switch, HomingSpec(5, 100), "roll")
    assert motor.motor_steps == -5 and result.edge_from_start_steps == -65
    assert motor.motor_steps < 60 + 100


def test_the_repeatability_of_the_edge_is_the_switch_s():
    """With a trip point jittering 0.3 steps s.d., the edge lands on the nominal step or a neighbour."""
    found = []
    motor, switch, tt = _yaw(3.0, 500, offset=40, sd=0.3, seed=5)
    for k in range(200):
        motor.move(int(np.random.default_rng(k).integers(50, 400)))
        find_home_edge(motor, switch, HomingSpec(40, 2048))
        found.append(motor.motor_steps % 2048)
    values, counts = np.unique(found, return_counts=True)
    assert set(values) <= {2048 - 41, 2048 - 40, 2048 - 39}
    assert counts[list(values).index(2048 - 40)] > 150


def test_no_switch_and_a_stuck_switch_are_clear_errors():
    clock = VirtualClock()
    motor = SimStepper("yaw", StepperSpec(2048, 0.0), clock, np.random.default_rng(0))

    class Never:
        def active(self):
            return False

    class Always:
        def active(self):
            return True

    with pytest.raises(HomingFailed, match="not found within 2048 steps either side"):
        find_home_edge(motor, Never(), HomingSpec(0, 2048))
    with pytest.raises(HomingFailed, match="stays active over 2048 steps: stuck or wired wrong"):
        find_home_edge(motor, Always(), HomingSpec(0, 2048))


@pytest.mark.parametrize("bad", [dict(offset_steps=1.5, search_steps=10), dict(offset_steps=0, search_steps=0),
                                 dict(offset_steps=0, search_steps=10, clearance_steps=0),
                                 dict(offset_steps=0, search_steps=10, repeatability_sd_deg=float("nan"))])
def test_homing_spec_refuses_nonsense(bad):
    with pytest.raises(ValueError):
        HomingSpec(**bad)
