<?xml version="1.0"?>
<!-- north-finder's MAVLink dialect: the ArduPilot set plus our start command, status message and state enum.
     Ids (checked against every dialect pymavlink 2.4.50 ships, see mavlink_defs/README.md):
     message 42910 NORTH_FINDER_STATUS, command 42910 MAV_CMD_NORTH_FINDER_START; COMMAND_CANCEL (80) with
     its upstream common.xml definition, because pymavlink's XML lacks it (dropped at generation time if a
     later pymavlink has it); command 42911 MAV_CMD_NORTH_FINDER_CANCEL. Routers drop messages they do not
     know (ArduPilot: an unknown CRC-extra), so NORTH_FINDER_STATUS and COMMAND_CANCEL reach dialect-aware
     clients on the same link only; the service also reports in NAMED_VALUE_FLOAT and STATUSTEXT. -->
<mavlink>
  <include>ardupilotmega.xml</include>
  <version>3</version>
  <dialect>0</dialect>
  <enums>
    <enum name="NORTH_FINDER_STATE">
      <description>What the north-finder service is doing.</description>
      <entry value="0" name="NORTH_FINDER_STATE_IDLE"><description>Waiting for a start command or for the vehicle to be still.</description></entry>
      <entry value="1" name="NORTH_FINDER_STATE_LEVELING"><description>Leveling the turntable.</description></entry>
      <entry value="2" name="NORTH_FINDER_STATE_ACQUIRING"><description>Rotating the gyro through the schedule and recording.</description></entry>
      <entry value="3" name="NORTH_FINDER_STATE_PAUSED"><description>Waiting: vehicle armed or moving, or the link to the autopilot is down.</description></entry>
      <entry value="4" name="NORTH_FINDER_STATE_INJECTING"><description>A heading is ready and is being streamed to the autopilot.</description></entry>
      <entry value="5" name="NORTH_FINDER_STATE_FAILED"><description>The last run failed (STATUSTEXT says why).</description></entry>
      <entry value="6" name="NORTH_FINDER_STATE_STAGE_UNKNOWN"><description>The yaw stage's position is unknown (a crash during a move, a slipped stage, never homed): nothing is injected and no run starts until it is homed (MAV_CMD_NORTH_FINDER_HOMED), except one that homes it with its switch first.</description></entry>
      <entry value="7" name="NORTH_FINDER_STATE_HOMING"><description>Homing the yaw stage with its home switch (a search move, then a fine approach to the switch's edge).</description></entry>
    </enum>
    <enum name="NORTH_FINDER_QUALITY">
      <description>The model check's verdict on the latest heading estimate (docs/reliability.md).</description>
      <entry value="0" name="NORTH_FINDER_QUALITY_NONE"><description>No estimate yet.</description></entry>
      <entry value="1" name="NORTH_FINDER_QUALITY_OK"><description>The data agree with the model: the heading and sigma may be used.</description></entry>
      <entry value="2" name="NORTH_FINDER_QUALITY_DEGRADED"><description>A check failed mildly: sigma is inflated by a stated factor (STATUSTEXT says why); injected only where the configuration allows it.</description></entry>
      <entry value="3" name="NORTH_FINDER_QUALITY_REJECTED"><description>The data contradict the model (wrong latitude, a vehicle that turned, a stuck gyro, ...): no heading; STATUSTEXT says why.</description></entry>
    </enum>
    <enum name="MAV_CMD">
      <entry value="42910" name="MAV_CMD_NORTH_FINDER_START" hasLocation="false" isDestination="false">
        <description>Start a north-finding run on the north-finder companion (component 191). Answered with COMMAND_ACK MAV_RESULT_IN_PROGRESS (progress 0-100: the fraction of the expected time to the target sigma) during the run, then ACCEPTED (result_param2 = heading in centidegrees) or FAILED/DENIED/CANCELLED with a STATUSTEXT saying why; cancel with MAV_CMD_NORTH_FINDER_CANCEL (or COMMAND_CANCEL where it arrives). 0 in a parameter means "the configured value".</description>
        <param index="1" label="Laps" minValue="0" maxValue="1000" increment="1">Most laps to record (0: configured).</param>
        <param index="2" label="Target sigma" units="deg" minValue="0" maxValue="90">Stop once the reported 1-sigma heading uncertainty is below this (0: configured).</param>
        <param index="3" label="Method" minValue="0" maxValue="2" increment="1">0: configured, 1: kalman (ours), 2: paper.</param>
        <param index="4" label="Time limit" units="s" minValue="0" maxValue="86400">Most acquisition time (0: configured).</param>
        <param index="5">Reserved (0).</param>
        <param index="6">Reserved (0).</param>
        <param index="7">Reserved (0).</param>
      </entry>
      <entry value="42911" name="MAV_CMD_NORTH_FINDER_CANCEL" hasLocation="false" isDestination="false">
        <description>Cancel the north-finding run in progress on the north-finder companion (component 191), as a COMMAND_LONG so that it crosses every MAVLink router (ArduPilot drops COMMAND_CANCEL, which its dialect lacks). Answered with COMMAND_ACK ACCEPTED (and the run's start command with CANCELLED) or FAILED when no run is in progress.</description>
        <param index="1">Reserved (0).</param>
        <param index="2">Reserved (0).</param>
        <param index="3">Reserved (0).</param>
        <param index="4">Reserved (0).</param>
        <param index="5">Reserved (0).</param>
        <param index="6">Reserved (0).</param>
        <param index="7">Reserved (0).</param>
      </entry>
      <entry value="42912" name="MAV_CMD_NORTH_FINDER_HOMED" hasLocation="false" isDestination="false">
        <description>Home the turntable's yaw stage: the operator confirms that it sits at its mark (param1 = 1, homing without a home switch), or asks for the home switch's search move (param1 = 2; COMMAND_ACK IN_PROGRESS, then ACCEPTED, FAILED or CANCELLED; refused while the vehicle is armed). Answered with COMMAND_ACK ACCEPTED, TEMPORARILY_REJECTED during a run, DENIED for other parameters or param1 = 2 without a switch.</description>
        <param index="1" label="How" minValue="1" maxValue="2" increment="1">1: the yaw stage is at its mark; 2: home it with its switch.</param>
        <param index="2">Reserved (0).</param>
        <param index="3">Reserved (0).</param>
        <param index="4">Reserved (0).</param>
        <param index="5">Reserved (0).</param>
        <param index="6">Reserved (0).</param>
        <param index="7">Reserved (0).</param>
      </entry>
      <entry value="620" name="MAV_CMD_EXTERNAL_ATTITUDE_ESTIMATE" hasLocation="false" isDestination="false">
        <!-- borrowed: PX4's (upstream common.xml); not in pymavlink 2.4.50's XML, dropped at generation time if a later pymavlink has it -->
        <description>An external estimate of the vehicle's attitude; north-finder sends the heading only (NaN: not estimated).</description>
        <param index="1">Roll (NaN).</param>
        <param index="2">Pitch (NaN).</param>
        <param index="3" units="deg">Heading, clockwise from true north.</param>
        <param index="4">NaN.</param>
        <param index="5">NaN.</param>
        <param index="6">NaN.</param>
        <param index="7" units="deg">Heading accuracy (1 sigma).</param>
      </entry>
    </enum>
    <enum name="MAV_RESULT">
      <entry value="6" name="MAV_RESULT_CANCELLED">
        <!-- borrowed: upstream common.xml; not in pymavlink 2.4.50's XML, dropped at generation time if a later pymavlink has it -->
        <description>Command has been cancelled (as a result of receiving a COMMAND_CANCEL message).</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="80" name="COMMAND_CANCEL">
      <wip/>
      <description>Cancel a long running command. The target system should respond with a COMMAND_ACK to the original command with result=MAV_RESULT_CANCELLED if the long running process was cancelled. If it has already completed, the cancel action can be ignored. The cancel action can be retried until some sort of acknowledgement to the original command has been received. The command microservice is documented at https://mavlink.io/en/services/command.html</description>
      <field type="uint8_t" name="target_system">System executing long running command. Should not be broadcast (0).</field>
      <field type="uint8_t" name="target_component">Component executing long running command.</field>
      <field type="uint16_t" name="command" enum="MAV_CMD">Command ID (of command to cancel).</field>
    </message>
    <message id="42910" name="NORTH_FINDER_STATUS">
      <description>State of the north-finder service, sent at 1 Hz.</description>
      <field type="uint32_t" name="uptime_ms" units="ms">Time since the service started.</field>
      <field type="uint8_t" name="state" enum="NORTH_FINDER_STATE">What the service is doing.</field>
      <field type="uint8_t" name="progress" units="%">Progress of the run, 0-100.</field>
      <field type="uint16_t" name="laps_done">Laps recorded in this run.</field>
      <field type="float" name="heading" units="deg">True heading of the vehicle x axis, [0, 360); NaN if none yet.</field>
      <field type="float" name="sigma" units="deg">1-sigma uncertainty of heading; NaN if none.</field>
      <field type="float" name="roll" units="deg">Turntable roll after leveling; NaN before.</field>
      <field type="float" name="pitch" units="deg">Turntable pitch after leveling; NaN before.</field>
      <field type="float" name="temperature" units="degC">Gyro temperature; NaN if unknown.</field>
      <extensions/>
      <field type="uint8_t" name="quality" enum="NORTH_FINDER_QUALITY">The model check's verdict on the latest estimate (of this run while it lasts).</field>
    </message>
  </messages>
</mavlink>
