"""A co-simulation system as data: components, connections, overrides and the time grid."""
from __future__ import annotations

from dataclasses import dataclass, field

from .errors import UsageError


@dataclass(frozen=True)
class Connection:
    src: str  # "instance.variable"
    dst: str

    @staticmethod
    def split(ref: str) -> tuple[str, str]:
        instance, sep, variable = ref.partition(".")
        if not sep or not instance or not variable:
            raise UsageError(f"{ref!r} is not of the form instance.variable")
        return instance, variable


@dataclass
class System:
    components: dict[str, str]  # instance -> FMU path
    connections: list[Connection]
    parameters: dict[str, object] = field(default_factory=dict)  # "instance.variable" -> value
    start_time: float = 0.0
    stop_time: float = 10.0
    step: float = 1e-3

    def override(self, start_time: float | None = None, stop_time: float | None = None, step: float | None = None,
                 parameters: dict | None = None) -> System:
        """Apply what is given (None keeps the system's own): the time grid, and ``parameters``
        added to the system's overrides; returns the system itself."""
        if start_time is not None:
            self.start_time = start_time
        if stop_time is not None:
            self.stop_time = stop_time
        if step is not None:
            self.step = step
        self.parameters.update(parameters or {})
        return self
