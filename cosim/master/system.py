"""A co-simulation system as data: components, connections, overrides and the time grid."""
from __future__ import annotations

import dataclasses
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
    algorithm: str | None = None  # the master algorithm it was made for (its SSP says so); None: ordered Jacobi
    interfaces: dict[str, str] = field(default_factory=dict)  # instance (or "*", every one) -> "cs" or "me"; else cs where offered
    solvers: dict[str, str] = field(default_factory=dict)  # instance (or "*") -> a model exchange solver's spec; else cvode

    def interface_of(self, instance: str) -> str | None:
        """The interface asked of ``instance`` ("cs", "me"), or None (co-simulation where offered)."""
        return self.interfaces.get(instance, self.interfaces.get("*"))

    def solver_of(self, instance: str) -> str | None:
        """The solver asked of ``instance`` where it runs as model exchange, or None (the default)."""
        return self.solvers.get(instance, self.solvers.get("*"))

    def copy(self, **changes) -> System:
        """A new System with ``changes`` (any of the fields), holding dicts and a list of its own,
        so that nothing done to the copy reaches this one."""
        own = {"components": dict(self.components), "connections": list(self.connections), "parameters": dict(self.parameters),
               "interfaces": dict(self.interfaces), "solvers": dict(self.solvers)}
        return dataclasses.replace(self, **{**own, **changes})

    def override(self, start_time: float | None = None, stop_time: float | None = None, step: float | None = None,
                 parameters: dict | None = None) -> System:
        """A copy with what is given (None keeps the system's own): the time grid, and
        ``parameters`` added to the system's overrides; this system is left as it is."""
        grid = {name: value for name, value in (("start_time", start_time), ("stop_time", stop_time), ("step", step)) if value is not None}
        return self.copy(**grid, parameters={**self.parameters, **(parameters or {})})
