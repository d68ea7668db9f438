"""The carousel schedule through the service (guards.py ChunkedImu.acquire_turning, alignment_run.py
_StateImu): end to end through the simulated autopilot in virtual time, and the safety gate mid-leg."""

import json
import math
import os

import numpy as np
import pytest
from svc_support import SimulatedCrash, after, bundle, crash_at, finished, restart, serve_until

from companion.storage.recording.reader import read_recording
from companion.storage.recording.schema import MISSING_FILE

LAPS = 6


def _carousel(d):
    d["procedure"].pop("dwell_s")  # a leg lasts leg_turns at rate_rpm


def carousel_bundle(tmp_path, **kw):
    return bundle(tmp_path, procedure={"schedule": "carousel", "laps": LAPS}, edit=_carousel, **kw)


def _leg_spy(b):
    """Record (service time, steps) at the start of every leg the service's chunked IMU turns."""
    legs = []
    inner = b.service.imu.acquire_turning

    def spy(n, yaw, steps, period):
        legs.append((b.service.clock.monotonic_s(), steps))
        return inner(n, yaw, steps, period)

    b.service.imu.acquire_turning = spy
    return legs


def test_a_carousel_run_is_injected_within_4_sigma_and_the_stage_ends_at_its_mark(tmp_path):
    b = carousel_bundle(tmp_path)
    try:
        legs = _leg_spy(b)
        after(b, 1.0, lambda now: b.ground_station.start(laps=LAPS))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted, out
        assert out.result.quality == "ok"
        assert abs(math.remainder(out.heading_deg - out.truth_heading_deg, 360.0)) < 4.0 * out.sigma_deg
        spr = b.service.yaw_guard.steps_per_rev
        assert [s for _, s in legs] == [spr, -spr] * LAPS  # one turn each way per lap
        dwells = read_recording(out.recording).dwells()
        assert len(dwells) == 2 * LAPS and all(d.yaw_track_deg is not None for d in dwells)
        track = dwells[0].yaw_track_deg
        assert track[0] < 5.0 and track[-1] > 355.0 and np.all(np.diff(track) >= 0)
        assert b.service.yaw_guard.position_steps == 0 == b.rig.world.yaw.motor_steps
        assert b.service.stage.state.moving_to is None and b.service.stage.yaw_index == 0
    finally:
        b.close()


def test_arming_mid_leg_stops_the_stage_within_one_chunk_and_the_guard_counts_the_steps_made(tmp_path):
    arm_s = 16.0  # inside the first leg (it turns from about 12.8 s to 20.3 s of service time)
    b = carousel_bundle(tmp_path, autopilot={"events": [{"t_s": arm_s, "action": "arm"}]})
    seen = {}

    def when_armed_seen(now):  # the service's loop hears the arming (the autopilot's next HEARTBEAT)
        if b.service.vehicle.armed and "t_s" not in seen:
            seen.update(t_s=now, steps=b.rig.world.yaw.motor_steps)

    try:
        legs = _leg_spy(b)
        b.service.pollers = tuple(b.service.pollers) + (when_armed_seen,)
        after(b, 1.0, lambda now: b.ground_station.start(laps=LAPS))
        serve_until(b, lambda s: bool(s.outcomes))
        serve_until(b, lambda s: False, max_s=2.0)
        out = b.service.outcomes[-1]
        assert not out.ok and "armed" in out.reason
        assert len(legs) == 1 and legs[0][0] < arm_s < seen["t_s"] <= arm_s + 1.1  # heard within a heartbeat
        spr = b.service.yaw_guard.steps_per_rev
        made = b.rig.world.yaw.motor_steps
        assert made == seen["steps"] and 0 < made < spr  # stopped mid-leg at the chunk's end: no step after
        assert b.service.yaw_guard.position_steps == made  # the owner of the yaw position told the steps made
        assert b.service.stage.state.moving_to is None and b.service.stage.yaw_index == made
        assert not b.rig.world.yaw.energised
    finally:
        b.close()


