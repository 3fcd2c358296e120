"""The base slave: a table of variables, honest XML, complete state save/restore.

What pythonfmu 0.7 leaves out and this adds: units with UnitDefinitions, a description on
every variable, ModelStructure with the true output dependencies and the InitialUnknowns,
a DefaultExperiment, and an FMU state that includes the internal (unregistered) state.

Errors never cross into pythonfmu's binary.  pythonfmu 0.7 answers a Python exception with
fmi2Fatal after releasing the Python slave, and a host that then frees the instance (as most
do) corrupts its own interpreter (measured: a segfault at the next garbage collection).  So
every entry point pythonfmu calls is guarded: a problem (a SlaveError for bad input, or any other
exception, reported as an internal error) is logged with status fmi2Error naming the variable,
the value and the rule; the call returns normally; and the instance stays in error: every later
``fmi2DoStep`` is refused (fmi2Discard, with the first error repeated) until ``fmi2Reset`` or a
restore of a state saved before the error.  The status shim that `cosim build` wraps around
pythonfmu's library (cosim/shim/status_shim.c) turns the logged error into the fmi2Error return
status of the very call that failed.  A bad parameter is found in ``fmi2ExitInitializationMode``,
a non-finite input in the set call itself (so no output is ever computed from it).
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


FAILED = object()  # what a guarded call returns when it failed


class SlaveError(Exception):
    """Bad input or an impossible state: the message names the variable, the value and the rule.
    Raised inside the slave; the guard of the FMI entry point logs it and stops the call."""


class Slave(Fmi2Slave):
    """Subclasses declare variables in __init__ and implement ``_internal_state``,
    ``_restore_internal``, ``_step`` and, where needed, ``_setup`` and ``_initialize``;
    pythonfmu's own entry points stay here, guarded."""

    author = "apidsm-cosim"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values: dict = {}
        self._units: dict[int, str] = {}
        self._dependencies: dict[str, tuple[str, ...]] = {}
        self._initial_dependencies: dict[str, tuple[str, ...] | None] = {}
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)
        self._error: str | None = None  # the first error; the instance refuses to step while set
        self.initializing = True  # until fmi2ExitInitializationMode: outputs follow the parameters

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
            if not math.isfinite(v):
                raise SlaveError(f"input {name} = {v!r} violates the rule: must be finite")
            self.values[name] = v
            self._inputs_changed()

        self._declare(name, float(start), Fmi2Causality.input, description, unit, Fmi2Variability.continuous, setter=set_input)

    def output(self, name: str, getter, description: str, unit: str | None = None, depends_on: tuple[str, ...] = (),
               initial_depends_on: tuple[str, ...] | None = None):
        """An output that depends on the inputs ``depends_on`` at the same instant; in
        initialization mode on ``initial_depends_on`` (None: those inputs and every parameter)."""
        self._declare(name, 0.0, Fmi2Causality.output, description, unit, Fmi2Variability.continuous,
                      Fmi2Initial.calculated, getter=getter)
        self._dependencies[name] = tuple(depends_on)
        self._initial_dependencies[name] = None if initial_depends_on is None else tuple(initial_depends_on)

    def _inputs_changed(self) -> None:
        """Called when an input is set; slaves with direct feedthrough drop cached outputs."""

    # -- the entry points pythonfmu calls, guarded -------------------------------------------
    def _record_error(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)
        if self._error is None:
            self._error = message

    def _guarded(self, function: str, call, *args):
        try:
            return call(*args)
        except SlaveError as exc:
            self._record_error(str(exc))
        except Exception as exc:  # a bug of ours: report it, never hand it to pythonfmu's binary
            self._record_error(f"internal error in {function}: {type(exc).__name__}: {exc}")
        return FAILED

    def _setup(self, start_time: float) -> None:
        """Called by fmi2SetupExperiment."""

    def _initialize(self) -> None:
        """Called by fmi2ExitInitializationMode: check the parameters, build the model."""

    def _step(self, current_time: float, step_size: float) -> None:
        raise NotImplementedError

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._guarded("fmi2SetupExperiment", self._setup, start_time)

    def exit_initialization_mode(self):
        self._guarded("fmi2ExitInitializationMode", self._initialize)
        self.initializing = False

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._error is not None:
            self.log(f"{self.instance_name}: at t = {current_time:.9g} s: step refused, the instance is in error "
                     f"since: {self._error} (call fmi2Reset, or restore a state saved before the error)", Fmi2Status.error)
            return False
        return self._guarded("fmi2DoStep", self._step, current_time, step_size) is not FAILED

    def get_real(self, vrs):
        values = self._guarded("fmi2GetReal", super().get_real, vrs)
        return [math.nan] * len(vrs) if values is FAILED else values

    def get_integer(self, vrs):
        values = self._guarded("fmi2GetInteger", super().get_integer, vrs)
        return [0] * len(vrs) if values is FAILED else values

    def get_boolean(self, vrs):
        values = self._guarded("fmi2GetBoolean", super().get_boolean, vrs)
        return [False] * len(vrs) if values is FAILED else values

    def get_string(self, vrs):
        values = self._guarded("fmi2GetString", super().get_string, vrs)
        return [""] * len(vrs) if values is FAILED else values

    def set_real(self, vrs, values):
        self._guarded("fmi2SetReal", super().set_real, vrs, values)

    def set_integer(self, vrs, values):
        self._guarded("fmi2SetInteger", super().set_integer, vrs, values)

    def set_boolean(self, vrs, values):
        self._guarded("fmi2SetBoolean", super().set_boolean, vrs, values)

    def set_string(self, vrs, values):
        self._guarded("fmi2SetString", super().set_string, vrs, values)

    # -- model description ----------------------------------------------------------------
    def to_xml(self, model_options=dict()) -> Element:
        root = super().to_xml(model_options)
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        for vr, unit in self._units.items():
            node = root.find(f"ModelVariables/ScalarVariable[@valueReference='{vr}']")
            node[0].set("unit", unit)
        for node in root.findall("ModelVariables/ScalarVariable"):
            value = self.values.get(node.get("name"))
            if isinstance(value, float) and node[0].get("start") is not None:
                node[0].set("start", repr(value))  # exact; pythonfmu writes 16 digits (5/3 -> ...667)
        if self._units:
            root.insert(1, unit_definitions(set(self._units.values())))
        root.remove(root.find("ModelStructure"))
        structure = SubElement(root, "ModelStructure")
        outputs = SubElement(structure, "Outputs")
        initial = SubElement(structure, "InitialUnknowns")
        parameters = [v.name for v in self.vars.values() if v.causality == Fmi2Causality.parameter]
        for name, deps in self._dependencies.items():
            SubElement(outputs, "Unknown", index=str(index[name]),
                       dependencies=" ".join(str(index[d]) for d in deps))
            # Written out: without the attribute FMI 2.0 reads "depends on every input", and
            # tools then see an algebraic loop at initialization (OMSimulator did).
            initial_deps = self._initial_dependencies[name]
            if initial_deps is None:
                initial_deps = (*deps, *parameters)
            SubElement(initial, "Unknown", index=str(index[name]),
                       dependencies=" ".join(str(index[d]) for d in sorted(set(initial_deps), key=index.get)))
        return root

    # -- FMU state --------------------------------------------------------------------------
    def _internal_state(self) -> dict:
        raise NotImplementedError

    def _restore_internal(self, state: dict) -> None:
        raise NotImplementedError

    def _get_fmu_state(self) -> dict:
        return {"values": dict(self.values), "internal": copy.deepcopy(self._internal_state()), "error": self._error}

    def _set_fmu_state(self, state: dict) -> None:
        def restore():
            values, internal, error = dict(state["values"]), copy.deepcopy(state["internal"]), state["error"]
            self.values = values
            self._restore_internal(internal)
            self._error = error
            self._inputs_changed()

        self._guarded("fmi2SetFMUstate", restore)


class Stateless(Slave):
    """A slave whose outputs are functions of its inputs and parameters alone: nothing to step,
    nothing to save."""

    def _step(self, current_time: float, step_size: float) -> None:
        pass

    def _internal_state(self) -> dict:
        return {}

    def _restore_internal(self, state: dict) -> None:
        pass
