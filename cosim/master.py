"""The fixed-step co-simulation master.  It knows only FMI: everything about a component comes
from its modelDescription.xml through fmpy.

At each communication point t_k = t0 + k*h (k an integer, so the stop time is hit exactly):
  gauss-seidel: connections are transferred in dependency order, so a direct-feedthrough
                output is read only after the inputs it depends on were set;
  jacobi:       every connected output is read first, then every input is set;
then the outputs are recorded and every component steps from t_k to t_k+1.
"""
from __future__ import annotations

import contextlib
import fnmatch
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass

from . import archive, plan
from .component import Component
from .errors import ConfigurationError, CosimError, FMUError, UsageError
from .ordering import order_connections
from .system import Connection, System

ALGORITHMS = ("gauss-seidel", "jacobi")


def step_count(start: float, stop: float, step: float, round_stop: bool = False) -> int:
    if not (math.isfinite(step) and step > 0.0):
        raise UsageError(f"communication step {step!r} must be a finite number > 0")
    if not (math.isfinite(stop) and stop > start):
        raise UsageError(f"stop time {stop!r} must be a finite number after the start time {start!r}")
    n = round((stop - start) / step)
    if not round_stop and abs(start + n * step - stop) > 1e-9 * max(1.0, abs(stop)):
        raise UsageError(f"stop time {stop!r} is not a whole number of steps of {step!r} from {start!r}")
    return max(n, 1)


@dataclass
class Result:
    """Recorded samples: ``time`` and one list per column name "instance.variable"."""

    columns: list[str]
    rows: list[tuple]  # one tuple per recorded communication point: (time, value, ...)
    stopped: str | None = None  # why the run ended early, if it did
    terminated: bool = False  # it ended early because an FMU asked to terminate (not an error)

    def column(self, name: str) -> list[float]:
        j = self.columns.index(name)
        return [row[j] for row in self.rows]


class Master:
    """``step_timeout``: a wall-clock limit in seconds for one fmi2DoStep.  A call into an FMU
    cannot be abandoned, so when the limit passes, a watchdog thread hands the rows recorded so far
    and the fault to ``on_timeout``, removes the temporary folders and ends the process (exit code
    124): no hang, nothing lost, nothing left behind."""

    def __init__(self, system: System, algorithm: str = "gauss-seidel", record: list[str] | None = None,
                 step_timeout: float | None = None, on_timeout=None):
        if algorithm not in ALGORITHMS:
            raise UsageError(f"algorithm {algorithm!r} is not one of {', '.join(ALGORITHMS)}")
        if step_timeout is not None and not (math.isfinite(step_timeout) and step_timeout > 0):
            raise UsageError(f"step timeout {step_timeout!r} must be a finite number of seconds > 0")
        self.system = system
        self.algorithm = algorithm
        self.step_timeout = step_timeout
        self.on_timeout = on_timeout or _report_timeout
        self.components: dict[str, Component] = {}
        try:
            for name, path in system.components.items():
                self.components[name] = Component(name, path)
            self._check_connections()
            order = order_connections(self.components, system.connections) if algorithm == "gauss-seidel" else system.connections
            self._links = [(*self._endpoint(c.src), *self._endpoint(c.dst)) for c in order]
            self.recorded = self._recorded(record)
            self._ops, self._record_slots, self._slot_count = plan.build(self._links, self.recorded, algorithm)
        except BaseException:
            self.close()
            raise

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
        for ref, value in self.system.parameters.items():
            comp, var = self._endpoint(ref)
            if var.causality not in ("parameter", "input") or var.variability == "constant":
                raise ConfigurationError(f"cannot set {ref!r}: causality {var.causality!r}, variability {var.variability!r}")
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

    def run(self, round_stop: bool = False, progress=None) -> Result:
        s = self.system
        n = step_count(s.start_time, s.stop_time, s.step, round_stop)
        result = Result(columns=["time"] + [ref for ref, _, _ in self.recorded], rows=[])
        for comp in self.components.values():
            comp.instantiate(s.start_time, s.start_time + n * s.step)
        for ref, value in s.parameters.items():
            comp, var = self._endpoint(ref)
            comp.set_value(var.name, value)
        for comp in self.components.values():
            comp.call("exitInitializationMode")
        plan.bind(self._ops)
        interrupted: list = []
        watch = [math.inf, None]  # deadline of the step under way, and which step it is
        with _sigint_sets(interrupted), _Watchdog(self, watch, result):
            try:
                self._loop(s.start_time, s.step, n, result, progress, interrupted, watch if self.step_timeout else None)
            except (CosimError, KeyboardInterrupt) as exc:
                result.stopped = str(exc) or type(exc).__name__
                exc.partial_result = result
                raise
        return result

    def _loop(self, t0: float, h: float, n: int, result: Result, progress, interrupted: list, watch) -> None:
        """The hot loop: the plan's batched calls, then the steps.  A status other than fmi2OK or
        fmi2Warning leaves it for _failed, which names the fault; Ctrl-C (``interrupted``) ends it
        between two steps; ``watch`` (with a step timeout) holds the running step's deadline."""
        limit = self.step_timeout
        program = [(isinstance(op, plan.Get), *op.call, op.slot if isinstance(op, plan.Get) else op.slots, op)
                   for op in self._ops]
        steppers = [(comp, comp.fmu.dll.fmi2DoStep, comp.fmu.component) for comp in self.components.values()]
        slots = [0.0] * self._slot_count
        record = self._record_slots
        everything = record == list(range(self._slot_count))
        rows = result.rows
        finite = plan.finite
        for k in range(n + 1):
            t = t0 + k * h
            for is_get, f, c, vrs, m, values, where, op in program:
                if is_get:
                    status = f(c, vrs, m, values)
                    if status > 1:
                        self._failed(op.comp, f"fmi2Get{op.type}", status, t)
                    got = values[:]
                    if op.type == "Real" and not finite(got):
                        name, value = next((n, v) for n, v in zip(op.names, got) if not math.isfinite(v))
                        raise FMUError(op.comp.instance, "fmi2GetReal", t, "fmi2OK", f"but {name} = {value!r} is not finite")
                    slots[where:where + m] = got
                else:
                    values[:] = [slots[i] for i in where]
                    status = f(c, vrs, m, values)
                    if status > 1:
                        self._failed(op.comp, f"fmi2Set{op.type}", status, t)
            rows.append((t, *slots) if everything else (t, *[slots[i] for i in record]))  # tuples of floats: untracked by the GC
            if interrupted:
                raise KeyboardInterrupt(f"interrupted (SIGINT) at t = {t:.9g} s, after recording it")
            if k < n:
                for comp, do_step, c in steppers:
                    if watch is not None:
                        watch[1] = (comp, t)
                        watch[0] = time.monotonic() + limit
                    status = do_step(c, t, h, 1)
                    if watch is not None:
                        watch[0] = math.inf
                    if status > 1 and not self._step_failed(comp, status, t, result):
                        return
            if progress:
                progress(k, n)

    @staticmethod
    def _failed(comp: Component, function: str, status: int, t: float):
        comp.time = t
        raise comp.status_error(function, status)

    def _step_failed(self, comp: Component, status: int, t: float, result: Result) -> bool:
        """fmi2DoStep returned ``status`` > fmi2Warning.  Returns False when the FMU asked to
        terminate (the run ends normally), raises otherwise.

        fmi2Discard, per the standard: the FMU completed only part of the step.  If it reports
        fmi2Terminated (pythonfmu's FMUs always do after a refused step) and has logged no error,
        it wants the simulation to end, and the run ends there normally; otherwise a fixed-step
        master without rollback cannot continue, so the run stops with an error."""
        comp.time = t
        exc = comp.status_error("fmi2DoStep", status)
        if exc.status != "fmi2Discard":
            raise exc
        terminate, last = comp.discard_details()
        where = f"; its last successful time is {last:.9g} s" if last is not None else ""
        if terminate and not comp.errors_logged:
            result.stopped = f"instance {comp.instance!r} asked to terminate at t = {t:.9g} s{where}"
            result.terminated = True
            return False
        raise FMUError(comp.instance, "fmi2DoStep", t, "fmi2Discard",
                       (exc.detail or "the step was not completed") + where + "; a fixed-step master cannot repeat the step")

    def close(self) -> None:
        for comp in self.components.values():
            comp.free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@contextlib.contextmanager
