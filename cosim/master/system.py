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
