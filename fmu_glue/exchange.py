"""A slave with a model exchange interface beside its co-simulation one: its host's solver
integrates the states (cosim/runtime/shim/python_slave_exchange.inc calls the methods below, by
PythonFMU3's names, and finds the interface by ``get_continuous_state_derivatives``, which only
this class defines).  A subclass declares its states with ``continuous_state`` (outputs of its
own), gives their values (``_continuous_states``, ``_set_continuous_states``), their
derivatives at a time (``_state_derivatives``) and its time events (``_next_event``); the model
description then has ModelExchange, each derivative and ModelStructure's Derivatives
(fmu_glue.slave.Slave.to_xml)."""
from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Variability
from pythonfmu.enums import Fmi2Initial

from .slave import Slave, SlaveError


class Events:
    """What the event iteration's update answers (fmi2NewDiscreteStates, fmi3UpdateDiscreteStates),
    in PythonFMU3's words (its Fmi3UpdateDiscreteStatesResult), which the slave library reads."""

    __slots__ = (
        "discreteStatesNeedUpdate",
        "nextEventTime",
        "nextEventTimeDefined",
        "nominalContinuousStatesChanged",
        "terminateSimulation",
        "valuesOfContinuousStatesChanged",
    )

    def __init__(self, next_event_time: float | None = None, values_changed: bool = False):
        self.discreteStatesNeedUpdate = self.terminateSimulation = self.nominalContinuousStatesChanged = False
        self.valuesOfContinuousStatesChanged = values_changed
        self.nextEventTimeDefined = next_event_time is not None
        self.nextEventTime = 0.0 if next_event_time is None else next_event_time


class ModelExchange(Slave):
    """A Slave whose model a host may integrate itself."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0  # the independent variable, as the host sets it

    def continuous_state(self, name: str, description: str, unit: str | None, depends_on: tuple[str, ...]) -> None:
        """Make the output ``name`` a continuous state of the model exchange interface: its
        derivative ``der(name)`` (a local variable of ``unit``) depends on the states and inputs
        ``depends_on`` (ModelStructure/Derivatives).  The subclass gives the states' values
        (``_continuous_states``, ``_set_continuous_states``) and their derivatives
        (``_state_derivatives``); the order of the calls is the states' order."""
        state = next(vr for vr, _ in self._outputs if self.vars[vr].name == name)
        derivative = f"der({name})"
        vr = self._declare(derivative, 0.0, Fmi2Causality.local, description, unit, Fmi2Variability.continuous,
                           Fmi2Initial.calculated, getter=lambda: self._derivative(derivative)).value_reference
        self._states.append((state, vr, tuple(depends_on)))

    def _derivative(self, derivative: str) -> float:
        names = [self.vars[vr].name for _, vr, _ in self._states]
        return self.get_continuous_state_derivatives()[names.index(derivative)]

    def _continuous_states(self) -> list[float]:
        raise NotImplementedError

    def _set_continuous_states(self, values: list[float]) -> None:
        raise NotImplementedError

    def _state_derivatives(self, time: float) -> list[float]:
        """The states' derivatives at ``time`` (the states and inputs as they are)."""
        raise NotImplementedError

    def _next_event(self, time: float) -> tuple[float | None, bool]:
        """At an event at ``time``: (the next time event or None, whether the states' values changed)."""
        return None, False

    def set_time(self, time: float) -> None:
        self.time = time
        self.stale[0] = 1

    def get_continuous_states(self) -> list[float]:
        return self._values("fmi2GetContinuousStates", lambda _: self._continuous_states(), None)

    def set_continuous_states(self, values) -> None:
        return self._guarded("fmi2SetContinuousStates", self._set_continuous_states, list(values))

    def get_continuous_state_derivatives(self) -> list[float]:
        derivatives = self._values("fmi2GetDerivatives", lambda _: self._state_derivatives(self.time), None)
        if not all(map(math.isfinite, derivatives)):
            raise SlaveError(f"at t = {self.time:.9g} s: the derivatives {derivatives!r} are not finite (the state ran away)")
        return derivatives

    def update_discrete_states(self) -> Events:
        try:
            next_time, changed = self._next_event(self.time)
        except Exception as exc:
            raise SlaveError(self._described("fmi2NewDiscreteStates", exc)) from None
        self.stale[0] = 1
        return Events(next_time, changed)
