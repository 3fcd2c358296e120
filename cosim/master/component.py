"""One FMU instance as the master sees it: variables learned from modelDescription.xml, and
every FMI call passing through one choke point that turns a bad status into an FMUError.
FMI 2.0 and FMI 3.0 FMUs alike, through their co-simulation interface or their model exchange
one: what differs (the functions' names and arguments, how a refused step says why) is the
component's ``standard`` (standards.py), the types kinds.py; a model exchange component steps
through its ``integration`` (integration.py), which the loops call as they call a DoStep."""
from __future__ import annotations

import ctypes
from dataclasses import dataclass, replace
from pathlib import Path

import fmpy
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from . import solvers
from .archive import extract_archive, parse_xml, remove_temporary, temporary_folder
from .binaries import unrunnable
from .errors import ConfigurationError, FMUError, UsageError
from .integration import Integration
from .kinds import Kind, kind_of
from .modellog import ModelLog, one_line
from .standards import MODEL_EXCHANGE, STANDARDS
from .status import Status
from .unpacked import model_description, unpack


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    unit: str | None
    start: object
    dependencies: tuple[str, ...] | None  # None: depends on every input (attribute absent)
    shape: tuple[int, ...] = ()  # an FMI 3.0 array's extents; () for a scalar
    kind: Kind | None = None  # how the master transfers it (None: it does not, an FMI 3.0 Clock)
    items: tuple[tuple[str, int], ...] = ()  # an Enumeration's (name, value) items, from its declared type
    description: str = ""

    @property
    def size(self) -> int:
        """How many values it holds: 1 for a scalar."""
        count = 1
        for extent in self.shape:
            count *= extent
        return count


NEEDED = ("modelDescription.xml", "resources/", f"binaries/{fmpy.platform}/", f"binaries/{fmpy.platform_tuple}/")
"""What an importer on this platform uses of an FMU: its description, its resources and its
binaries for this platform, under FMI 2.0's name of it and FMI 3.0's (not the other platforms',
the documentation or the sources)."""


def _needed(name: str) -> bool:
    return name == NEEDED[0] or name.startswith(NEEDED[1:])


_IN_USE: set[str] = set()  # cached extraction folders a live Component of this process uses

INTERFACES = {"cs": ("coSimulation", "co-simulation"), "me": ("modelExchange", "model exchange")}
"""What ``interface`` takes: {word: (modelDescription.xml's element as FMPy names it, what a message calls it)}."""


def offered(md) -> list[str]:
    """The interfaces (``INTERFACES``' words) a model description offers, co-simulation first."""
    return [word for word, (element, _) in INTERFACES.items() if getattr(md, element) is not None]


def chosen_interface(md, interface: str | None) -> str | None:
    """The interface a run uses of an FMU described by ``md``: ``interface`` when it offers it
    (None when it does not), else its co-simulation interface, else model exchange."""
    have = offered(md)
    if interface is not None:
        return interface if interface in have else None
    return have[0] if have else None


