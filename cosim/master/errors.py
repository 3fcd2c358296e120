"""The master's exception hierarchy: every error says what, where and why."""


class CosimError(Exception):
    """Base of all errors this package raises on purpose; the CLI prints them on one line."""


class UsageError(CosimError):
    """A user-supplied value breaks a rule (a flag, a system description, an override)."""


class ConfigurationError(UsageError):
    """The system description does not fit the FMUs (unknown name, causality, type, unit)."""


class AlgebraicLoopError(ConfigurationError):
    """A cycle of direct feedthrough: the master refuses to iterate it silently."""


class FMUError(CosimError):
    """An FMU returned a status other than fmi2OK/fmi2Warning.  ``detail``: the reason on one
    line; ``logged``: the FMU's own message as it logged it (a Python traceback included), also
    shown under the exception's traceback as its note."""

    def __init__(self, instance: str, function: str, time: float, status: str, detail: str = "", logged: str = ""):
        tail = f": {detail}" if detail else ""
        super().__init__(f"instance {instance!r}: {function} returned {status} at t = {time:.9g} s{tail}")
        self.instance = instance
        self.function = function
        self.time = time
        self.status = status
        self.detail = detail
        self.logged = logged
        if logged and logged != detail and hasattr(self, "add_note"):  # Python 3.11 and newer
            self.add_note(f"{instance} logged:\n{logged}")
