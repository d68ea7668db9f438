"""ChunkedImu.acquire_turning (service/guards.py): a carousel leg in chunks behind the yaw guard, on a
scripted turning IMU (no simulator): the steps of each chunk, the permit before each, the count after."""

from types import SimpleNamespace

import numpy as np
import pytest

from companion.domain.exceptions import RunAborted
from companion.domain.ports import ImuBlock
from companion.service.guards import ChunkedImu, GuardedStepper
from sim.clock import VirtualClock

RATE_HZ = 100.0


class _Motor:
    steps_per_rev = 2048
    step_period_s = 0.002
    energised = False

    def move(self, steps):
        self.moved = getattr(self, "moved", 0) + steps

    def release(self):
        pass


class _TurningImu:
    """Takes k samples while 'issuing' steps one every period from its call (as sim/world.py does), and
    reports one late step per stepping call in last_stats (as a driver sampler would)."""

    sample_rate_hz = RATE_HZ

    def __init__(self, clock):
        self.clock, self.calls, self.first_steps = clock, [], []
        self.last_stats = None

    def _block(self, k):
        t = self.clock.monotonic_s() + np.arange(1, k + 1) / RATE_HZ
        return ImuBlock(t, np.zeros((k, 3)), np.tile([0.0, 0.0, 9.8], (k, 1)), np.full(k, 20.0))

    def acquire(self, k):
        self.calls.append((k, 0))
        block = self._block(k)
        self.clock.sleep_s(k / RATE_HZ)
        return block

    def acquire_turning(self, k, yaw, steps, period, first_step_at_s=None):
        """The chunk form (first_step_at_s): the first step due then, the call ending at its last sample."""
        assert isinstance(yaw, _Motor)  # the guard's own motor, never the guard
        assert first_step_at_s is not None and first_step_at_s >= self.clock.monotonic_s() - 1e-12
        self.calls.append((k, steps))
        self.first_steps.append(first_step_at_s)
        block = self._block(k)
        issued = np.sign(steps) * np.clip(np.floor((block.t_s - first_step_at_s) / period + 1e-9) + 1, 0, abs(steps))
        self.clock.sleep_s(max(k / RATE_HZ, first_step_at_s + (abs(steps) - 1) * period - self.clock.monotonic_s()))
        self.last_stats = SimpleNamespace(late_steps=1, late_step_max_s=0.003)
        return block, issued.astype(np.int64)


def _chunked(permit=lambda: None, chunk_s=0.1):
    clock = VirtualClock()
    track = SimpleNamespace(log=[])
    track.moving = lambda a, b: track.log.append(("moving", a, b))
    track.arrived = lambda at: track.log.append(("arrived", at))
    checkpoints = []
    guard = GuardedStepper(_Motor(), permit, track=track)
    imu = _TurningImu(clock)
    chunked = ChunkedImu(imu, chunk_s, SimpleNamespace(checkpoint=lambda: checkpoints.append(clock.monotonic_s())),
                         lambda t: False, clock)
    return chunked, guard, imu, track, checkpoints


def test_a_leg_is_taken_in_chunks_with_the_steps_due_in_each_and_one_continuous_track():
    chunked, guard, imu, track, checkpoints = _chunked()
    block, issued = chunked.acquire_turning(250, guard, -1000, 0.0025)  # 2.5 s of samples, 1000 steps of 2.5 ms
    assert [k for k, _ in imu.calls] == [10] * 25 and sum(s for _, s in imu.calls) == -1000
    # the steps due by each chunk's last sample: step j at j x 2.5 ms, so 41 by 0.1 s (0 .. 40), then 40 a chunk
    assert [s for _, s in imu.calls[:-1]] == [-41] + [-40] * 23 and imu.calls[-1][1] == -39  # the last takes the rest
    np.testing.assert_allclose(imu.first_steps, [0.0] + [0.0025 * (41 + 40 * c) for c in range(24)], atol=1e-12)  # one train
    np.testing.assert_allclose(np.diff(block.t_s), 0.01, atol=1e-12)  # and one sample grid
    expected = -np.clip(np.floor(block.t_s / 0.0025 + 1e-9) + 1, 0, 1000)
    np.testing.assert_array_equal(issued, expected)  # each sample tagged with the steps due by its stamp, as one call tags it
    assert len(checkpoints) == 25 and block.n_samples == 250 and issued.shape == (250,)
    assert issued[-1] == -1000 and np.all(np.diff(issued) <= 0) and np.all(np.diff(issued) >= -5)
    assert guard.position_steps == -1000 and track.log == [("moving", 0, -1000), ("arrived", -1000)]
    assert chunked.last_turn_late_steps == (25, 0.003)


def test_a_refused_permit_mid_leg_stops_it_and_the_count_is_the_steps_made():
    calls = {"n": 0}

    def permit():
        calls["n"] += 1
        if calls["n"] == 4:
            raise RunAborted("vehicle armed")

    chunked, guard, imu, track, _ = _chunked(permit)
    with pytest.raises(RunAborted):
        chunked.acquire_turning(250, guard, 1000, 0.0025)
    assert len(imu.calls) == 3 and guard.position_steps == 121  # three chunks (41, 40, 40 steps), none after
    assert track.log == [("moving", 0, 1000), ("arrived", 121)]


def test_a_bare_motor_is_refused():
    chunked, guard, _, _, _ = _chunked()
    with pytest.raises(TypeError, match="GuardedStepper"):
        chunked.acquire_turning(10, _Motor(), 10, 0.0025)