class Component:
    """An instantiated FMU named ``instance``; ``time`` is kept for error messages.  ``interface``:
    "cs" or "me" (INTERFACES), None for co-simulation where the FMU offers it, else model
    exchange; ``solver``: a model exchange component's (cosim.master.solvers.make's spec, or an
    object like them; None: the default)."""

    def __init__(self, instance: str, path: str, interface: str | None = None, solver=None):
        self.instance = instance
        self.path = str(path)
        self.asked_interface, self.solver = interface, solver
        self.integration = None
        self._instantiated = False
        self.unzip_dir, self._temporary, self._claimed = None, False, False
        try:
            self._load()
        except BaseException:
            self._remove_folder()
            raise

    def _remove_folder(self) -> None:
        if self._temporary:
            remove_temporary(self.unzip_dir)
        elif self._claimed:
            _IN_USE.discard(self.unzip_dir)
        self._temporary = self._claimed = False

    def _load(self) -> None:
        """Extract the (untrusted) archive, refuse hostile XML, then let fmpy read it."""
        instance = self.instance
        if not Path(self.path).is_file():
            raise ConfigurationError(f"instance {instance!r}: FMU {self.path!r} does not exist")
        try:
            cached = unpack(self.path, ", ".join(NEEDED), _needed, "modelDescription.xml")
            if cached is not None and str(cached) not in _IN_USE:  # its XML was checked when it was extracted
                self.unzip_dir, self._claimed = str(cached), True
                _IN_USE.add(self.unzip_dir)
            else:  # no cache to write to, or a second instance of the FMU: a folder (and a library) of its own
                self.unzip_dir, self._temporary = temporary_folder("cosim-fmu-"), True
                extract_archive(self.path, self.unzip_dir, required="modelDescription.xml", keep=_needed)
                parse_xml(Path(self.unzip_dir) / "modelDescription.xml", shown=f"{self.path!r}: modelDescription.xml")
        except UsageError as exc:
            raise ConfigurationError(f"instance {instance!r}: {exc}") from None
        try:
            self.md = read_model_description(self.unzip_dir) if self._temporary else model_description(self.unzip_dir)
        except Exception as exc:  # fmpy raises plain exceptions for invalid descriptions
            raise ConfigurationError(f"instance {instance!r}: cannot read FMU {self.path!r}: {exc}") from None
        version = str(self.md.fmiVersion)
        if version.split(".")[0] not in ("2", "3"):
            raise ConfigurationError(f"instance {instance!r}: {self.path!r} is an FMI {version} FMU; this master runs FMI 2.0 and 3.0")
        self.fmi_version = int(version.split(".")[0])
        self.interface = chosen_interface(self.md, self.asked_interface)
        if self.interface is None:
            have = " and ".join(INTERFACES[word][1] for word in offered(self.md)) or "none"
            wanted = INTERFACES[self.asked_interface][1] if self.asked_interface in INTERFACES else "co-simulation or model exchange"
            raise ConfigurationError(f"instance {instance!r}: {self.path!r} has no {wanted} interface (its interfaces: {have})")
        self.standard = (STANDARDS if self.interface == "cs" else MODEL_EXCHANGE)[self.fmi_version]
        self.variables = {}
        for v in self.md.modelVariables:
            shape = tuple(int(n) for n in (getattr(v, "shape", None) or ()))
            declared = getattr(v, "declaredType", None) if v.type == "Enumeration" else None
            items = tuple((item.name, int(item.value)) for item in declared.items) if declared is not None else ()
            self.variables[v.name] = Variable(v.name, v.valueReference, v.type, v.causality, v.variability, v.unit, v.start, None,
                                              shape, kind_of(self.fmi_version, v.type), items, v.description or "")
        for u in self.md.outputs:
            deps = None if u.dependencies is None else tuple(d.name for d in u.dependencies)
            self.variables[u.variable.name] = replace(self.variables[u.variable.name], dependencies=deps)
        self.time = 0.0
        model = getattr(self.md, self.standard.interface).modelIdentifier
        library = self.standard.library(model)
        problem = unrunnable(self.path, self.unzip_dir, library, model)
        if problem:
            raise ConfigurationError(f"instance {instance!r}: {self.path!r} cannot run here: {problem}")
        try:
            self.fmu = self.standard.slave(guid=self.md.guid, unzipDirectory=self.unzip_dir, modelIdentifier=model, instanceName=instance)
        except Exception as exc:  # FMPy's loader: a library this machine's loader refuses (a missing dependency, say)
            raise ConfigurationError(f"instance {instance!r}: {self.path!r} cannot run here: its {library} does not load: "
                                     f"{str(exc).split(': ', 1)[-1] if ': ' in str(exc) else exc}") from None
        self.failed: Status | None = None  # None, ERROR or FATAL: what the standard still allows depends on it
        self.log = ModelLog(instance)
        self.step_outputs = self.standard.step_outputs()  # what DoStep writes beside its status (the loops pass them)
        if self.interface == "me":
            solver = self.solver if self.solver is not None else solvers.DEFAULT
            self.integration = Integration(self, solvers.make(solver, f"instance {instance!r}: solver") if isinstance(solver, str) else solver)
        self._callbacks = fmi2CallbackFunctions()  # FMI 2.0's; FMPy makes FMI 3.0's logMessage itself and keeps it
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def _on_log(self, env, instance, status, category, message) -> None:
        # FMI 2.0's message is a printf format; its varargs do not reach a ctypes callback, so
        # the text is the format as printf renders one without conversions: '%%' is '%'
        self._logged(status, message.replace(b"%%", b"%") if message else message)

    def _on_log3(self, env, status, category, message) -> None:
        self._logged(status, message)

    def _logged(self, status: int, message: bytes | None) -> None:
        """What the FMU logged (an empty text for a NULL message)."""
        self.log.add(status, (message or b"").decode("utf-8", "replace"))

    def function_name(self, function: str) -> str:
        """The standard's name of FMPy's wrapper ``function``: "doStep" -> "fmi3DoStep",
        "getFMUState" -> "fmi2GetFMUstate" (FMI 2.0 spells it so)."""
        return self.standard.function_name(function)

    def transfer_function(self, get: bool, kind: Kind) -> str:
        """The C function that reads (``get``) or writes values of ``kind``: "fmi2GetReal", "fmi3SetInt64"."""
        return f"fmi{self.fmi_version}{'Get' if get else 'Set'}{kind.function}"

    def variable(self, name: str) -> Variable:
        try:
            return self.variables[name]
        except KeyError:
            raise ConfigurationError(f"instance {self.instance!r} has no variable {name!r}{self._nearest(name)}") from None

    def _nearest(self, name: str) -> str:
        """"; did you mean ...?" for a name that differs in case alone, names the elements of an
        array given by its base name (FMI 2.0's k3[1], k3[2]), or is a letter or two away."""
        import difflib

        elements = [n for n in self.variables if n.startswith(name + "[")] or \
            [n for n in self.variables if n.lower().startswith(name.lower() + "[")]
        if elements:
            shown = [repr(n) for n in elements] if len(elements) <= 3 else [repr(elements[0]), "...", repr(elements[-1])]
            return f"; did you mean its elements {', '.join(shown)} (each a variable of its own)?"
        near = [n for n in self.variables if n.lower() == name.lower()] or difflib.get_close_matches(name, self.variables, n=3)
        near += [n for n in difflib.get_close_matches(name.lower(), [v.lower() for v in self.variables], n=3) if n in self.variables
                 and n not in near]
        return f"; did you mean {' or '.join(repr(n) for n in near)}?" if near else ""

    @property
    def inputs(self):
        return [v for v in self.variables.values() if v.causality == "input"]

    @property
    def outputs(self):
        return [v for v in self.variables.values() if v.causality == "output"]

    def status_error(self, function: str, status: int, time: float | None = None) -> FMUError:
        """The FMUError for ``function`` returning ``status`` at ``time`` (default: the time kept
        for calls outside a run's loop); remembers an fmi2Error/fmi2Fatal."""
        status = Status(status)
        if status >= Status.ERROR:
            self.failed = max(self.failed or status, status)  # FATAL outranks ERROR
        logged = self.log.last_problem()
        return FMUError(self.instance, function, self.time if time is None else time, status.label_in(self.fmi_version),
                        one_line(logged), logged)

    def call(self, function: str, *args):
        """Call fmpy's wrapper of ``function``; a bad status becomes an FMUError.  Only between
        instantiate and free (a freed instance is gone: calling it would crash the process)."""
        if not self._instantiated:
            raise UsageError(f"instance {self.instance!r} is not instantiated (a run frees its FMUs when it ends): "
                             f"cannot call {function}")
        try:
            return getattr(self.fmu, function)(*args)
        except FMICallException as exc:
            raise self.status_error(self.function_name(function), exc.status) from None
        except OSError as exc:
            self.failed = Status.FATAL
            raise FMUError(self.instance, function, self.time, "a crash", str(exc)) from None

    def discard_details(self) -> tuple[bool, float | None]:
        """After fmi2DoStep returned fmi2Discard: (does the FMU ask to terminate, its last
        successful time), each from fmi2Get*Status where the FMU supports it; after fmi3DoStep,
        from its own terminateSimulation and lastSuccessfulTime; after a model exchange
        component's step, from its integration (it refuses a step only when the FMU asks to end)."""
        if self.integration is not None:
            return True, self.integration.terminated_at
        return self.standard.discard_details(self.fmu, self.step_outputs)

    def step_error(self, status: int, time: float) -> FMUError:
        """The FMUError of a step from ``time`` that returned ``status``: a model exchange
        component's names the call of its integration that failed, and when."""
        if self.integration is not None and self.integration.fault is not None:
            return self.integration.fault
        return self.status_error(self.function_name("doStep"), status, time)

    def step_function(self):
        """What the loops call to step this component, with DoStep's arguments: the FMU's raw
        DoStep (raw_function), or a model exchange component's integration, which stands in for it."""
        if self.integration is not None:
            return self.integration.do_step
        return self.raw_function(self.function_name("doStep"))

    def instantiate(self, start_time: float, stop_time: float) -> None:
        self.time, self.stop_time = start_time, stop_time
        try:
            self.standard.instantiate(self.fmu, self._callbacks, self._on_log3)
        except Exception as exc:  # FMPy's "Failed to instantiate model" says less than what the FMU logged
            logged = self.log.last_problem()
            raise FMUError(self.instance, self.standard.instantiate_function, start_time, "NULL",
                           one_line(logged) or str(exc), logged) from None
        self._instantiated = True
        self.standard.initialize(self.call, start_time, stop_time)

    def end_initialization(self) -> None:
        """ExitInitializationMode; a model exchange component then makes its initial event
        iteration and readies its solver."""
        self.call("exitInitializationMode")
        if self.integration is not None:
            self.integration.initialized(self.time, self.stop_time)

    def step_arguments(self) -> tuple:
        """What the raw DoStep takes after (component, t, h, noSetFMUStatePriorToCurrentPoint):
        nothing in FMI 2.0; in FMI 3.0 where it says whether it needs event handling, wants to
        terminate, returned early and when it last stepped successfully."""
        return self.standard.step_arguments(self.step_outputs)

    def raw_function(self, function: str):
        """The FMU's C function ``function`` without FMPy's prototype, for the hot loop: called
        with ctypes objects only (``pointer()``, arrays, a c_size_t count, c_double times), it
        skips FMPy's per-argument conversion, most of a call's cost (measured: 0.3 us a call
        against 0.7 us)."""
        dll = self.fmu.dll
        f = dll._FuncPtr((function, dll))
        f.restype = ctypes.c_int
        return f

    def pointer(self) -> ctypes.c_void_p:
        """The fmi2Component, as the argument raw_function's functions take."""
        return ctypes.c_void_p(self.fmu.component)

    def set_value(self, name: str, value) -> None:
        """Set one variable: a scalar to ``value``, an array to the sequence ``value`` (its
        elements in row-major order)."""
        v = self.variable(name)
        values = list(value) if v.shape else [value]
        setter = "set" + v.kind.function
        self.call(setter, [v.value_reference], values)

    def free(self) -> None:
        """Terminate and free, as far as the standard allows: nothing after fmi2Fatal (the
        instance is gone; pythonfmu has already released it), no terminate after fmi2Error.
        A temporary extraction is removed in any case; a cached one stays for the next load."""
        try:
            if self.integration is not None:
                self.integration.close()
            if self._instantiated:
                self._instantiated = False
                if self.failed == Status.FATAL:
                    return
                if self.failed is None:
                    try:
                        self.fmu.terminate()
                    except Exception:  # a failed instance may refuse; freeing must go on
                        pass
                self.fmu.freeInstance()
        finally:
            self._remove_folder()
