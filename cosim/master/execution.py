"""The fixed-step co-simulation master.  It knows only FMI: everything about a component comes
from its modelDescription.xml through fmpy.

At each communication point t_k = t0 + k*h (k an integer, so the stop time is hit exactly):
  gauss-seidel: connections are transferred in dependency order, so a direct-feedthrough
                output is read only after the inputs it depends on were set;
  jacobi:       every connected output is read first, then every input is set;
then the outputs are recorded and every component steps from t_k to t_k+1.

A run, in order: the components are instantiated (setup), the overrides set and initialization
ended (initialize); every observer's ``started``; the steps, handing the recorded rows to each
observer's ``rows`` in blocks; every observer's ``finished`` however the run ended (terminate,
free).  The master raises and returns: it installs no signal handler and never ends the process.
``stop()``, from a signal handler or another thread, ends a run cooperatively between two steps.
"""
from __future__ import annotations

import contextlib
import ctypes
import fnmatch
import math
import threading
import time
from dataclasses import dataclass, field

from . import native, plan
from .algorithms import ALGORITHMS
from .component import Component, Status
from .errors import ConfigurationError, FMUError, UsageError
from .system import Connection, System

BLOCK = 1024  # rows handed to the observers at a time


def step_count(start: float, stop: float, step: float) -> int:
    """The number of communication steps from ``start`` to ``stop``: a whole number, at least 1."""
    if not (math.isfinite(step) and step > 0.0):
        raise UsageError(f"communication step {step!r} must be a finite number > 0")
    if not (math.isfinite(stop) and stop > start):
        raise UsageError(f"stop time {stop!r} must be a finite number after the start time {start!r}")
    n = round((stop - start) / step)
    if n < 1 or abs(start + n * step - stop) > 1e-9 * max(1.0, abs(stop)):
        raise UsageError(f"stop time {stop!r} is not a whole number of steps of {step!r} from {start!r}")
    return n


@dataclass
class Result:
    """What a run recorded: ``columns`` ("time", then "instance.variable"), ``rows`` (one tuple
    per communication point, when the run keeps them), ``count`` rows recorded in all."""

    columns: list[str]
    rows: list[tuple] = field(default_factory=list)
    count: int = 0
    last_time: float | None = None  # the time of the last recorded row
    stopped: str | None = None  # why the run ended early, if it did (a stopped run's last row is at the time it names)
    terminated: bool = False  # it ended early because an FMU asked to terminate (not an error)
    stop_requested: bool = False  # it ended early because stop() was called

    def column(self, name: str) -> list:
        j = self.columns.index(name)
        return [row[j] for row in self.rows]


class Observer:
    """Watches a run; override what you need.  ``rows`` receives each block of recorded rows
    (tuples: time, then the columns' values), in time order, every row exactly once; ``finished``
    comes once, after the last block, whether the run ended normally, early or with an error."""

    def started(self, columns: list[str], steps: int, start_time: float, step: float) -> None:
        pass

    def rows(self, block: list[tuple]) -> None:
        pass

    def finished(self, result: Result) -> None:
        pass