def test_motion_mid_leg_loses_that_leg_only_and_the_stage_finishes_its_turn(tmp_path):
    b = carousel_bundle(tmp_path, autopilot={"events": [{"t_s": 16.0, "action": "rotate", "value": 2.0, "duration_s": 2.0}]})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=LAPS))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted, out
        rec = read_recording(out.recording)
        assert [(d.lap, d.position) for d in rec.dwells()][:2] == [(0, 1), (1, 0)]  # lap 0's first leg lost
        missing = [json.loads(line) for line in (out.recording / MISSING_FILE).read_text().splitlines()]
        assert [(m["lap"], m["position"]) for m in missing] == [(0, 0)] and "the leg is lost" in missing[0]["reason"]
        assert b.service.yaw_guard.position_steps == 0 == b.rig.world.yaw.motor_steps
        assert any("paused: waiting for the vehicle" in e for e in b.events)
    finally:
        b.close()


@pytest.mark.slow  # about 15 s alone, 35 s on a loaded machine
def test_a_carousel_alignment_through_the_real_drivers_on_the_emulated_rig(tmp_path):
    """hardware: emulated: the sampler steps the yaw stage through the emulated GPIO lines between its
    samples (hardware/sampler.py acquire_turning), behind the service's chunks and guard."""

    def emulated(d):
        _carousel(d)
        d["pi"]["sample_rate_hz"] = 20.0

    b = bundle(tmp_path, base="emulated-icm42688p.yaml", procedure={"schedule": "carousel", "laps": 2}, edit=emulated)
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=2))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted, out
        assert abs(math.remainder(out.heading_deg - out.truth_heading_deg, 360.0)) < 4.0 * out.sigma_deg
        dwells = read_recording(out.recording).dwells()
        assert len(dwells) == 4
        for d in dwells:  # the stage turned during the samples: the gyro's z reads the table's 48 deg/s, signed
            direction = np.sign(d.yaw_track_deg[-1] - d.yaw_track_deg[0])
            assert abs(np.median(d.block.gyro_dps[:, 2]) - direction * 48.0) < 2.0
        assert b.service.yaw_guard.position_steps == 0 == b.rig.world.yaw.motor_steps
    finally:
        b.close()


def test_arming_mid_leg_with_the_pause_policy_stops_the_stage_until_disarmed_and_loses_that_leg_only(tmp_path):
    b = carousel_bundle(tmp_path, service={"auto_align": {"enabled": False, "on_disturbance": "pause"}},
                        autopilot={"events": [{"t_s": 16.0, "action": "arm"}, {"t_s": 30.0, "action": "disarm"}]})
    seen = {}

    def while_paused(now):
        if 20.0 <= now <= 28.0:  # armed and heard: the stage stands
            seen.setdefault("first", b.rig.world.yaw.motor_steps)
            seen["last"] = b.rig.world.yaw.motor_steps

    try:
        legs = _leg_spy(b)
        b.service.pollers = tuple(b.service.pollers) + (while_paused,)
        after(b, 1.0, lambda now: b.ground_station.start(laps=LAPS))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted, out
        assert 0 < seen["first"] == seen["last"] < b.service.yaw_guard.steps_per_rev
        assert len(legs) == 2 * LAPS and legs[1][0] > 30.0  # the paused leg finished its turn after the disarm
        # the vehicle state counts the arming as motion, so the interrupted leg is written missing, as motion mid-leg
        assert [(d.lap, d.position) for d in read_recording(out.recording).dwells()][0] == (0, 1)
        missing = [json.loads(line) for line in (out.recording / MISSING_FILE).read_text().splitlines()]
        assert [(m["lap"], m["position"]) for m in missing] == [(0, 0)]
        assert any("paused: waiting for the vehicle to be disarmed" in e for e in b.events)
        assert b.service.yaw_guard.position_steps == 0 == b.rig.world.yaw.motor_steps
    finally:
        b.close()


def test_a_gyro_array_keeps_every_chip_through_the_services_chunks(tmp_path):
    b = bundle(tmp_path, simulation={"gyro_count": 3})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        rec = read_recording(out.recording)
        assert rec.meta.gyro_count == 3
        block = rec.dwells()[0].block
        assert block.array_gyro_dps.shape == (block.n_samples, 3, 3)
        np.testing.assert_array_equal(block.array_gyro_dps[:, 0, :], block.gyro_dps)
    finally:
        b.close()


