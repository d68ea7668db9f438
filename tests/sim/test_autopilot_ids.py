"""The simulated ArduPilot knows the messages of pymavlink's ardupilotmega dialect, read from its XML."""

from pymavlink.dialects.v20 import ardupilotmega

from sim.autopilot import ardupilot_message_ids


def test_the_ids_read_from_the_xml_are_those_of_the_generated_dialect():
    assert ardupilot_message_ids() == frozenset(ardupilotmega.mavlink_map)
