"""The model check's verdict decides what reaches the autopilot (real MAVLink on loopback UDP, virtual time).

The simulated rig sits at another latitude than the operator gave (`simulation.true_latitude_deg`): at 60 deg
for 35.26 given the estimate is rejected, at 50 deg it is degraded; only `ok`, and `degraded` where
`service.inject_degraded` allows it, is injected.
"""

from pymavlink import mavutil
from pymavlink.dialects.v20.common import MAV_RESULT_ACCEPTED, MAV_RESULT_FAILED
from svc_support import after, bundle, serve_until

from companion.mavlink import dialect


def _run(tmp_path, true_latitude_deg, laps, **service):
    b = bundle(tmp_path, simulation={"true_latitude_deg": true_latitude_deg}, procedure={"laps": laps}, service=service)
    after(b, 1.0, lambda now: b.ground_station.start())
    serve_until(b, lambda s: bool(s.outcomes))
    serve_until(b, lambda s: False, max_s=3.0)
    return b


def _texts(b):
    return [t for _, _, t in b.ground_station.texts]


def _sent_status_quality(b):
    dialect.load()
    b.service.link.flush_tlog()
    log = mavutil.mavlink_connection(str(b.service.outcomes[-1].recording / "telemetry.tlog"), dialect=dialect.DIALECT)
    q = []
    while (m := log.recv_match(type="NORTH_FINDER_STATUS")) is not None:
        q.append(m.quality)
    return q


def test_a_rejected_heading_is_not_injected_and_the_whole_reason_reaches_the_ground_station(tmp_path):
    b = _run(tmp_path, 60.0, 5)
    try:
        out = b.service.outcomes[-1]
        d = dialect.load()
        assert not out.ok and out.result.quality == "rejected" and out.reason.startswith("heading rejected: fitted horizontal Earth rate")
        assert len(b.autopilot.log.vpe) == 0 and b.service.state == "failed"
        assert [m.result for _, m in b.ground_station.acks if m.result != 5][-1] == MAV_RESULT_FAILED
        long = [t for t in _texts(b) if t.startswith("NF: heading rejected: ")]
        assert len(long) == 1 and len(long[0]) > 150 and "expected at latitude 35.26 deg" in long[0]
        assert b.ground_station.named["NF_QUAL"][-1][1] == d.NORTH_FINDER_QUALITY_REJECTED
        assert _sent_status_quality(b)[-1] == d.NORTH_FINDER_QUALITY_REJECTED
    finally:
        b.close()


def test_a_degraded_heading_is_not_injected_by_default(tmp_path):
    b = _run(tmp_path, 50.0, 6)
    try:
        out = b.service.outcomes[-1]
        assert not out.ok and out.result.quality == "degraded" and "service.inject_degraded is false" in out.reason
        assert len(b.autopilot.log.vpe) == 0
        assert any(t.startswith("NF: degraded ") and t.endswith(", not injected") for t in _texts(b))
        assert b.ground_station.named["NF_QUAL"][-1][1] == dialect.load().NORTH_FINDER_QUALITY_DEGRADED
    finally:
        b.close()


def test_a_degraded_heading_is_injected_with_its_inflated_sigma_where_the_config_allows(tmp_path):
    b = _run(tmp_path, 50.0, 6, inject_degraded=True)
    try:
        out = b.service.outcomes[-1]
        r = out.result
        assert out.ok and out.accepted and r.quality == "degraded" and r.check.sigma_factor > 1.5
        assert out.sigma_deg >= r.sigma_deg
        assert [m.result for _, m in b.ground_station.acks if m.result != 5][-1] == MAV_RESULT_ACCEPTED
        assert any(t.startswith("NF: heading ") and t.endswith("deg (degraded)") for t in _texts(b))
        assert any(t.startswith("NF: degraded: fitted horizontal Earth rate") for t in _texts(b))
        assert len(b.autopilot.log.vpe) > 0
    finally:
        b.close()


def test_an_automatic_alignment_is_not_retried_after_a_rejected_heading(tmp_path):
    b = bundle(tmp_path, simulation={"true_latitude_deg": 60.0}, procedure={"laps": 5},
               service={"auto_align": {"enabled": True, "stationary_s": 5.0}})
    try:
        serve_until(b, lambda s: bool(s.outcomes))
        first_end_s = b.service.clock.monotonic_s()
        serve_until(b, lambda s: False, max_s=120.0)
        assert [o.result.quality for o in b.service.outcomes] == ["rejected"]
        assert b.service.state == "failed" and b.service.clock.monotonic_s() - first_end_s >= 119.0
        assert not any(t.startswith("NF: alignment started") for tt, _, t in b.ground_station.texts if tt > first_end_s)
    finally:
        b.close()
