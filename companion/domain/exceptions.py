"""The errors the service raises on bad input; each message names what is wrong and where."""


class NorthFinderError(Exception):
    """Base of every error this package raises deliberately."""


class ConfigError(NorthFinderError):
    """A configuration file or key is missing, malformed or out of range (message names file and key)."""


class AlreadyRunning(NorthFinderError):
    """Another north-finder holds the recordings directory or the rig (message names the process)."""


class RecordingFormatError(NorthFinderError):
    """A recording does not follow format v1 (message names file, line and column where known)."""


class OutputError(NorthFinderError):
    """A file or directory could not be created or written (read-only, full, missing); names the path."""


class MethodInputError(NorthFinderError):
    """An estimation method was given data it cannot use (e.g. a schedule it does not support)."""


class TurntableError(NorthFinderError):
    """The turntable could not do what was asked (leveling failed, step limit reached, ...)."""


class StageSlipped(TurntableError):
    """A lap's closure or lap-start tilt check failed: a stage lost steps, so its position is unknown."""


class SensorError(NorthFinderError):
    """A sensor did not answer, answered with the wrong identity, or gave an impossible reading.

    The message names the device, bus and address (or chip select) and the value read. During a run a
    SensorError fails the current position only (recorded as missing with this message as the reason).
    """


class SensorIOError(SensorError):
    """Bus I/O kept failing (OSError) after the bounded retries."""


class SensorIdentityError(SensorError):
    """The device at the configured bus/address reports an unexpected id."""


class SensorReadingError(SensorError):
    """A reading is out of range or stuck: the device answers, but not with a measurement."""


class RunAborted(NorthFinderError):
    """The run was stopped on purpose: cancelled, the vehicle armed or moved, the link lost too long."""


class ServiceStopping(RunAborted):
    """The service was asked to stop (SIGTERM, Ctrl-C): the run stops at the next safe point (between two
    stepper chunks or dwell chunks), so the stages' position stays known and the run can resume."""


class DwellDisturbed(NorthFinderError):
    """The vehicle moved during a dwell: the position must be measured again."""
