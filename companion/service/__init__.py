"""The companion service: MAVLink link, commands, parameters, safety, alignment runs and heading injection."""
