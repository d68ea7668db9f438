"""MAVLink: our generated dialect, the link, the command codec and the message encoders the service and the simulator share."""