def test_a_gyro_array_carousel_runs_through_the_service_with_every_chip_seeing_the_table_rate(tmp_path):
    b = bundle(tmp_path, procedure={"schedule": "carousel", "laps": 2}, edit=_carousel, simulation={"gyro_count": 4})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=2))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted, out.reason
        dwells = read_recording(out.recording).dwells()
        assert len(dwells) == 4
        for d in dwells:  # each chip reads the signed 48 deg/s of 8 rpm (its own scale factor and bias on it)
            direction = np.sign(d.yaw_track_deg[-1] - d.yaw_track_deg[0])
            z = np.median(d.block.array_gyro_dps[:, :, 2], axis=0)
            assert z.shape == (4,) and np.all(np.abs(z - direction * 48.0) < 1.0), z
    finally:
        b.close()


def test_a_crash_mid_leg_leaves_the_yaw_position_unknown_and_the_restart_homes_before_its_heading(tmp_path, monkeypatch):
    """The process dies inside a leg (svc_support.crash_at): the leg's intent stays on disk without its
    arrival, so the restarted service homes with its switch, then aligns. Noise-free, without the gear's
    backlash: with it (sim.yaml's 3 steps) the clockwise and counter-clockwise legs of a noise-free run
    really disagree (0.84 deg: the backlash, and the table rate's transient at each reversal through the
    sensor's mount tilt), through the service as through one call per leg (the test below), and the model
    check rightly degrades the heading."""
    monkeypatch.setattr(os, "fsync", lambda fd: None)  # an in-process crash: the page cache survives either way
    b = carousel_bundle(tmp_path, simulation={"profile": "ideal", "yaw_backlash_steps": 0,
                                              "home_switches": {"yaw": {"offset_steps": 40, "window_steps": 30,
                                                                        "repeatability_sd_steps": 0.1}}})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=LAPS))
        crash_at(b, 16.0)  # inside the first leg (about 12.8 s to 20.3 s)
        with pytest.raises(SimulatedCrash):
            serve_until(b, lambda s: False, max_s=17.0)
        assert b.service.stage.state.moving_to is not None  # the leg's intent, never arrived
        events = []
        s = restart(b, events)
        assert not s.stage.known
        after(b, 5.0, lambda now: b.ground_station.start(laps=LAPS))
        serve_until(b, finished, max_s=3600.0)
        out = s.outcomes[-1]
        assert out.ok and out.accepted, out.reason
        assert any("homed" in e for e in events)
        assert abs(math.remainder(out.heading_deg - out.truth_heading_deg, 360.0)) < max(4.0 * out.sigma_deg, 0.5)
    finally:
        b.close()


def _noise_free_carousel(tmp_path, poll_interval_s):
    (tmp_path / f"poll{poll_interval_s}").mkdir()
    b = bundle(tmp_path / f"poll{poll_interval_s}", procedure={"schedule": "carousel", "laps": 2}, edit=_carousel,
               simulation={"profile": "ideal"}, service={"poll_interval_s": poll_interval_s})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=2))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        return read_recording(out.recording).dwells(), out
    finally:
        b.close()


def test_the_chunks_of_a_leg_make_one_step_train_so_the_chunk_size_changes_nothing(tmp_path):
    """ChunkedImu.acquire_turning passes each chunk's first step at its due time (the TurningImu port's
    chunk form) and the simulator continues the leg's train: 2-sample chunks (0.1 s at 20 Hz) and 20-sample
    ones (1 s) record the same samples, the same table rate and the same tags (one step may differ where a
    step falls due exactly at a sample's stamp: either count is the stamp's), so the same estimate.
    (Before, each chunk restarted the step train at its start and a chunk whose steps outlasted its samples
    pushed the next chunk's samples late: 1.87 deg against 0.43 deg of clockwise/counter-clockwise split.)"""
    fine, out_fine = _noise_free_carousel(tmp_path, 0.1)
    coarse, out_coarse = _noise_free_carousel(tmp_path, 1.0)
    step_deg = 360.0 / 2048
    assert len(fine) == len(coarse) == 4
    for a, c in zip(fine, coarse):
        np.testing.assert_array_equal(a.t_s - a.t_s[0], c.t_s - c.t_s[0])
        assert np.max(np.abs(np.diff(a.t_s) - 0.05)) < 1e-9  # one sample grid through the chunks: no gap
        np.testing.assert_allclose(a.block.gyro_dps, c.block.gyro_dps, atol=1e-9)
        assert np.max(np.abs(a.yaw_track_deg - c.yaw_track_deg)) <= step_deg + 1e-9
        assert np.count_nonzero(a.yaw_track_deg != c.yaw_track_deg) <= 2
    assert abs(out_fine.result.heading_deg - out_coarse.result.heading_deg) < 0.01