class Master:
    """The master of ``system``: its FMUs loaded and its connections checked on construction
    (nothing is instantiated until ``run``).

    ``algorithm``: "gauss-seidel", "jacobi" (cosim.master.algorithms) or an object like them.  ``record``: what to record (default every output;
    see ``_recorded``).  ``watch_steps``: keep ``running`` up to date, (instance, t, monotonic
    start) of the fmi2DoStep under way or None, for a watchdog in another thread.  ``native``:
    run the loop in C (cosim.master.native) when every transfer is fmi2Real: None (the default)
    when a C compiler is at hand, True always (an error without one), False never; the calls and
    the results are the same either way.
    """

    def __init__(self, system: System, algorithm="gauss-seidel", record: list[str] | None = None,
                 watch_steps: bool = False, native: bool | None = None):
        if isinstance(algorithm, str):
            if algorithm not in ALGORITHMS:
                raise UsageError(f"algorithm {algorithm!r} is not one of {', '.join(ALGORITHMS)}")
            algorithm = ALGORITHMS[algorithm]
        self.system = system
        self.algorithm = algorithm  # an object of cosim.master.algorithms (its name: .name)
        self.watch_steps = watch_steps
        self.native = native
        self._running: tuple | None = None
        self._control = None  # the C loop's shared state while it runs
        self._block = None  # (its row buffer, row width, rows of the block already taken)
        self._lock = threading.RLock()  # the C loop's rows, taken by the loop or by a watchdog's deliver()
        self.result: Result | None = None
        self._steps: int | None = None  # set by initialize(): the instances exist from then on
        self._ran = False
        self._stop: list[str] = []
        self._pending: list[tuple] = []
        self._observers: list[Observer] = []
        self.components: dict[str, Component] = {}
        try:
            for name, path in system.components.items():
                self.components[name] = Component(name, path)
            self._check_connections()
            order = algorithm.order(self.components, system.connections)
            self._links = [(*self._endpoint(c.src), *self._endpoint(c.dst)) for c in order]
            self.recorded = self._recorded(record)
            self._ops, self._record_slots, self._slot_count = plan.build(self._links, self.recorded, algorithm)
        except BaseException:
            self.close()
            raise

    @property
    def columns(self) -> list[str]:
        return ["time"] + [ref for ref, _, _ in self.recorded]

    def stop(self, reason: str = "stopped") -> None:
        """End the run under way after the step in progress (its row is recorded); safe to call
        from a signal handler or another thread.  ``run`` then returns with ``stopped`` set."""
        self._stop.append(reason)
        control = self._control
        if control is not None:
            control.stop = 1

    @property
    def running(self) -> tuple | None:
        """With ``watch_steps``: (instance, t, monotonic start) of the fmi2DoStep under way, else None."""
        control = self._control
        if control is not None:
            j = control.running
            return (self._stepping[j], control.running_t, control.running_since) if j >= 0 else None
        return self._running

    @running.setter
    def running(self, value) -> None:
        self._running = value

    def _endpoint(self, ref: str):
        instance, variable = Connection.split(ref)
        if instance not in self.components:
            raise ConfigurationError(f"{ref!r}: no component named {instance!r} (have {', '.join(self.components)})")
        return self.components[instance], self.components[instance].variable(variable)

    def _check_connections(self) -> None:
        fed = {}
        for c in self.system.connections:
            (_, src), (_, dst) = self._endpoint(c.src), self._endpoint(c.dst)
            if src.causality != "output":
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: source {c.src!r} has causality {src.causality!r}, must be 'output'")
            if dst.causality != "input":
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: target {c.dst!r} has causality {dst.causality!r}, must be 'input'")
            if src.type != dst.type:
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: type {src.type} does not match {dst.type}")
            if src.unit and dst.unit and src.unit != dst.unit:
                raise ConfigurationError(f"connection {c.src} -> {c.dst}: unit {src.unit!r} does not match {dst.unit!r}")
            if c.dst in fed:
                raise ConfigurationError(f"input {c.dst!r} is fed twice: from {fed[c.dst]!r} and {c.src!r}")
            fed[c.dst] = c.src
        self._overrides = {ref: plain(value) for ref, value in self.system.parameters.items()}
        for ref, value in self._overrides.items():
            _comp, var = self._endpoint(ref)
            if var.causality not in ("parameter", "input") or var.variability == "constant":
                raise ConfigurationError(f"cannot set {ref!r}: causality {var.causality!r}, variability {var.variability!r}"
                                         " (only parameters and unconnected inputs can be set)")
            if ref in fed:
                raise ConfigurationError(f"cannot set {ref!r}: it is an input connected to {fed[ref]!r}, which sets it at every step")
            rule = _type_rule(var.type, value)
            if rule:
                raise UsageError(f"cannot set {ref!r} to {value!r}: {var.type} {ref!r} {rule}")

    def _recorded(self, record):
        """Every output, or those ``record`` names: each entry an "instance.variable" (any
        causality) or else a shell pattern over the outputs ("plant.*", "*.tau[[]1]")."""
        everything = [(f"{n}.{v.name}", c, v) for n, c in self.components.items() for v in c.outputs]
        if record is None:
            return everything
        chosen = {}
        for entry in record:
            instance, _, variable = entry.partition(".")
            if instance in self.components and variable in self.components[instance].variables:
                chosen[entry] = (entry, *self._endpoint(entry))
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
            comp.set_value(var.name, value)
        for comp in self.components.values():
            comp.call("exitInitializationMode")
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
        self._stop.clear()
        self.result = result = Result(columns=self.columns)
        self._observers = list(observers) + ([_Keep(result)] if keep_rows else [])
        try:
            n = self.initialize() if self._steps is None else self._steps
            plan.bind(self._ops)
            for observer in self._observers:
                observer.started(result.columns, n, s.start_time, s.step)
            self._loop(s.start_time, s.step, n, result)
        except BaseException as exc:
            if result.stopped is None:
                result.stopped = str(exc) or type(exc).__name__
            raise
        finally:
            try:
                self.deliver()
                self.running = None
                for observer in self._observers:
                    observer.finished(result)
            finally:
                self.close()
        return result

    def deliver(self) -> None:
        """Hand the rows recorded since the last block to the observers (the loop does it every
        BLOCK rows and at the end; a watchdog may do it while a step hangs)."""
        with self._lock:
            self._take_block()
            block, self._pending = self._pending, []
        if block:
            self.result.count += len(block)
            self.result.last_time = block[-1][0]
            for observer in self._observers:
                observer.rows(block)

    def _loop(self, t0: float, h: float, n: int, result: Result) -> None:
        run = self._native_loop()
        if run is None:
            self._python_loop(t0, h, n, result)
        else:
            self._c_loop(run, t0, h, n, result)

    def _native_loop(self):
        """The C loop's entry point when this run uses it, else None."""
        if self.native is False or any(op.type != "Real" for op in self._ops):
            if self.native:
                raise UsageError("the C loop serves only systems whose connections and recorded variables are all Real")
            return None
        run, why = native.library()
        if run is None and self.native:
            raise UsageError(f"native=True, but {why}")
        return run

    def _take_block(self) -> None:
        """Move the rows the C loop completed since the last take into ``_pending``."""
        control, block = self._control, self._block
        if control is None or block is None:
            return
        rows, width, taken = block
        done = control.rows_done
        if done > taken:
            flat = rows[taken * width:done * width]
            self._pending.extend(zip(*[iter(flat)] * width))
            self._block = (rows, width, done)

    def _c_loop(self, run, t0: float, h: float, n: int, result: Result) -> None:
        """The same loop as _python_loop, in C (cosim/master/native/loop.c), BLOCK rows a call."""
        keep: list = []
        ops = (native.Op * max(1, len(self._ops)))()
        for i, op in enumerate(self._ops):
            f, c, vrs, m, values = op.call
            get = isinstance(op, plan.Get)
            slots = (ctypes.c_long * max(1, len(op.names)))(*([op.slot] if get else op.slots))
            keep.append(slots)
            ops[i] = native.Op(int(get), native.address(f, native.TRANSFER, keep), c.value, ctypes.addressof(vrs), m.value,
                               ctypes.addressof(values), ctypes.addressof(slots))
        comps = list(self.components.values())
        steppers = (native.Stepper * max(1, len(comps)))()
        for j, comp in enumerate(comps):
            steppers[j] = native.Stepper(native.address(comp.raw_function("fmi2DoStep"), native.STEP, keep), comp.pointer().value)
        self._stepping = [comp.instance for comp in comps]
        record = (ctypes.c_long * max(1, len(self._record_slots)))(*self._record_slots)
        width = 1 + len(self._record_slots)
        rows = (ctypes.c_double * (BLOCK * width))()
        slots = (ctypes.c_double * max(1, self._slot_count))()
        control = native.Control(running=-1)
        loop = native.Loop(ctypes.addressof(ops), len(self._ops), ctypes.addressof(steppers), len(comps), ctypes.addressof(slots),
                           ctypes.addressof(record), len(self._record_slots), ctypes.addressof(rows), BLOCK, 0, n, t0, h,
                           int(self.watch_steps), 0, ctypes.addressof(control))
        self._control = control
        if self._stop:
            control.stop = 1
        k = 0
        try:
            while True:
                with self._lock:
                    self._block = (rows, width, 0)
                k = run(ctypes.byref(loop))
                with self._lock:
                    self._take_block()
                    self._block = None
                if len(self._pending) >= BLOCK:
                    self.deliver()
                what = control.what
                loop.k0 = k
                if what == native.BLOCK_FULL:
                    loop.resume = 1
                    continue
                if what == native.DONE:
                    return
                t = t0 + control.k * h
                if what == native.STOPPED:
                    result.stopped = f"{self._stop[0] if self._stop else 'stopped'} at t = {t:.9g} s"
                    result.stop_requested = True
                    return
                if what == native.STEP_FAILED:
                    self._step_failed(comps[control.index], control.status, t, h, result)
                    return
                op = self._ops[control.index]
                if what == native.NOT_FINITE:
                    name, value = op.names[control.status], op.call.values[control.status]
                    raise FMUError(op.comp.instance, "fmi2GetReal", t, "fmi2OK", f"but {name} = {value!r} is not finite")
                self._failed(op.comp, f"fmi2{'Get' if isinstance(op, plan.Get) else 'Set'}Real", control.status, t)
        finally:
            with self._lock:
                self._take_block()
                self._control = self._block = None

    def _program(self) -> list[tuple]:
        """The plan's calls as the Python loop makes them."""
        return [(isinstance(op, plan.Get), *op.call, op.slot if isinstance(op, plan.Get) else op.slots, op.type, op)
                for op in self._ops]

    def _exchange(self, program: list[tuple], slots: list, t: float) -> None:
        """One communication point's transfers at time ``t``: every Get into ``slots``, every Set
        from them, in the plan's order."""
        finite = plan.finite
        for is_get, f, c, vrs, m, values, where, kind, op in program:
            if is_get:
                status = f(c, vrs, m, values)
                if status > Status.WARNING:
                    self._failed(op.comp, f"fmi2Get{op.type}", status, t)
                got = values[:]
                if kind == "Real":
                    if not finite(got):
                        name, value = next((n, v) for n, v in zip(op.names, got) if not math.isfinite(v))
                        raise FMUError(op.comp.instance, "fmi2GetReal", t, "fmi2OK", f"but {name} = {value!r} is not finite")
                elif kind == "Boolean":
                    got = [v != 0 for v in got]
                elif kind == "String":  # copied out now: the FMU's buffers are valid until its next call
                    got = [v.decode("utf-8", "replace") if v is not None else "" for v in got]
                slots[where:where + len(got)] = got
            else:
                values[:] = [slots[i] for i in where] if kind != "String" else [slots[i].encode("utf-8") for i in where]
                status = f(c, vrs, m, values)
                if status > Status.WARNING:
                    self._failed(op.comp, f"fmi2Set{op.type}", status, t)

    def _row(self, slots: list, t: float) -> tuple:
        return (t, *[slots[i] for i in self._record_slots])

    def _python_loop(self, t0: float, h: float, n: int, result: Result) -> None:
        """The hot loop: the plan's batched calls, then the steps.  A status other than fmi2OK or
        fmi2Warning leaves it for _failed, which names the fault; stop() ends it between two
        steps; with ``watch_steps``, ``running`` names the step under way."""
        program = self._program()
        exchange = self._exchange
        steppers = [(comp, comp.raw_function("fmi2DoStep"), comp.pointer()) for comp in self.components.values()]
        now, step = ctypes.c_double(), ctypes.c_double(h)
        slots = [0.0] * self._slot_count
        record = self._record_slots
        whole_row = record == list(range(self._slot_count))
        stop = self._stop
        watch = self.watch_steps
        lock = self._lock if watch else contextlib.nullcontext()  # a watchdog's deliver() may take the list meanwhile
        monotonic = time.monotonic
        for k in range(n + 1):
            t = t0 + k * h
            exchange(program, slots, t)
            row = (t, *slots) if whole_row else (t, *[slots[i] for i in record])  # tuples of floats: untracked by the GC
            with lock:
                self._pending.append(row)  # read anew at every row: deliver() hands over the list and starts another
            if len(self._pending) >= BLOCK:
                self.deliver()
            if stop:
                result.stopped = f"{stop[0]} at t = {t:.9g} s"
                result.stop_requested = True
                return
            if k < n:
                now.value = t
                for comp, do_step, c in steppers:
                    if watch:
                        self.running = (comp.instance, t, monotonic())
                    status = do_step(c, now, step, 1)
                    if watch:
                        self.running = None
                    if status > Status.WARNING:
                        self._step_failed(comp, status, t, h, result)
                        return

    @staticmethod
    def _failed(comp: Component, function: str, status: int, t: float):
        comp.time = t
        raise comp.status_error(function, status)

    def _step_failed(self, comp: Component, status: int, t: float, h: float, result: Result) -> None:
        """fmi2DoStep from ``t`` returned ``status`` > fmi2Warning: raises, unless the FMU asked to
        terminate, when the run ends normally (as FMPy ends it).

        fmi2Discard, per the standard: the FMU completed only part of the step.  If it reports
        fmi2Terminated (pythonfmu's FMUs always do after a refused step) and has logged no error,
        it wants the simulation to end, and the run ends there normally, with one more row at its
        last successful time when that lies within the step (read as every output is then; the
        components after it in this step did not step); otherwise a fixed-step master without
        rollback cannot continue, so the run stops with an error."""
        comp.time = t
        exc = comp.status_error("fmi2DoStep", status)
        if status != Status.DISCARD:
            raise exc
        terminate, last = comp.discard_details()
        where = f"; its last successful time is {last:.9g} s" if last is not None else ""
        if not terminate or comp.errors_logged:
            raise FMUError(comp.instance, "fmi2DoStep", t, "fmi2Discard",
                           (exc.detail or "the step was not completed") + where + "; a fixed-step master cannot repeat the step")
        result.terminated = True
        end = t
        if last is not None and t < last <= t + h * (1 + 1e-9):
            end = last
            slots = [0.0] * self._slot_count
            self._exchange(self._program(), slots, last)
            with self._lock:
                self._take_block()
                self._pending.append(self._row(slots, last))
        result.stopped = f"instance {comp.instance!r} asked to terminate at t = {end:.9g} s (its last successful time)" \
            if end == last else f"instance {comp.instance!r} asked to terminate at t = {t:.9g} s, refusing the step from there"

    def close(self) -> None:
        for comp in self.components.values():
            comp.free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


INT32 = (-(2**31), 2**31 - 1)  # fmi2Integer


def plain(value):
    """A NumPy scalar (np.int64, np.float32, np.bool_, np.str_) as the Python value it holds;
    anything else as it is.  Checked by duck type: the master does not import NumPy."""
    item = getattr(value, "item", None)
    if item is not None and hasattr(value, "dtype") and getattr(value, "shape", None) == ():
        return item()
    return value


def _type_rule(kind: str, value) -> str:
    """"" if ``value`` fits an FMI variable of type ``kind``, else the rule it breaks."""
    if kind == "Boolean":
        return "" if isinstance(value, bool) else "takes true or false"
    if kind in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not isinstance(value, int) or not INT32[0] <= value <= INT32[1]:
            return f"takes a whole number in [{INT32[0]}, {INT32[1]}]"
        return ""
    if kind == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return "takes a finite number"
        return ""
    return "" if isinstance(value, str) else "takes a string"


class _Keep(Observer):
    """Keeps every row in ``result.rows``: what a run returns by default."""

    def __init__(self, result: Result):
        self.extend = result.rows.extend

    def rows(self, block: list[tuple]) -> None:
        self.extend(block)
