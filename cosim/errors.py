"""The master's exception hierarchy: every error says what, where and why."""


class CosimError(Exception):
    """Base of all errors this package raises on purpose; the CLI prints them on one line."""


class UsageError(CosimError):
    """A user-supplied value breaks a rule (a flag, a system description, an override)."""
