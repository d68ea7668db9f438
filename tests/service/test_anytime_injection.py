"""Anytime injection (service.inject_below_sigma_deg, alignment_run.py AlignmentRun._provisional): after
each lap the run's `ok` estimate goes to the autopilot as a provisional heading once its sigma is below the
setting, each better one again, then the run's final heading; end to end through the simulated autopilot."""

import dataclasses
import math

import pytest
from svc_support import after, bundle, finished, serve_until

from companion.domain.exceptions import ConfigError
from companion.northfinding.model_check import Quality
from companion.procedure import stop_rule
from companion.service import alignment_run
from companion.service.status_snapshot import StatusSnapshots
from svc_support import service_config

LAPS = 4


def _texts(b):
    return [(t, text) for t, _, text in b.ground_station.texts]


def test_a_run_injects_provisional_headings_lap_by_lap_and_then_the_final(tmp_path):
    b = bundle(tmp_path, service={"inject_below_sigma_deg": 60.0})
    seen = []

    def watch(now):  # what the service holds and what the autopilot's EKF says, at every poll
        s = b.service
        c = s.carried
        yaw = s.vehicle.attitude_yaw_rad
        seen.append((now, s.status.running, s.status.heading_kind, None if c is None else c.heading_deg(),
                     None if yaw is None else math.degrees(yaw) % 360.0))

    try:
        b.service.pollers = tuple(b.service.pollers) + (watch,)
        after(b, 1.0, lambda now: b.ground_station.start(laps=LAPS))
        serve_until(b, finished)
        serve_until(b, lambda s: False, max_s=2.0)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted, out
        assert len(b.service.outcomes) == 1
        texts = _texts(b)
        provisional = [(t, x) for t, x in texts if x.startswith("NF: provisional heading ")]
        final = [(t, x) for t, x in texts if x.startswith("NF: heading ")]
        laps = [int(x.split("after lap ")[1].split()[0]) for _, x in provisional]
        assert laps and laps[0] == 1 and laps == sorted(laps) and max(laps) < LAPS  # never the last lap's: that is the final
        sigmas = [float(x.split("+- ")[1].split()[0]) for _, x in provisional]
        assert sigmas == sorted(sigmas, reverse=True) and len(set(sigmas)) == len(sigmas)  # each one better than the last
        assert len(final) == 1 and final[0][1].endswith("(ok), final") and final[0][0] > provisional[-1][0]
        # while the run went on, the provisional heading was held and the autopilot took it
        during = [r for r in seen if r[1] and r[2] == "provisional"]
        assert during and all(r[3] is not None for r in during)
        assert any(r[4] is not None and abs(math.remainder(r[4] - r[3], 360.0)) < 1.0 for r in during)
        assert any("provisional heading: autopilot yaw" in e for e in b.events)
        assert all(r[2] != "final" for r in seen if r[0] < final[0][0])  # never shown as final before the final
        assert b.service.status.heading_kind == "final" == b.service.injector.kind
        snap = StatusSnapshots(b.service.view).build(b.service.clock.monotonic_s())
        assert snap["injection"]["heading_kind"] == "final"
        first = float(provisional[0][1].split("heading ")[1].split()[0])
        assert abs(math.remainder(first - out.truth_heading_deg, 360.0)) < 4.0 * sigmas[0]
    finally:
        b.close()


def test_without_the_setting_only_the_final_heading_is_injected(tmp_path):
    b = bundle(tmp_path)
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=2))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert out.ok and out.accepted
        texts = [x for _, x in _texts(b)]
        assert not any("provisional" in x for x in texts)
        assert [x for x in texts if x.startswith("NF: heading ")][0].endswith("(ok)")
    finally:
        b.close()


def test_a_degraded_estimate_is_never_injected_and_a_run_without_a_final_heading_drops_its_provisional_one(tmp_path, monkeypatch):
    """The estimator's verdict scripted from lap 2 on (the model check saying `degraded`, as a drift that the
    residuals reject would): lap 1's `ok` estimate is injected as provisional, no degraded one is, and the
    run's degraded end drops the provisional heading, saying so, instead of leaving it to look final."""
    real = stop_rule.estimate_heading

    def scripted(method, dwells, *args, **kwargs):
        r = real(method, dwells, *args, **kwargs)
        if len({d.lap for d in dwells}) >= 2:
            check = dataclasses.replace(r.check, quality=Quality.DEGRADED, reasons=("scripted: the residuals exceed the noise model",))
            r = dataclasses.replace(r, check=check)
        return r

    monkeypatch.setattr(stop_rule, "estimate_heading", scripted)
    monkeypatch.setattr(alignment_run, "estimate_heading", scripted)
    b = bundle(tmp_path, service={"inject_below_sigma_deg": 60.0})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=3))
        serve_until(b, finished)
        out = b.service.outcomes[-1]
        assert not out.ok and "degraded" in out.reason
        events = b.events
        assert [e for e in events if e.startswith("NF: provisional heading ")][0].endswith("after lap 1 (ok; refining)")
        assert len([e for e in events if e.startswith("NF: provisional heading ")]) == 1
        assert any(e.startswith("NF: lap 2: ") and e.endswith("(degraded)") for e in events)
        assert any(e.startswith("NF: heading dropped: the run that gave the provisional heading ended without a final one") for e in events)
        assert b.service.carried is None and b.service.status.heading_kind == "none"
    finally:
        b.close()


@pytest.mark.parametrize("value, ok", [(None, None), (2.5, 2.5), (0.0, "must be positive"), (-1.0, "must be positive"),
                                       (200.0, "<= 180"), ("x", "number")])
def test_the_setting_is_validated_and_its_key_named(tmp_path, value, ok):
    if isinstance(ok, str):
        with pytest.raises(ConfigError, match=f"inject_below_sigma_deg.*{ok}"):
            service_config(tmp_path, service={"inject_below_sigma_deg": value})
    else:
        assert service_config(tmp_path, service={"inject_below_sigma_deg": value}).service.inject_below_sigma_deg == ok
