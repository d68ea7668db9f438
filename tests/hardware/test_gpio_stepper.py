import pytest

from companion.hardware.gpio_stepper import (
    FULL_STEP,
    HALF_STEP,
    GpioStepper,
    StepperWiring,
)
from sim.clock import VirtualClock
from sim.emulated_devices import EmulatedLineRequest


def motor(mode="full", steps_per_rev=2048, **kw):
    w = StepperWiring("yaw", "/dev/gpiochip0", (5, 6, 13, 19), mode, steps_per_rev, **kw)
    req = EmulatedLineRequest(w.lines, mode)
    return req, GpioStepper(req, w, VirtualClock())


def test_full_step_sequence_forward_and_back():
    req, m = motor()
    m.move(4)
    assert req.history == [FULL_STEP[0], FULL_STEP[1], FULL_STEP[2], FULL_STEP[3], FULL_STEP[0]]
    m.move(-2)
    assert req.history[-2:] == [FULL_STEP[3], FULL_STEP[2]]


def test_half_step_sequence():
    req, m = motor("half", 4096)
    m.move(8)
    assert req.history[1:] == list(HALF_STEP[1:]) + [HALF_STEP[0]]


def test_coils_released_means_all_lines_low():
    req, m = motor()
    m.move(3)
    assert m.energised
    m.release()
    assert req.history[-1] == (0, 0, 0, 0) and not m.energised
    m.move(1)
    assert req.history[-2] == FULL_STEP[3] and req.history[-1] == FULL_STEP[0]


def test_step_period_and_states_per_step():
    req, m = motor("full", 512, step_period_s=0.01)
    m.move(10)
    assert m.wiring.states_per_step == 4
    assert len(req.history) == 1 + 40
    assert m.clock.monotonic_s() == pytest.approx(0.1)


def test_reversed_wiring_runs_the_sequence_backwards():
    req, m = motor(reversed=True)
    m.move(1)
    assert req.history == [FULL_STEP[0], FULL_STEP[3]]


@pytest.mark.parametrize("bad", [dict(lines=(1, 2, 3)), dict(lines=(1, 1, 2, 3)), dict(mode="micro"), dict(steps_per_rev=1000),
                                 dict(step_period_s=0.0)])
def test_wiring_is_checked(bad):
    kw = dict(name="yaw", chip="/dev/gpiochip0", lines=(5, 6, 13, 19))
    kw.update(bad)
    with pytest.raises(ValueError):
        StepperWiring(**kw)


def test_non_integer_steps_refused():
    _, m = motor()
    with pytest.raises(ValueError, match="whole number"):
        m.move(1.5)
