"""The base slave: a table of variables, honest XML, complete state save/restore.

What pythonfmu 0.7 leaves out and this adds: units with UnitDefinitions, a description on
every variable, ModelStructure with the true output dependencies and the InitialUnknowns,
a DefaultExperiment, and an FMU state that includes the internal (unregistered) state.

Errors never become fmi2Fatal.  pythonfmu 0.7's library answers a Python exception with
fmi2Fatal after releasing the Python slave, and a host that then frees the instance (as most do)
corrupts its own interpreter (measured: a segfault at the next garbage collection).  So every
entry point is guarded: a problem (a SlaveError for bad input, or any other exception, reported
as an internal error) is logged with status fmi2Error naming the variable, the value and the
rule; the call answers ``Fmi2Status.error``, which the slave library `cosim build` puts in the
FMU (cosim/runtime/shim/python_slave.c, behind the fronts fmi2_front.c and fmi3_front.c)
returns as the call's status (pythonfmu's rule: a call's status is what the method answers, not
what it logged); and the instance stays in error: every later ``fmi2DoStep`` is refused
(fmi2Error, with the first error repeated; a false answer, fmi2Discard, to pythonfmu's own
library) until ``fmi2Reset`` or a restore of a state saved before the error.  A read cannot answer a status beside its values, so a failed read raises
(fmi2Error with the message; the slave library then holds the instance in error).  A bad
parameter is found in ``fmi2ExitInitializationMode``, a non-finite input in the set call itself
(so no output is ever computed from it).

Where the values live.  Parameters are in ``values`` (by name).  Every other variable's value is
in ``reals`` (by value reference; only Real inputs and outputs are used), and the byte
``stale[0]`` says the outputs there must be recomputed (``_refresh``) before they are read:
setting an input, a parameter or restoring sets it, and ``_step`` sets it when the outputs
change with the step (or writes them itself: ``_publish``-style).  Our slave library
(cosim/runtime/shim/python_slave.c) swaps in memory of its own for both (``_fmi_attach``), so that it
sets finite inputs and reads fresh outputs without entering Python; the methods below keep the
same rules where another library runs the slave (pythonfmu's own, as `pythonfmu build` makes it).
"""
from __future__ import annotations

import copy
import json
import math
from array import array
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .units import unit_definitions

KINDS = {float: Real, int: Integer, bool: Boolean}
SLOW, INPUT, INPUT_NO_FEEDTHROUGH, OUTPUT = 0, 1, 2, 3  # what a value reference is to python_slave.c


SHARED_WITH_CO_SIMULATION = ("modelIdentifier", "needsExecutionTool", "canBeInstantiatedOnlyOncePerProcess",
                             "canNotUseMemoryManagementFunctions", "canGetAndSetFMUstate", "canSerializeFMUstate")
"""What FMI 2.0's ModelExchange element has of CoSimulation's attributes."""


def insert_model_exchange(root: Element, completed_step_needed: bool) -> None:
    """FMI 2.0's ModelExchange into the description ``root``, before its CoSimulation and with what
    it shares of it (the same model identifier: the same library serves both): our FMUs' and a
    user's model's (cosim/toolchain/exchange.py)."""
    cs = root.find("CoSimulation")
    attributes = {key: cs.get(key) for key in SHARED_WITH_CO_SIMULATION if cs.get(key) is not None}
    attributes["completedIntegratorStepNotNeeded"] = "false" if completed_step_needed else "true"
    exchange = Element("ModelExchange", attributes)
    exchange.tail = cs.tail
    root.insert(list(root).index(cs), exchange)


class Refused:
    """A step refused with an error: false, so pythonfmu's own library refuses the step
    (fmi2Discard), and its ``status`` fmi2Error, which ours returns (python_slave.c reads a
    result's ``status``)."""

    __slots__ = ()
    status = Fmi2Status.error

    def __bool__(self) -> bool:
        return False


