"""The fixed-step co-simulation master.  It knows only FMI: everything about a component comes
from its modelDescription.xml through fmpy.

At each communication point t_k = t0 + k*h (k an integer, so the stop time is hit exactly) the
algorithm (cosim/master/algorithms: ordered Jacobi unless the system or the caller names another)
transfers the connections, the outputs are recorded, and every component steps to t_k+1 as the
algorithm says.

A run, in order: the components are instantiated (setup), the overrides set and initialization
ended (initialize); every observer's ``started``; the steps, handing the recorded rows to each
observer's ``rows`` in blocks; every observer's ``finished`` however the run ended; then every
instance is terminated and freed (a Master runs once).  The master raises and returns: it installs no signal handler and never ends the process.
``stop()``, from a signal handler or another thread, ends a run cooperatively between two steps.
"""
from __future__ import annotations

import fnmatch
import math

from . import algorithms, loops, plan
from .component import INTERFACES, Component
from .errors import ConfigurationError, UsageError
from .kinds import element_names, kind_of, rule
from .modellog import WARNING, Message, merged
from .run import Column, Result, Run
from .system import Connection, System
from .typed import typed_text

MAX_STEPS = 2**31 - 1  # what both loops count in (the C loop's long, 32 bits on Windows); beyond, t0 + k*h is still exact


def step_count(start: float, stop: float, step: float) -> int:
    """The number of communication steps from ``start`` to ``stop``: a whole number, at least 1,
    at most MAX_STEPS."""
    if not (math.isfinite(step) and step > 0.0):
        raise UsageError(f"communication step {step!r} must be a finite number > 0")
    if not (math.isfinite(stop) and stop > start):
        raise UsageError(f"stop time {stop!r} must be a finite number after the start time {start!r}")
    ratio = (stop - start) / step
    if not ratio < MAX_STEPS + 0.5:  # an infinite ratio too (1e300 / 1e-300)
        raise UsageError(f"stop time {stop!r} is {ratio:.3g} steps of {step!r} from {start!r}: a run takes at most {MAX_STEPS} "
                         "steps (a longer step, or a shorter run)")
    n = round(ratio)
    if n < 1 or abs(start + n * step - stop) > 1e-9 * max(1.0, abs(stop)):
        raise UsageError(f"stop time {stop!r} is not a whole number of steps of {step!r} from {start!r}")
    return n


def interval_steps(output_interval: float | None, step: float, names: tuple[str, str] = ("--output-interval", "--step")) -> int:
    """How many communication steps one output interval is (1 when None): a whole number, >= 1;
    ``names``: the two arguments' names as the caller's user wrote them."""
    if output_interval is None:
        return 1
    interval = round(output_interval / step) if math.isfinite(output_interval) and output_interval > 0 else 0
    if interval < 1 or abs(interval * step - output_interval) > 1e-9 * output_interval:
        raise UsageError(f"{names[0]} {output_interval:g} must be a whole multiple of {names[1]} {step:g}")
    return interval


class EveryNth:
    """The rows an output interval keeps, block by block, as FMPy's output interval does: those
    whose index from the run's first row is a multiple of ``every``, and the run's last row in any
    case (``held``: (index, row) of the last row seen while it is not one of those kept)."""

    def __init__(self, every: int = 1):
        self.every, self.seen, self.held = every, 0, None

    def take(self, block) -> tuple[int, list]:
        """(the index of the first row kept, the rows kept) of the next block."""
        first = (-self.seen) % self.every
        start, self.seen = self.seen + first, self.seen + len(block)
        if block:
            self.held = None if (self.seen - 1) % self.every == 0 else (self.seen - 1, block[-1])
        return start, block[first::self.every]


