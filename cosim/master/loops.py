"""The master's two loops, one communication point after another: in C (cosim/master/native)
for a plan whose transfers are all fmi2Real or fmi3Float64, else in Python; the same FMI calls in the same order,
the same rows, the same faults named the same way.  Each works on a Run (run.py): the plan, the
pending rows and their lock, the stop requests, the step under way; it touches nothing of the
Master's."""
from __future__ import annotations

import contextlib
import ctypes
import math
import time
from typing import TYPE_CHECKING

from . import algorithms, kinds, native, plan
from .component import Component, Status
from .errors import FMUError, UsageError

if TYPE_CHECKING:
    from .execution import Result
    from .run import Run

BLOCK = 1024  # rows handed to the observers at a time


def run_loop(run: Run, t0: float, h: float, n: int, result: Result) -> None:
    if not algorithms.native(run.algorithm):
        if run.native:
            raise UsageError(f"the C loop runs only algorithms that leave the exchange and the step to the plan; "
                             f"{getattr(run.algorithm, 'name', run.algorithm)!r} makes its own (native=False or None)")
        algorithm_loop(run, t0, h, n, result)
        return
    entry = native_entry(run)
    if entry is None:
        python_loop(run, t0, h, n, result)
    else:
        c_loop(run, entry, t0, h, n, result)

def _kind(op):
    return op.comp.variable(op.names[0]).kind


def native_entry(run: Run):
    """The C loop's entry point when this run uses it, else None."""
    if run.native is False or any(_kind(op).family != "Float64" for op in run.ops):
        if run.native:
            raise UsageError("the C loop serves only systems whose connections and recorded variables are all Real "
                             "(FMI 2.0) or Float64 (FMI 3.0)")
        return None
    entry, why = native.library()
    if entry is None and run.native:
        raise UsageError(f"native=True, but {why}")
    return entry

def c_loop(run: Run, entry, t0: float, h: float, n: int, result: Result) -> None:
    """The same loop as python_loop, in C (cosim/master/native/loop.c), BLOCK rows a call."""
    keep: list = []
    ops = (native.Op * max(1, len(run.ops)))()
    for i, op in enumerate(run.ops):
        call = op.call
        get, standard = isinstance(op, plan.Get), op.comp.standard
        slots = (ctypes.c_long * max(1, len(call.values)))(*([op.slot] if get else op.slots))
        keep.append(slots)
        ops[i] = native.Op(int(get), native.address(call.function, standard.transfer_prototype, keep), call.component.value,
                           ctypes.addressof(call.vrs), call.count.value, ctypes.addressof(call.values), ctypes.addressof(slots),
                           standard.loop_flag, len(call.values))
    comps = list(run.components)
    steppers = (native.Stepper * max(1, len(comps)))()
    for j, comp in enumerate(comps):
        step = comp.raw_function(comp.function_name("doStep"))
        steppers[j] = comp.standard.stepper(native.address(step, comp.standard.step_prototype, keep), comp.pointer().value,
                                            comp.step_outputs)
    run.stepping = [comp.instance for comp in comps]
    record = (ctypes.c_long * max(1, len(run.record_slots)))(*run.record_slots)
    width = 1 + len(run.record_slots)
    rows = (ctypes.c_double * (BLOCK * width))()
    slots = (ctypes.c_double * max(1, run.slot_count))()
    control = native.Control(running=-1)
    loop = native.Loop(ctypes.addressof(ops), len(run.ops), ctypes.addressof(steppers), len(comps), ctypes.addressof(slots),
                       ctypes.addressof(record), len(run.record_slots), ctypes.addressof(rows), BLOCK, 0, n, t0, h,
                       int(run.watch_steps), 0, ctypes.addressof(control))
    run.control = control
    if run.stops:
        native.request_stop(control)
    k = 0
    try:
        while True:
            with run.lock:
                run.block = (rows, width, 0)
            k = entry(ctypes.byref(loop))
            with run.lock:
                run.take_block()
                run.block = None
            if len(run.pending) >= BLOCK:
                run.deliver()
            what = control.what
            loop.k0 = k
            if what == native.BLOCK_FULL:
                loop.resume = 1
                continue
            if what == native.DONE:
                return
            t = t0 + control.k * h
            if what == native.STOPPED:
                result.stopped = f"{run.stops[0] if run.stops else 'stopped'} at t = {t:.9g} s"
                result.stop_requested = True
                return
            if what == native.STEP_FAILED:
                step_failed(run, comps[control.index], control.status, t, h, result)
                return
            op = run.ops[control.index]
            if what == native.NOT_FINITE:
                not_finite(op, op.call.values[:], t)
            raise_failure(op.comp, op.call.name, control.status, t)
    finally:
        with run.lock:
            run.take_block()
            run.control = run.block = None

