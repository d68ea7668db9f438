"""Faults the service survives (docs/reliability.md lists each with its test)."""

import time

import pytest
from svc_support import after, bundle, finished, serve_until


@pytest.mark.parametrize("down_s", [15.0, 180.0], ids=["seconds", "minutes"])
def test_link_down_pauses_motion_and_the_run_completes(tmp_path, down_s):
    b = bundle(tmp_path, autopilot={"events": [{"t_s": 30.0, "action": "link_down", "duration_s": down_s}]})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted
        assert "autopilot heartbeat lost" in b.events and "autopilot link back" in b.events
        assert any("paused" in e for e in b.events)
    finally:
        b.close()


def test_link_down_longer_than_the_limit_aborts_with_the_reason(tmp_path):
    b = bundle(tmp_path, service={"link_loss_abort_s": 120.0},
               autopilot={"events": [{"t_s": 30.0, "action": "link_down", "duration_s": 400.0}]})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda s: bool(s.outcomes))
        out = b.service.outcomes[-1]
        assert not out.ok and "more than 120 s" in out.reason
        assert not b.rig.world.yaw.energised
    finally:
        b.close()


def test_slipping_roll_pitch_stages_fail_the_run_with_a_reason(tmp_path):
    b = bundle(tmp_path, procedure={"laps": 2}, simulation={"missed_step_probability": 0.5})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=2))
        serve_until(b, lambda s: bool(s.outcomes))
        out = b.service.outcomes[-1]
        assert not out.ok and "did not close" in out.reason and "a stage slipped" in out.reason, out.reason
        assert b.service.state == "stage_unknown" and not b.service.stage.known
        serve_until(b, lambda s: False, max_s=2.0)
        assert any("yaw stage position unknown" in t for _, _, t in b.ground_station.texts)
    finally:
        b.close()


def test_wall_clock_jumps_do_not_disturb_a_run(tmp_path, monkeypatch):
    """The service's clock is the Clock port (monotonic on the Pi); wall time only stamps the journal and
    the tlog. A wall clock stepped by a day mid-run (NTP, GPS) changes nothing in the run."""
    b = bundle(tmp_path)
    real = time.time
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        after(b, 40.0, lambda now: monkeypatch.setattr(time, "time", lambda: real() + 86400.0))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted
    finally:
        monkeypatch.setattr(time, "time", real)
        b.close()


def test_a_resume_after_a_wall_clock_step_back_is_refused(tmp_path, monkeypatch):
    """Gap checks use wall time across a power cut (monotonic time restarts at boot); a negative gap means
    the clock was stepped, and the cut-short run is abandoned rather than trusted."""
    from companion.storage.recording.journal import JournalEntry, read_journal, write_journal

    root = tmp_path / "runs"
    d = root / "run-x"
    d.mkdir(parents=True)
    from companion.storage.recording.schema import RecordingMeta
    from companion.storage.recording.writer import RecordingWriter

    RecordingWriter(d, RecordingMeta(sample_rate_hz=20.0, latitude_deg=35.26, dwell_s=3.0, positions_per_lap=17, yaw_step_deg=22.5,
                                     sensors={}, notes="")).close()
    write_journal(d, JournalEntry("running", 1, "kalman", None, None, "test", "paper", tuple(22.5 * i for i in range(17)), 3.0, 0, 1, 1,
                                  0, 0, 0, 0, 0, (0.0, 0.0), None, 3.0, 3.0, time.time() + 3600.0))
    b = bundle(tmp_path)
    try:
        serve_until(b, lambda s: False, max_s=10.0)
        assert read_journal(d).state == "abandoned" and "since its last position" in read_journal(d).reason
    finally:
        b.close()


def test_a_full_disk_mid_run_fails_the_run_with_the_reason_and_the_journal_says_so(tmp_path, monkeypatch):
    import errno

    from companion.storage.recording.journal import read_journal
    from companion.storage.recording.writer import RecordingWriter

    plain = RecordingWriter.write_dwell
    count = {"n": 0}

    def write_dwell(self, *a, **kw):
        count["n"] += 1
        if count["n"] > 5:
            raise OSError(errno.ENOSPC, "No space left on device")
        return plain(self, *a, **kw)

    monkeypatch.setattr(RecordingWriter, "write_dwell", write_dwell)
    b = bundle(tmp_path)
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        serve_until(b, lambda s: bool(s.outcomes), max_s=3600.0)
        out = b.service.outcomes[-1]
        assert not out.ok and "No space left on device" in out.reason and str(out.recording) in out.reason
        assert read_journal(out.recording).state == "failed" and b.service.state == "failed"
        assert len(b.autopilot.log.vpe) == 0
    finally:
        b.close()