class Observer:
    """Watches a run; override what you need.  ``rows`` receives each block of recorded rows
    (tuples: time, then the columns' values), in time order, every row exactly once; ``finished``
    comes once, after the last block, whether the run ended normally, early or with an error.
    ``described`` comes first, before the FMUs are initialized, with what each column is (a
    result file may refuse a column its format cannot hold: a UsageError)."""

    def described(self, columns: list[Column]) -> None:
        pass

    def started(self, columns: list[str], steps: int, start_time: float, step: float) -> None:
        pass

    def rows(self, block: list[tuple]) -> None:
        pass

    def finished(self, result: Result) -> None:
        pass


class Master:
    """The master of ``system``: its FMUs loaded and its connections checked on construction
    (nothing is instantiated until ``run``).

    ``algorithm``: a name of cosim.master.algorithms.registry() with any options
    ("gauss-seidel:order=plant,controller"; a new object each time) or an object like them; None:
    the system's own (``system.algorithm``, an SSP's), else ordered Jacobi.  ``record``: what to record (default every output;
    see ``_recorded``).  ``watch_steps``: keep ``running`` up to date, (instance, t, monotonic
    start) of the fmi2DoStep under way or None, for a watchdog in another thread.  ``native``:
    run the loop in C (cosim.master.native) when every transfer is fmi2Real: None (the default)
    when a C compiler is at hand, True always (an error without one), False never; the calls and
    the results are the same either way.  ``on_message(instance, status, text)``: every message an
    FMU logs, as it comes (``messages()`` has them counted after the run in any case).
    """

    def __init__(self, system: System, algorithm=None, record: list[str] | None = None,
                 watch_steps: bool = False, native: bool | None = None, on_message=None):
        if algorithm is None:
            algorithm = system.algorithm or algorithms.DEFAULT
        if isinstance(algorithm, str):
            algorithm = algorithms.make(algorithm)
        self.system = system
        self.algorithm = algorithm  # an object of cosim.master.algorithms (its name: .name)
        self.watch_steps = watch_steps
        self.native = native
        self._run: Run | None = None  # the run's state, from run() on
        self.result: Result | None = None
        self._steps: int | None = None  # set by initialize(): the instances exist from then on
        self._ran = False
        self._observers: list[Observer] = []
        self.components: dict[str, Component] = {}
        try:
            self._check_choices()
            for name, path in system.components.items():
                self.components[name] = Component(name, path, system.interface_of(name), system.solver_of(name))
                self.components[name].log.stream = on_message
            self._check_connections()
            order = algorithm.order(self.components, system.connections)
            self._links = [(*self._endpoint(c.src), *self._endpoint(c.dst)) for c in order]
            self.recorded = self._recorded(record)
            self._ops, self._record_slots, self._slot_count = plan.build(self._links, self.recorded, algorithm)
            fed = {id(op.comp) for op in self._ops if isinstance(op, plan.Set)}
            if "*" in system.solvers and all(comp.integration is None for comp in self.components.values()):
                raise ConfigurationError(f"solver {system.solvers['*']!r}: no component runs as model exchange (a solver is for "
                                         "model exchange FMUs: interface me, or INSTANCE=me)")
            for comp in self.components.values():
                if comp.integration is not None:
                    comp.integration.fed = id(comp) in fed
                elif comp.instance in system.solvers:
                    raise ConfigurationError(f"solver {system.solvers[comp.instance]!r} for instance {comp.instance!r}: it runs its "
                                             "co-simulation interface, which integrates itself (a solver is for model exchange: "
                                             f"interface {comp.instance}=me)")
        except BaseException:
            self.close()
            raise

    @property
    def columns(self) -> list[str]:
        """"time", then each recorded variable: "instance.variable", an FMI 3.0 array's elements
        each ("instance.y[1]", "instance.y[2]")."""
        return [column.name for column in self.column_info]

    @property
    def column_kinds(self) -> list:
        """The Kind of each column after "time"."""
        return [column.kind for column in self.column_info[1:]]

    @property
    def column_info(self) -> list[Column]:
        """Each column (the time first) as the FMUs declare it: unit, description, kind, and
        whether it is constant through a run (a constant, a fixed parameter, or any parameter:
        this master sets none after initialization)."""
        time = Column("time", "s", "simulation time", None, False)
        return [time] + [Column(column, var.unit, var.description, var.kind,
                                var.variability in ("constant", "fixed") or var.causality in ("parameter", "calculatedParameter"))
                         for ref, _, var in self.recorded for column in element_names(ref, var.shape)]

    @property
    def units(self) -> list[str | None]:
        """The unit of each column, "s" for the time (None where the FMU declares none)."""
        return [column.unit for column in self.column_info]

    def stop(self, reason: str = "stopped") -> None:
        """End the run under way after the step in progress (its row is recorded); safe to call
        from a signal handler or another thread.  ``run`` then returns with ``stopped`` set."""
        if self._run is not None:
            self._run.stop(reason)

    def messages(self, least: int = WARNING) -> list[Message]:
        """What the FMUs logged at ``least`` (an fmi2Status number; default fmi2Warning) or worse,
        each distinct message once with its count, in the order they first came; during the run
        or after it."""
        return merged((comp.log for comp in self.components.values()), least)

    @property
    def running(self) -> tuple | None:
        """With ``watch_steps``: (instance, t, monotonic start) of the fmi2DoStep under way, else None."""
        return self._run.running if self._run is not None else None

    def _endpoint(self, ref: str):
        instance, variable = Connection.split(ref)
        if instance not in self.components:
            raise ConfigurationError(f"{ref!r}: no component named {instance!r} (have {', '.join(self.components)})")
        return self.components[instance], self.components[instance].variable(variable)

    def _check_choices(self) -> None:
        """The interfaces and solvers asked name components of the system (or "*") and known words."""
        for what, chosen in (("interface", self.system.interfaces), ("solver", self.system.solvers)):
            for instance, value in chosen.items():
                if instance != "*" and instance not in self.system.components:
                    raise ConfigurationError(f"{what} {value!r} for {instance!r}: no component named {instance!r} "
                                             f"(have {', '.join(self.system.components)})")
                if what == "interface" and value not in INTERFACES:
                    raise UsageError(f"interface {value!r} for {instance!r} is not one of {', '.join(INTERFACES)} "
                                     "(co-simulation, model exchange)")

    def _check_connections(self) -> None:
        fed = {}
        for c in self.system.connections:
            (_, src), (_, dst) = self._endpoint(c.src), self._endpoint(c.dst)
            if src.causality != "output":
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: source {c.src!r} has causality {src.causality!r}, must be 'output'")
            if dst.causality != "input":
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: target {c.dst!r} has causality {dst.causality!r}, must be 'input'")
            if src.kind is None or dst.kind is None:
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: a fixed-step master does not transfer "
                                         f"{src.type if src.kind is None else dst.type} variables")
            if src.kind.family != dst.kind.family:
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: type {src.type} does not match {dst.type}")
            if src.shape != dst.shape:
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: shape {_shape(src.shape)} does not match {_shape(dst.shape)}")
            if src.unit and dst.unit and src.unit != dst.unit:
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: unit {src.unit!r} does not match {dst.unit!r}")
            if c.dst in fed:
                raise ConfigurationError(f"input {c.dst!r} is fed twice: from {fed[c.dst]!r} and {c.src!r}")
            fed[c.dst] = c.src
        self._overrides = self._typed_overrides()
        for ref, value in self._overrides.items():
            _comp, var = self._endpoint(ref)
            if var.causality not in ("parameter", "input") or var.variability == "constant":
                raise ConfigurationError(f"cannot set {ref!r}: causality {var.causality!r}, variability {var.variability!r}"
                                         " (only parameters and unconnected inputs can be set)")
            if ref in fed:
                raise ConfigurationError(f"cannot set {ref!r}: it is an input connected to {fed[ref]!r}, which sets it at every step")
            rule = _array_rule(var, value) if var.shape else _type_rule(var.kind, value)
            if rule and var.items and isinstance(value, str):
                rule = f"takes one of its items {', '.join(f'{n!r} ({k})' for n, k in var.items)}, or a whole number"
            if rule:
                raise UsageError(f"cannot set {ref!r} to {value!r}: {var.type} {ref!r} {rule}")

    def _typed_overrides(self) -> dict:
        """The system's overrides, with what a user types read by the variable's type: a Binary's
        hex (as the CSV writes it), an array's elements in text ("1 2 3", as FMPy's start values;
        "[1, 2, 3]", "1,2,3"), and one element of an array (``a.m[1,2]``), the others kept at
        their start values."""
        overrides, elements = {}, {}
        for ref, value in self.system.parameters.items():
            value = plain(value)
            instance, variable = Connection.split(ref)
            base, bracket, _ = variable.partition("[")
            comp = self.components.get(instance)
            if comp is not None and variable not in comp.variables and bracket and base in comp.variables and comp.variables[base].shape:
                elements.setdefault(f"{instance}.{base}", {})[variable] = value
                continue
            overrides[ref] = value
        for ref, value in list(overrides.items()):
            _comp, var = self._endpoint(ref)
            if isinstance(value, str):
                overrides[ref] = typed_text(var, value)
        for ref, chosen in elements.items():
            _comp, var = self._endpoint(ref)
            names = element_names(var.name, var.shape)
            unknown = [n for n in chosen if n not in names]
            if unknown:
                raise UsageError(f"cannot set {ref.split('.')[0]}.{unknown[0]}: {var.name} has shape {_shape(var.shape)}, its elements are "
                                 f"{names[0]} to {names[-1]}")
            start = var.start if isinstance(var.start, str) else " ".join(map(str, var.start or []))
            flat = _flat(overrides.get(ref, typed_text(var, start)))
            if flat is None or len(flat) != var.size:
                flat = [0] * var.size
            overrides[ref] = [typed_text(var, v, scalar=True) if isinstance(v, str) else v
                              for v in (chosen.get(n, flat[k]) for k, n in enumerate(names))]
        return overrides

    def _recorded(self, record):
        """Every output, or those ``record`` names: each entry an "instance.variable" (any
        causality) or else a shell pattern over the outputs ("plant.*", "*.tau[[]1]")."""
        everything = [(f"{n}.{v.name}", c, v) for n, c in self.components.items() for v in c.outputs if v.kind is not None]
        if record is None:
            return everything
        chosen = {}
        for entry in record:
            instance, _, variable = entry.partition(".")
            if instance in self.components and variable in self.components[instance].variables:
                chosen[entry] = (entry, *self._endpoint(entry))
                if chosen[entry][2].kind is None:
                    raise UsageError(f"record {entry!r}: a fixed-step master does not read {chosen[entry][2].type} variables")
                continue
            matches = [item for item in everything if fnmatch.fnmatchcase(item[0], entry)]
            if not matches:
                raise UsageError(f"record {entry!r} names no variable and matches no output")
            chosen.update((item[0], item) for item in matches)
        return list(chosen.values())

    def initialize(self) -> int:
        """Instantiate every component, set the overrides and end initialization; returns the
        number of steps of the run.  The checks a run makes before its first step, the FMUs' own
        domain checks of the overrides included.  Once per Master: ``run`` calls it unless it
        was called already."""
        if self._steps is not None:
            raise UsageError("this Master has initialized its FMUs already: a new run needs a new Master")
        s = self.system
        n = step_count(s.start_time, s.stop_time, s.step)
        self._steps = n
        for comp in self.components.values():
            comp.instantiate(s.start_time, s.start_time + n * s.step)
        for ref, value in self._overrides.items():
            comp, var = self._endpoint(ref)
            comp.set_value(var.name, _flat(value) if var.shape else value)
        for comp in self.components.values():
            comp.end_initialization()
        return n

    def run(self, observers: list[Observer] = (), keep_rows: bool = True) -> Result:
        """Initialize (unless ``initialize`` was called), step to the stop time and return the
        Result; ``keep_rows=False`` keeps no rows in memory (the observers get them).  A fault
        raises FMUError after the observers had every row recorded before it and their
        ``finished``; ``master.result`` holds the result so far in any case.  However the run
        ends, every instance is terminated and freed: a Master runs once."""
        if self._ran:
            raise UsageError("this Master has run already: a new run needs a new Master")
        s = self.system
        self._ran = True
        described = self.column_info
        self.result = result = Result(columns=[c.name for c in described], units=[c.unit for c in described])
        self._observers = list(observers) + ([_Keep(result)] if keep_rows else [])
        n = self._steps if self._steps is not None else step_count(s.start_time, s.stop_time, s.step)
        self._run = run = Run(list(self.components.values()), self._ops, self._record_slots, self._slot_count, result,
                              self._hand_on, self.watch_steps, self.native, self.algorithm, s.start_time, s.step, n)
        try:
            for observer in self._observers:
                if hasattr(observer, "described"):  # an observer need not subclass Observer
                    observer.described(described)
            if self._steps is None:
                self.initialize()
            plan.bind(self._ops)
            for observer in self._observers:
                observer.started(result.columns, n, s.start_time, s.step)
            run.drive(loops.body_for(run))
        except BaseException as exc:
            run.failed(exc)
            raise
        finally:
            try:
                self.deliver()
                for observer in self._observers:
                    observer.finished(result)
            finally:
                self.close()
        return result

    def deliver(self) -> None:
        """Hand the rows recorded since the last block to the observers (the loop does it every
        BLOCK rows and at the end; a watchdog may do it while a step hangs)."""
        if self._run is not None:
            self._run.deliver()

    def _hand_on(self, block: list[tuple]) -> None:
        for observer in self._observers:
            observer.rows(block)

    def close(self) -> None:
        for comp in self.components.values():
            comp.free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def plain(value):
    """A NumPy scalar (np.int64, np.float32, np.bool_, np.str_) as the Python value it holds;
    anything else as it is.  Checked by duck type: the master does not import NumPy."""
    item = getattr(value, "item", None)
    if item is not None and hasattr(value, "dtype") and getattr(value, "shape", None) == ():
        return item()
    return value