def program_of(run: Run) -> list[tuple]:
    """The plan's calls as the Python loop makes them."""
    return [(isinstance(op, plan.Get), op.call.function, op.call.component, op.call.vrs, op.call.count, op.call.values,
             op.call.tail, op.slot if isinstance(op, plan.Get) else op.slots, _kind(op), op) for op in run.ops]


def element_names(op) -> list[str]:
    """The names of the values an op moves, an array's elements each."""
    return [e for name in op.names for e in kinds.element_names(name, op.comp.variable(name).shape)]


def not_finite(op, values, t: float):
    name, value = next((n, v) for n, v in zip(element_names(op), values) if not math.isfinite(v))
    raise FMUError(op.comp.instance, op.call.name, t, Status.OK.label_in(op.comp.fmi_version), f"but {name} = {value!r} is not finite")


def _get_binary(op, t: float) -> list:
    call = op.call
    status = call.function(call.component, call.vrs, call.count, call.sizes, call.values, *call.tail)
    if status > Status.WARNING:
        raise_failure(op.comp, call.name, status, t)
    return [ctypes.string_at(pointer, size) if pointer else b"" for pointer, size in zip(call.values, call.sizes)]


def _set_binary(op, data: list, t: float) -> None:
    call = op.call
    buffers = [ctypes.create_string_buffer(bytes(d), max(1, len(d))) for d in data]  # alive until the call returns
    for i, (buffer, d) in enumerate(zip(buffers, data)):
        call.values[i] = ctypes.cast(buffer, ctypes.POINTER(ctypes.c_uint8))
        call.sizes[i] = len(d)
    status = call.function(call.component, call.vrs, call.count, call.sizes, call.values, *call.tail)
    if status > Status.WARNING:
        raise_failure(op.comp, call.name, status, t)


def exchange(run: Run, program: list[tuple], slots: list, t: float) -> None:
    """One communication point's transfers at time ``t``: every Get into ``slots``, every Set
    from them, in the plan's order."""
    finite = plan.finite
    for is_get, f, c, vrs, m, values, tail, where, kind, op in program:
        python = kind.python
        if is_get:
            if python is bytes:
                got = _get_binary(op, t)
            else:
                status = f(c, vrs, m, values, *tail)
                if status > Status.WARNING:
                    raise_failure(op.comp, op.call.name, status, t)
                got = values[:]
                if python is float:
                    if not finite(got):
                        not_finite(op, got, t)
                elif python is bool:
                    got = [v != 0 for v in got]
                elif python is str:  # copied out now: the FMU's buffers are valid until its next call
                    got = [v.decode("utf-8", "replace") if v is not None else "" for v in got]
            slots[where:where + len(got)] = got
        elif python is bytes:
            _set_binary(op, [slots[i] for i in where], t)
        else:
            values[:] = [slots[i] for i in where] if python is not str else [slots[i].encode("utf-8") for i in where]
            status = f(c, vrs, m, values, *tail)
            if status > Status.WARNING:
                raise_failure(op.comp, op.call.name, status, t)

def row_of(run: Run, slots: list, t: float) -> tuple:
    return (t, *[slots[i] for i in run.record_slots])

def stepper_of(comp: Component) -> tuple:
    """How the Python loops step ``comp``: its raw DoStep, its pointer, what DoStep takes after
    the time and the step (FMI 3.0's outputs), and FMI 3.0's (terminateSimulation, earlyReturn)
    or None."""
    return (comp.raw_function(comp.function_name("doStep")), comp.pointer(), comp.step_arguments(),
            comp.standard.asked(comp.step_outputs))


def step_ended(run: Run, comp: Component, status: int, asked, t: float, h: float, result: Result) -> None:
    """The step of ``comp`` from ``t`` returned ``status`` above fmi2Warning, or asked to end or
    returned early (``asked``): step_failed with what it says."""
    step_failed(run, comp, status if status > Status.WARNING else native.RETURNED_EARLY if asked[1].value
                else native.TERMINATE_ASKED, t, h, result)