def _sigint_sets(flag: list):
    """During a run, Ctrl-C only raises a flag that the loop checks between steps: an exception
    raised inside an FMU's own Python code would reach pythonfmu as a fatal error."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: flag.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


INT32 = (-(2**31), 2**31 - 1)  # fmi2Integer


def _type_rule(kind: str, value) -> str:
    """"" if ``value`` fits an FMI variable of type ``kind``, else the rule it breaks."""
    if kind == "Boolean":
        return "" if isinstance(value, bool) else "takes true or false"
    if kind == "Integer":
        if isinstance(value, bool) or not isinstance(value, int) or not INT32[0] <= value <= INT32[1]:
            return f"takes a whole number in [{INT32[0]}, {INT32[1]}]"
        return ""
    if kind == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return "takes a finite number"
        return ""
    return "" if isinstance(value, str) else "takes a string"


class _Watchdog:
    """With a step timeout: a thread that ends the process when one fmi2DoStep overruns it."""

    def __init__(self, master: Master, watch: list, result: Result):
        self.master, self.watch, self.result = master, watch, result
        self.done = threading.Event()
        self.thread = None

    def __enter__(self):
        if self.master.step_timeout is not None:
            self.thread = threading.Thread(target=self._run, name="cosim-step-watchdog", daemon=True)
            self.thread.start()
        return self

    def _run(self) -> None:
        limit = self.master.step_timeout
        while not self.done.wait(min(0.05, limit / 4)):
            if time.monotonic() > self.watch[0]:
                comp, t = self.watch[1]
                fault = FMUError(comp.instance, "fmi2DoStep", t, "no return",
                                 f"the step from t = {t:.9g} s did not return within --step-timeout {limit:g} s")
                self.result.stopped = str(fault)
                try:
                    self.master.on_timeout(fault, self.result)
                finally:
                    archive.remove_all_temporary()
                    sys.stderr.flush()
                    os._exit(124)

    def __exit__(self, *exc):
        self.done.set()
        if self.thread is not None:
            self.thread.join()


def _report_timeout(fault: FMUError, result: Result) -> None:
    print(f"cosim: error: {fault}", file=sys.stderr)
