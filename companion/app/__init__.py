"""The application: CLI, composition (rig, service runner), config loading, reports and plots."""
