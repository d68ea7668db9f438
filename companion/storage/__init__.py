"""Storage: recording format v1 and its journal, calibration files, durable writes, staged command output."""
