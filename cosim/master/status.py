"""The status an FMI function returns, in both standards' words."""
from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """fmi2Status and fmi3Status (the same numbers): what an FMI function returned."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5  # FMI 2.0 only

    @property
    def label(self) -> str:
        """The FMI 2.0 name: "fmi2OK", "fmi2Discard", ..."""
        return self.label_in(2)

    def label_in(self, version: int) -> str:
        """The standard's name in FMI ``version``: "fmi3Discard", ..."""
        return f"fmi{version}{'OK' if self is Status.OK else self.name.capitalize()}"