def _type_rule(kind, value) -> str:
    """"" if ``value`` fits an FMI variable of Kind ``kind`` (or of the FMI 2.0 type named so),
    else the rule it breaks."""
    return rule(kind_of(2, kind) if isinstance(kind, str) else kind, value)


def _shape(shape: tuple) -> str:
    return "scalar" if not shape else "[" + ",".join(map(str, shape)) + "]"


def _flat(value) -> list | None:
    """The values of a (nested) sequence in row-major order, or None for a scalar."""
    if isinstance(value, (str, bytes, bytearray)) or not hasattr(value, "__iter__"):
        return None
    flat = []
    for item in value:
        item = plain(item)
        inner = _flat(item)
        flat.extend([item] if inner is None else inner)
    return flat


def _array_rule(var, value) -> str:
    """"" if ``value`` fills the array ``var`` (a sequence of its size, nested or flat, each
    element fitting its type), else the rule it breaks."""
    flat = _flat(value)
    if flat is None or len(flat) != var.size:
        return f"is an array of shape {_shape(var.shape)}: it takes a sequence of {var.size} values"
    for element in flat:
        broken = rule(var.kind, element)
        if broken:
            return f"is an array whose elements each {broken} ({element!r} does not)"
    return ""


class _Keep(Observer):
    """Keeps every row in ``result.rows``: what a run returns by default."""

    def __init__(self, result: Result):
        self.extend = result.rows.extend

    def rows(self, block: list[tuple]) -> None:
        self.extend(block)