REFUSED = Refused()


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
        self.values: dict = {}  # parameters, by name
        self.reals = array("d")  # inputs and outputs, by value reference
        self.stale = bytearray(b"\x01")  # [0]: the outputs in reals must be recomputed
        self._inputs: dict[str, int] = {}  # name -> value reference
        self._outputs: list[tuple[int, object]] = []  # (value reference, compute)
        self._units: dict[int, str] = {}
        self._bounds: dict[int, dict[str, str]] = {}  # value reference -> {"min": ..., "max": ...}
        self._dependencies: dict[str, tuple[str, ...]] = {}
        self._initial_dependencies: dict[str, tuple[str, ...] | None] = {}
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)
        self._error: str | None = None  # the first error; the instance refuses to step while set
        self.initializing = True  # until fmi2ExitInitializationMode: outputs follow the parameters
        self._states: list[tuple[int, int, tuple[str, ...]]] = []  # model exchange (fmu_glue.exchange): (state vr, derivative vr, its dependencies)

    # -- declaring variables ------------------------------------------------------------
    def _declare(self, name, start, causality, description, unit=None, variability=None, initial=None, getter=None, setter=None):
        kind = KINDS[type(start)]
        var = kind(name, causality=causality, description=description, variability=variability,
                   initial=initial, getter=getter, setter=setter)
        self.register_variable(var, nested=False)
        self.reals.append(0.0)
        assert len(self.reals) == var.value_reference + 1, "every variable of a Slave is declared through it"
        if unit:
            self._units[var.value_reference] = unit
        return var

    def parameter(self, name: str, default, description: str, unit: str | None = None, minimum=None, maximum=None):
        """A fixed parameter; ``minimum``/``maximum`` become FMI's (inclusive) min and max."""
        def set_parameter(v):
            self.values[name] = v
            self.stale[0] = 1

        self.values[name] = default
        vr = self._declare(name, default, Fmi2Causality.parameter, description, unit, Fmi2Variability.fixed,
                           Fmi2Initial.exact, getter=lambda: self.values[name], setter=set_parameter).value_reference
        bounds = {"min": minimum, "max": maximum}
        if any(b is not None for b in bounds.values()):
            self._bounds[vr] = {k: repr(type(default)(b)) for k, b in bounds.items() if b is not None}

    def parameter_of(self, variable) -> None:
        """The parameter described by an fmu_src.fields.Variable: its unit, description and the
        closed bounds of its domain."""
        self.parameter(variable.name, variable.default, variable.description, variable.unit,
                       variable.domain.minimum, variable.domain.maximum)

    def input(self, name: str, start: float, description: str, unit: str | None = None):
        def set_input(v):
            if not math.isfinite(v):
                raise SlaveError(f"input {name} = {v!r} violates the rule: must be finite")
            self.reals[vr] = v
            self.stale[0] = 1

        vr = self._declare(name, float(start), Fmi2Causality.input, description, unit, Fmi2Variability.continuous,
                           getter=lambda: self.reals[vr], setter=set_input).value_reference
        self.reals[vr] = float(start)
        self._inputs[name] = vr

    def output(self, name: str, compute, description: str, unit: str | None = None, depends_on: tuple[str, ...] = (),
               initial_depends_on: tuple[str, ...] | None = None):
        """An output computed by ``compute()`` at a refresh (None: the subclass's ``_refresh``
        computes it) that depends on the inputs ``depends_on`` at the same instant; in
        initialization mode on ``initial_depends_on`` (None: those inputs and every parameter)."""
        vr = self._declare(name, 0.0, Fmi2Causality.output, description, unit, Fmi2Variability.continuous,
                           Fmi2Initial.calculated, getter=lambda: self._read(vr)).value_reference
        self._outputs.append((vr, compute))
        self._dependencies[name] = tuple(depends_on)
        self._initial_dependencies[name] = None if initial_depends_on is None else tuple(initial_depends_on)

    def value(self, name: str):
        """The current value of a parameter or an input, by name."""
        vr = self._inputs.get(name)
        return self.values[name] if vr is None else self.reals[vr]

    def _read(self, vr: int) -> float:
        if self.stale[0]:
            self._refresh()
        return self.reals[vr]

    def _refresh(self) -> None:
        """Recompute every output into ``reals``.  Subclasses with a cheaper way (one law
        evaluation for all outputs) override it; it must clear ``stale[0]``."""
        reals = self.reals
        for vr, compute in self._outputs:
            reals[vr] = compute()
        self.stale[0] = 0

    # -- the fast path of our Linux library (python_slave.c) ----------------------------------
    def _fmi_layout(self) -> bytes:
        """What each value reference is: a Real input (that outputs depend on, or not), a Real
        output, or something the library leaves to the methods below."""
        feedthrough = any(self._dependencies.values())
        kinds = bytearray(len(self.reals))
        for vr, var in self.vars.items():
            if isinstance(var, Real) and var.causality == Fmi2Causality.input:
                kinds[vr] = INPUT if feedthrough else INPUT_NO_FEEDTHROUGH
            elif isinstance(var, Real) and var.causality == Fmi2Causality.output:
                kinds[vr] = OUTPUT
        return bytes(kinds)

    def _fmi_attach(self, reals: memoryview, stale: memoryview) -> None:
        """Keep inputs, outputs and the stale flag in the library's memory from now on."""
        reals = reals.cast("d")
        reals[:] = self.reals
        stale[0] = self.stale[0]
        self.reals, self.stale = reals, stale

    def _fmi_detach(self) -> None:
        """The library's memory is about to go: keep copies."""
        self.reals, self.stale = array("d", self.reals), bytearray(self.stale)

    def _fmi_refresh(self):
        try:  # _guarded, written out: this is the hot path
            self._refresh()
        except Exception as exc:
            self._report("fmi2GetReal", exc)
            for vr, _ in self._outputs:
                self.reals[vr] = math.nan
            self.stale[0] = 0
            return Fmi2Status.error
        return None

    # -- the entry points pythonfmu calls, guarded -------------------------------------------
    def _record_error(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)
        if self._error is None:
            self._error = message

    def _guarded(self, function: str, call, *args):
        """``call(*args)``; a failure reported, and answered as fmi2Error."""
        try:
            call(*args)
        except Exception as exc:
            self._report(function, exc)
            return Fmi2Status.error
        return None

    def _values(self, function: str, call, vrs):
        """The values ``call(vrs)`` reads; a failure raised as a SlaveError saying what it was."""
        try:
            return call(vrs)
        except Exception as exc:
            raise SlaveError(self._described(function, exc)) from None

    @staticmethod
    def _described(function: str, exc: Exception) -> str:
        """A SlaveError is bad input, and so is an arithmetic overflow (finite values far beyond
        any physical range, 1e300 m links and the like); anything else is a bug of ours."""
        if isinstance(exc, SlaveError):
            return str(exc)
        if isinstance(exc, OverflowError):
            return (f"{function}: the model's arithmetic overflowed ({exc}): a parameter or input lies far outside "
                    "any physical range")
        return f"internal error in {function}: {type(exc).__name__}: {exc}"

    def _report(self, function: str, exc: Exception) -> None:
        """The failure logged, never handed to the library that called us."""
        self._record_error(self._described(function, exc))

    def _setup(self, start_time: float) -> None:
        """Called by fmi2SetupExperiment."""

    def _initialize(self) -> None:
        """Called by fmi2ExitInitializationMode: check the parameters, build the model."""

    def _step(self, current_time: float, step_size: float) -> None:
        """Advance over the step; set ``stale[0]`` if the outputs changed (or write them)."""
        raise NotImplementedError

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        status = self._guarded("fmi2SetupExperiment", self._setup, start_time)
        self.stale[0] = 1
        return status

    def exit_initialization_mode(self):
        status = self._guarded("fmi2ExitInitializationMode", self._initialize)
        self.initializing = False
        self.stale[0] = 1
        return status

    def do_step(self, current_time: float, step_size: float):
        if self._error is not None:
            self.log(f"{self.instance_name}: at t = {current_time:.9g} s: step refused, the instance is in error "
                     f"since: {self._error} (call fmi2Reset, or restore a state saved before the error)", Fmi2Status.error)
            return REFUSED
        try:  # _guarded, written out: this is the hot path
            self._step(current_time, step_size)
            return True
        except Exception as exc:
            self._report("fmi2DoStep", exc)
            return REFUSED

    def get_real(self, vrs):
        return self._values("fmi2GetReal", super().get_real, vrs)

    def get_integer(self, vrs):
        return self._values("fmi2GetInteger", super().get_integer, vrs)

    def get_boolean(self, vrs):
        return self._values("fmi2GetBoolean", super().get_boolean, vrs)

    def get_string(self, vrs):
        return self._values("fmi2GetString", super().get_string, vrs)

    def set_real(self, vrs, values):
        return self._guarded("fmi2SetReal", super().set_real, vrs, values)

    def set_integer(self, vrs, values):
        return self._guarded("fmi2SetInteger", super().set_integer, vrs, values)

    def set_boolean(self, vrs, values):
        return self._guarded("fmi2SetBoolean", super().set_boolean, vrs, values)

    def set_string(self, vrs, values):
        return self._guarded("fmi2SetString", super().set_string, vrs, values)

    # -- model description ----------------------------------------------------------------
    def to_xml(self, model_options=None) -> Element:
        root = super().to_xml(model_options or {})
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        for vr, unit in self._units.items():
            node = root.find(f"ModelVariables/ScalarVariable[@valueReference='{vr}']")
            node[0].set("unit", unit)
        for vr, bounds in self._bounds.items():
            node = root.find(f"ModelVariables/ScalarVariable[@valueReference='{vr}']")
            for key, value in bounds.items():
                node[0].set(key, value)
        for node in root.findall("ModelVariables/ScalarVariable"):
            value = self.value(node.get("name")) if node.get("name") in self.values or node.get("name") in self._inputs else None
            if isinstance(value, float) and node[0].get("start") is not None:
                node[0].set("start", repr(value))  # exact; pythonfmu writes 16 digits (5/3 -> ...667)
        if self._states:  # model exchange beside co-simulation: the same model identifier, the same library
            insert_model_exchange(root, completed_step_needed=False)
            root.set("numberOfEventIndicators", "0")
            by_vr = {v.value_reference: v.name for v in self.vars.values()}
            for state, derivative, _ in self._states:
                node = root.find(f"ModelVariables/ScalarVariable[@valueReference='{derivative}']")
                node[0].set("derivative", str(index[by_vr[state]]))
        if self._units:  # after the interfaces, as the schema orders them
            root.insert(list(root).index(root.find("CoSimulation")) + 1, unit_definitions(set(self._units.values())))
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
        if self._states:
            derivatives = Element("Derivatives")
            structure.insert(1, derivatives)  # after Outputs, before InitialUnknowns, as the schema orders them
            names = {v.value_reference: v.name for v in self.vars.values()}
            inputs = set(self._inputs)
            for _, derivative, deps in self._states:
                SubElement(derivatives, "Unknown", index=str(index[names[derivative]]),
                           dependencies=" ".join(str(index[d]) for d in sorted(deps, key=index.get)))
                # at initialization a derivative follows the inputs it depends on and every parameter (the states' starts among them)
                knowns = {d for d in deps if d in inputs} | set(parameters)
                SubElement(initial, "Unknown", index=str(index[names[derivative]]),
                           dependencies=" ".join(str(index[d]) for d in sorted(knowns, key=index.get)))
        return root

    # -- FMU state --------------------------------------------------------------------------
    def _internal_state(self) -> dict:
        raise NotImplementedError

    def _restore_internal(self, state: dict) -> None:
        """Take back what _internal_state saved; the parameters and ``initializing`` are already
        restored, so a model built from the parameters may be built here if it is missing."""
        raise NotImplementedError

    def _get_fmu_state(self) -> dict:
        return {"values": dict(self.values), "reals": list(self.reals), "internal": copy.deepcopy(self._internal_state()),
                "error": self._error, "initializing": self.initializing}

    STATE_FORMAT = "apidsm-cosim FMU state"

    @classmethod
    def _fmu_state_to_bytes(cls, state: dict) -> bytes:
        """A saved state as bytes (fmi2SerializeFMUstate, fmi3SerializeFMUState): JSON, whose
        numbers are Python's repr and so round-trip exactly (NaN and infinities included),
        marked with the model it belongs to."""
        return json.dumps({"format": cls.STATE_FORMAT, "version": 1, "model": cls.__name__, "state": state},
                          separators=(",", ":")).encode("utf-8")

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes) -> dict:
        """The state ``_fmu_state_to_bytes`` wrote; anything else is refused with a ValueError
        saying what it is not (the instance is not touched)."""
        try:
            document = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as exc:
            raise ValueError(f"the {len(data)} bytes given are not a serialized state of this FMU (not its JSON: {exc})") from None
        if not isinstance(document, dict) or document.get("format") != cls.STATE_FORMAT or not isinstance(document.get("state"), dict):
            raise ValueError(f"the {len(data)} bytes given are not a serialized state of an apidsm-cosim FMU")
        if document.get("model") != cls.__name__ or document.get("version") != 1:
            raise ValueError(f"the serialized state is of {document.get('model')!r} (format version {document.get('version')!r}), "
                             f"not of {cls.__name__} (version 1)")
        state = document["state"]
        missing = [k for k in ("values", "reals", "internal", "error", "initializing") if k not in state]
        if missing:
            raise ValueError(f"the serialized state lacks {', '.join(missing)}")
        return state

    def _set_fmu_state(self, state: dict) -> None:
        def restore():
            values, reals = dict(state["values"]), array("d", state["reals"])
            internal, error = copy.deepcopy(state["internal"]), state["error"]
            if len(reals) != len(self.reals):
                raise SlaveError(f"the state holds {len(reals)} values, this FMU has {len(self.reals)}")
            self.values = values
            self.reals[:] = reals
            self.initializing = state["initializing"]  # a state saved after initialization restores one
            self._restore_internal(internal)
            self._error = error
            self.stale[0] = 1

        return self._guarded("fmi2SetFMUstate", restore)


class Stateless(Slave):
    """A slave whose outputs are functions of its inputs and parameters alone: nothing to step,
    nothing to save."""

    def _step(self, current_time: float, step_size: float) -> None:
        pass

    def _internal_state(self) -> dict:
        return {}

    def _restore_internal(self, state: dict) -> None:
        pass
