"""Simulator: Earth, turntable, sensors and vehicle in virtual time, behind the procedure's ports."""
