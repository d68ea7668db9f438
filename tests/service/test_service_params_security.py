"""Parameters over MAVLink, signing and allowed systems."""

import math

import yaml
from svc_support import after, bundle, serve_until

from companion.service.params import PARAMS
from companion.mavlink import enums as mavlink
from sim.ground_station import SimGroundStation

KEY = "42" * 32


def test_parameters_list_set_persist_and_reject_bad_values(tmp_path):
    params_file = tmp_path / "params.yaml"
    b = bundle(tmp_path, service={"params_file": str(params_file)})
    try:
        gcs = b.ground_station
        after(b, 1.0, lambda now: gcs.param_request_list())
        after(b, 2.0, lambda now: gcs.param_set("NF_LAPS", 5, mavlink.MAV_PARAM_TYPE_INT32))
        after(b, 3.0, lambda now: gcs.param_set("NF_LAPS", 0, mavlink.MAV_PARAM_TYPE_INT32))
        after(b, 4.0, lambda now: gcs.param_set("NF_TARGET_SD", float("nan")))
        after(b, 5.0, lambda now: gcs.param_set("NF_BOGUS", 1.0))
        after(b, 6.0, lambda now: gcs.param_set("NF_MOUNT_YAW", 12.5))
        serve_until(b, lambda s: False, max_s=8.0)
        assert {p.name for p in PARAMS} <= set(gcs.params)
        assert gcs.params["NF_LAPS"] == 5 and b.service.params.laps == 5
        assert gcs.params["NF_MOUNT_YAW"] == 12.5
        saved = yaml.safe_load(params_file.read_text())
        assert saved["values"]["NF_LAPS"] == 5 and saved["values"]["NF_MOUNT_YAW"] == 12.5
        texts = " ".join(t for _, _, t in gcs.texts)
        assert "NF_LAPS: 0 outside 1..1000" in texts and "unknown parameter NF_BOGUS" in texts
        assert math.isfinite(b.service.params.target_sigma_deg)
    finally:
        b.close()
    b2 = bundle(tmp_path, service={"params_file": str(params_file)})
    try:
        assert b2.service.params.laps == 5 and b2.service.params.mount_yaw_deg == 12.5
    finally:
        b2.close()


def test_a_corrupt_params_file_is_named_and_the_config_used(tmp_path, caplog):
    params_file = tmp_path / "params.yaml"
    params_file.write_text("format: north-finder-params\nversion: 1\nvalues: {NF_LAPS: -4}\n")
    b = bundle(tmp_path, service={"params_file": str(params_file)})
    try:
        assert b.service.params.laps == 1
        assert "params.yaml" in caplog.text and "NF_LAPS" in caplog.text
    finally:
        b.close()


def test_unsigned_command_is_refused_when_signing_is_on_and_a_signed_one_runs(tmp_path):
    b = bundle(tmp_path, service={"signing_key": KEY})
    # the simulated autopilot routes the ground station's bytes unchecked, so the service itself must refuse
    b.autopilot.gcs.mav.signing.secret_key = None
    b.autopilot.gcs.mav.signing.sign_outgoing = False
    signed = b.ground_station
    unsigned = SimGroundStation(f"udpout:127.0.0.1:{b.autopilot.gcs_port}")
    b.service.pollers = tuple(b.service.pollers) + (unsigned.poll,)
    try:
        after(b, 2.0, lambda now: unsigned.start(laps=1))
        serve_until(b, lambda s: False, max_s=5.0)
        assert not b.service.running and not b.service.outcomes and unsigned.acks == []
        assert b.service.link.unsigned_rejected > 0
        after(b, 6.0, lambda now: signed.start(laps=1))
        serve_until(b, lambda s: bool(s.outcomes), max_s=600.0)
        assert b.service.outcomes[-1].ok
        unsigned.close()
    finally:
        b.close()


def test_command_from_a_disallowed_system_is_refused(tmp_path):
    b = bundle(tmp_path, service={"allowed_systems": [250]})
    try:
        after(b, 1.0, lambda now: b.ground_station.start(laps=1))
        after(b, 2.0, lambda now: b.ground_station.param_set("NF_LAPS", 9, mavlink.MAV_PARAM_TYPE_INT32))
        serve_until(b, lambda s: False, max_s=4.0)
        assert [m.result for _, m in b.ground_station.acks] == [mavlink.MAV_RESULT_DENIED]
        assert not b.service.outcomes and b.service.params.laps == 1
        assert any("refused" in t for _, _, t in b.ground_station.texts)
    finally:
        b.close()