def python_loop(run: Run, t0: float, h: float, n: int, result: Result) -> None:
    """The hot loop: the plan's batched calls, then the steps.  A status other than fmi2OK or
    fmi2Warning leaves it for raise_failure or step_failed, which name the fault; stop() ends it
    between two steps; with ``watch_steps``, ``running`` names the step under way."""
    program = program_of(run)
    steppers = [(comp, *stepper_of(comp)) for comp in run.components]
    now, step = ctypes.c_double(), ctypes.c_double(h)
    slots = [0.0] * run.slot_count
    record = run.record_slots
    whole_row = record == list(range(run.slot_count))
    stop = run.stops
    watch = run.watch_steps
    lock = run.lock if watch else contextlib.nullcontext()  # a watchdog's deliver() may take the list meanwhile
    monotonic = time.monotonic
    for k in range(n + 1):
        t = t0 + k * h
        exchange(run, program, slots, t)
        row = (t, *slots) if whole_row else (t, *[slots[i] for i in record])  # tuples of floats: untracked by the GC
        with lock:
            run.pending.append(row)  # read anew at every row: deliver() hands over the list and starts another
        if len(run.pending) >= BLOCK:
            run.deliver()
        if stop:
            result.stopped = f"{stop[0]} at t = {t:.9g} s"
            result.stop_requested = True
            return
        if k < n:
            now.value = t
            for comp, do_step, c, outputs, asked in steppers:
                if watch:
                    run.python_running = (comp.instance, t, monotonic())
                status = do_step(c, now, step, 1, *outputs)
                if watch:
                    run.python_running = None
                if status > Status.WARNING or (asked is not None and (asked[0].value or asked[1].value)):
                    step_ended(run, comp, status, asked, t, h, result)
                    return

def raise_failure(comp: Component, function: str, status: int, t: float):
    """Raise the FMUError of ``function`` of ``comp`` returning ``status`` at ``t`` (it always raises; step_failed may end the run normally instead)."""
    comp.time = t
    raise comp.status_error(function, status)

def step_failed(run: Run, comp: Component, status: int, t: float, h: float, result: Result) -> None:
    """fmi2DoStep from ``t`` returned ``status`` > fmi2Warning: raises, unless the FMU asked to
    terminate, when the run ends normally (as FMPy ends it).

    fmi2Discard, per the standard: the FMU completed only part of the step.  If it reports
    fmi2Terminated (pythonfmu's FMUs always do after a refused step) and has logged no error,
    it wants the simulation to end, and the run ends there normally, with one more row at its
    last successful time when that lies within the step (read as every output is then; the
    components after it in this step did not step); otherwise a fixed-step master without
    rollback cannot continue, so the run stops with an error."""
    comp.time = t
    function = comp.function_name("doStep")
    if status == native.TERMINATE_ASKED:  # fmi3OK with terminateSimulation: the run ends where the FMU stopped
        end_as_asked(run, comp, t, h, result, comp.step_outputs[3].value)
        return
    if status == native.RETURNED_EARLY:
        last = comp.step_outputs[3].value
        raise FMUError(comp.instance, function, t, Status.OK.label_in(comp.fmi_version),
                       f"but it returned early (at t = {last:.9g} s), which this master does not allow (earlyReturnAllowed = false): "
                       "the FMU breaks the standard")
    exc = comp.status_error(function, status)
    if status != Status.DISCARD:
        raise exc
    terminate, last = comp.discard_details()
    where = f"; its last successful time is {last:.9g} s" if last is not None else ""
    if not terminate or comp.log.errors:
        raise FMUError(comp.instance, function, t, Status.DISCARD.label_in(comp.fmi_version),
                       (exc.detail or "the step was not completed") + where + "; a fixed-step master cannot repeat the step")
    end_as_asked(run, comp, t, h, result, last)


