"""The project's exception hierarchy, built on Python's own exceptions."""


class SrbMpcError(Exception):
    """Base of every error raised by srbmpc_ros on purpose."""


class ConfigError(SrbMpcError, ValueError):
    """A configuration value (YAML file, parameter, constructor argument) is invalid."""


class SolverError(SrbMpcError, RuntimeError):
    """A QP or NLP could not be set up or solved."""


class MessageError(SrbMpcError, ValueError):
    """An incoming message is malformed or not finite."""


class HardwareError(SrbMpcError, RuntimeError):
    """A drive, bus or hardware interface failed."""


class HardwareTimeout(HardwareError, TimeoutError):
    """A drive or bus did not answer in time."""
