"""The base slave: a table of variables, honest XML, complete state save/restore.

What pythonfmu 0.7 leaves out and this adds: units with UnitDefinitions, a description on
every variable, ModelStructure with the true output dependencies and the InitialUnknowns,
a DefaultExperiment, and an FMU state that includes the internal (unregistered) state.

Status mapping of pythonfmu's binary (measured): a Python exception in any call becomes
fmi2Fatal; ``do_step`` returning False becomes fmi2Discard.  So a bad parameter found in
``exit_initialization_mode`` is logged at error level and then raised (the host sees
fmi2Fatal with our message in its log), and a non-finite input found in ``do_step`` is
logged at error level and the step is refused with fmi2Discard, leaving the instance usable.
"""
from __future__ import annotations

import copy
import math
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .units import unit_definitions

KINDS = {float: Real, int: Integer, bool: Boolean}


class SlaveError(Exception):
    """Raised after logging, so that pythonfmu's binary stops the call."""


class Slave(Fmi2Slave):
    """Subclasses declare variables in __init__ and implement ``_internal_state``,
    ``_restore_internal``, ``exit_initialization_mode`` and ``do_step``."""

    author = "apidsm-cosim"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values: dict = {}
        self._units: dict[int, str] = {}
        self._dependencies: dict[str, tuple[str, ...]] = {}
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    # -- declaring variables ------------------------------------------------------------
    def _declare(self, name, start, causality, description, unit=None, variability=None, initial=None, getter=None, setter=None):
        kind = KINDS[type(start)]
        self.values[name] = start
        if getter is None:
            getter = lambda: self.values[name]  # noqa: E731
        if setter is None and causality in (Fmi2Causality.parameter, Fmi2Causality.input):
            setter = lambda v: self.values.__setitem__(name, v)  # noqa: E731
        var = kind(name, causality=causality, description=description, variability=variability,
                   initial=initial, getter=getter, setter=setter)
        self.register_variable(var, nested=False)
        if unit:
            self._units[var.value_reference] = unit
        return var

    def parameter(self, name: str, default, description: str, unit: str | None = None):
        self._declare(name, default, Fmi2Causality.parameter, description, unit, Fmi2Variability.fixed, Fmi2Initial.exact)

    def input(self, name: str, start: float, description: str, unit: str | None = None):
        def set_input(v, name=name):
            self.values[name] = v
            self._inputs_changed()

        self._declare(name, float(start), Fmi2Causality.input, description, unit, Fmi2Variability.continuous, setter=set_input)

    def output(self, name: str, getter, description: str, unit: str | None = None, depends_on: tuple[str, ...] = ()):
        self._declare(name, 0.0, Fmi2Causality.output, description, unit, Fmi2Variability.continuous,
                      Fmi2Initial.calculated, getter=getter)
        self._dependencies[name] = tuple(depends_on)

    def _inputs_changed(self) -> None:
        """Called when an input is set; slaves with direct feedthrough drop cached outputs."""

    # -- errors ---------------------------------------------------------------------------
    def fail(self, message: str) -> SlaveError:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)
        return SlaveError(message)

    def refuse_step(self, current_time: float, message: str) -> bool:
        self.log(f"{self.instance_name}: at t = {current_time:.9g} s: {message}", Fmi2Status.error)
        return False

    def non_finite_inputs(self, names) -> list[str]:
        return [f"{n} = {self.values[n]!r}" for n in names if not math.isfinite(self.values[n])]

    # -- model description ----------------------------------------------------------------
    def to_xml(self, model_options=dict()) -> Element:
        root = super().to_xml(model_options)
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        for vr, unit in self._units.items():
            node = root.find(f"ModelVariables/ScalarVariable[@valueReference='{vr}']")
            node[0].set("unit", unit)
        if self._units:
            root.insert(1, unit_definitions(set(self._units.values())))
        root.remove(root.find("ModelStructure"))
        structure = SubElement(root, "ModelStructure")
        outputs = SubElement(structure, "Outputs")
        initial = SubElement(structure, "InitialUnknowns")
        for name, deps in self._dependencies.items():
            SubElement(outputs, "Unknown", index=str(index[name]),
                       dependencies=" ".join(str(index[d]) for d in deps))
            SubElement(initial, "Unknown", index=str(index[name]))
        return root

    # -- FMU state --------------------------------------------------------------------------
    def _internal_state(self) -> dict:
        raise NotImplementedError

    def _restore_internal(self, state: dict) -> None:
        raise NotImplementedError

    def _get_fmu_state(self) -> dict:
        return {"values": dict(self.values), "internal": copy.deepcopy(self._internal_state())}

    def _set_fmu_state(self, state: dict) -> None:
        self.values = dict(state["values"])
        self._restore_internal(copy.deepcopy(state["internal"]))
        self._inputs_changed()