def end_as_asked(run: Run, comp: Component, t: float, h: float, result: Result, last: float | None) -> None:
    """``comp``, stepping from ``t``, asked to end the simulation: the run ends normally, with one
    more row at its last successful time when that lies within the step (read as every output is
    then; the components after it in this step did not step), as FMPy ends a run there."""
    result.terminated = True
    end = t
    if last is not None and t < last <= t + h * (1 + 1e-9):
        end = last
        slots = [0.0] * run.slot_count
        exchange(run, program_of(run), slots, last)
        with run.lock:
            run.take_block()
            run.pending.append(row_of(run, slots, last))
    result.stopped = f"instance {comp.instance!r} asked to terminate at t = {end:.9g} s (its last successful time)" \
        if end == last else f"instance {comp.instance!r} asked to terminate at t = {t:.9g} s, refusing the step from there"


class RunEnded(Exception):
    """A component asked to end the run, which ends normally (raised by Point.step, caught by the loop)."""


class Point:
    """One communication point as an algorithm's ``exchange`` and ``step`` see it
    (cosim/master/algorithms.py): ``k`` (0 at the run's first point), ``t``, ``h``; ``ops``, the
    plan's transfers in the algorithm's order (cosim.master.plan: a Get reads ``names`` of
    ``comp`` into ``slots[slot:]``, a Set writes ``slots[i] for i in slots`` of the op to its
    ``names``, an array's elements each a slot); ``slots``, the values last moved; ``components``,
    in stepping order.  What is recorded is read from ``slots`` after ``exchange``."""

    def __init__(self, run: Run, h: float, result: Result):
        self.run, self.h, self.result = run, h, result
        self.k, self.t = 0, 0.0
        self.ops, self.components = run.ops, run.components
        self.slots = [0.0] * run.slot_count
        self.program = program_of(run)
        self.entries = {id(op): entry for op, entry in zip(run.ops, self.program)}
        self.steppers = {id(comp): stepper_of(comp) for comp in run.components}
        self.now, self.step_size = ctypes.c_double(), ctypes.c_double(h)

    def read(self, op: plan.Get) -> list:
        """Make the Get ``op``: its values, also left in ``slots``."""
        exchange(self.run, [self.entries[id(op)]], self.slots, self.t)
        return self.slots[op.slot:op.slot + sum(op.comp.variable(name).size for name in op.names)]

    def write(self, op: plan.Set, values: list | None = None) -> None:
        """Make the Set ``op``: from ``values`` (one per slot of the op) when given, else from ``slots``."""
        slots = self.slots
        if values is not None:
            if len(values) != len(op.slots):
                raise UsageError(f"{len(values)} values for the {len(op.slots)} of {op.comp.instance}.{', '.join(op.names)}")
            slots = list(slots)
            for i, value in zip(op.slots, values):
                slots[i] = value
        exchange(self.run, [self.entries[id(op)]], slots, self.t)

    def transfer_all(self) -> None:
        """Every op of the plan, in order."""
        exchange(self.run, self.program, self.slots, self.t)

    def step(self, comp: Component) -> None:
        """``comp``'s step from ``t`` to ``t + h``; a failure raises as in the other loops, and a
        component that asks to end the run ends it (RunEnded)."""
        do_step, c, outputs, asked = self.steppers[id(comp)]
        self.now.value = self.t
        run, t, h = self.run, self.t, self.h
        if run.watch_steps:
            run.python_running = (comp.instance, t, time.monotonic())
        status = do_step(c, self.now, self.step_size, 1, *outputs)
        if run.watch_steps:
            run.python_running = None
        if status > Status.WARNING or (asked is not None and (asked[0].value or asked[1].value)):
            step_ended(run, comp, status, asked, t, h, self.result)
            raise RunEnded

    def step_all(self) -> None:
        """Every component's step, in order."""
        for comp in self.components:
            self.step(comp)


def algorithm_loop(run: Run, t0: float, h: float, n: int, result: Result) -> None:
    """The Python loop for an algorithm that makes its own exchange or step: the same rows,
    stops and faults as python_loop, each communication point on a Point."""
    algorithm, point = run.algorithm, Point(run, h, result)
    record = run.record_slots
    for k in range(n + 1):
        point.k, point.t = k, t0 + k * h
        algorithm.exchange(point)
        with run.lock:
            run.pending.append((point.t, *[point.slots[i] for i in record]))
        if len(run.pending) >= BLOCK:
            run.deliver()
        if run.stops:
            result.stopped = f"{run.stops[0]} at t = {point.t:.9g} s"
            result.stop_requested = True
            return
        if k < n:
            try:
                algorithm.step(point)
            except RunEnded:
                return
