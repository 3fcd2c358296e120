"""The bodies a run drives (run.py), one communication point after another: the C block loop
(cosim/master/native) for a plan whose transfers are all fmi2Real or fmi3Float64, the plan loop in
Python for any other, and the algorithm loop for an algorithm that makes its own exchange or step.
The same FMI calls in the same order, the same rows, the same faults named the same way.  Each
takes the Run, hands its rows to ``run.add``, and returns an Outcome (or raises the FMUError of a
fault); what a component's step says is read once, in ``step_outcome``."""
from __future__ import annotations

import ctypes
import math

from . import algorithms, kinds, native, plan
from .component import Component, Status
from .errors import FMUError, UsageError
from .run import BLOCK, Outcome, Run


def body_for(run: Run):
    """The loop that runs ``run``: the algorithm loop for an algorithm of its own making, else the
    C block loop where it serves the plan (and the Master allows it), else the plan loop."""
    if not algorithms.native(run.algorithm):
        if run.native:
            raise UsageError(f"the C loop runs only algorithms that leave the exchange and the step to the plan; "
                             f"{getattr(run.algorithm, 'name', run.algorithm)!r} makes its own (native=False or None)")
        return algorithm_loop
    entry = native_entry(run)
    if entry is None:
        return plan_loop
    return lambda run: c_loop(run, entry)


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


def c_loop(run: Run, entry) -> Outcome:
    """The plan loop's calls, in C (cosim/master/native/loop.c), BLOCK rows a call."""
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
        step = comp.step_function()
        steppers[j] = comp.standard.stepper(native.address(step, comp.standard.step_prototype, keep), comp.pointer().value,
                                            comp.step_outputs)
    run.stepping = [comp.instance for comp in comps]
    record = (ctypes.c_long * max(1, len(run.record_slots)))(*run.record_slots)
    width = 1 + len(run.record_slots)
    rows = (ctypes.c_double * (BLOCK * width))()
    slots = (ctypes.c_double * max(1, run.slot_count))()
    control = native.Control(running=-1)
    t0, h, n = run.t0, run.h, run.n
    loop = native.Loop(ctypes.addressof(ops), len(run.ops), ctypes.addressof(steppers), len(comps), ctypes.addressof(slots),
                       ctypes.addressof(record), len(run.record_slots), ctypes.addressof(rows), BLOCK, 0, n, t0, h,
                       int(run.watch_steps), 0, ctypes.addressof(control))
    try:
        while True:
            run.attach(control, (rows, width, 0))
            loop.k0 = entry(ctypes.byref(loop))
            run.detach()  # the block's rows into the run's pending ones
            if len(run.pending) >= BLOCK:
                run.deliver()
            what = control.what
            if what == native.BLOCK_FULL:
                loop.resume = 1
                continue
            if what == native.DONE:
                return Outcome("done", t0 + n * h)
            t = t0 + control.k * h
            if what == native.STOPPED:
                return Outcome("stopped", t)
            if what == native.STEP_FAILED:
                return step_outcome(run, comps[control.index], control.status, t)
            op = run.ops[control.index]
            if what == native.NOT_FINITE:
                not_finite(op, op.call.values[:], t)
            raise_failure(op.comp, op.call.name, control.status, t)
    finally:
        run.detach()


def program_of(run: Run) -> list[tuple]:
    """The plan's calls as the Python loops make them."""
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


def exchange(program: list[tuple], slots: list, t: float) -> None:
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


class Stepper:
    """How the Python loops step one component: its raw DoStep, its pointer, what DoStep takes
    after the time and the step (FMI 3.0's outputs), and FMI 3.0's (terminateSimulation,
    earlyReturn) or None; ``step(t)`` returns None, or the Outcome of a step that ends the run
    (a fault raises)."""

    def __init__(self, run: Run, comp: Component):
        self.run, self.comp = run, comp
        self.do_step, self.pointer = comp.step_function(), comp.pointer()
        self.outputs, self.asked = comp.step_arguments(), comp.standard.asked(comp.step_outputs)
        self.now, self.size = ctypes.c_double(), ctypes.c_double(run.h)

    def step(self, t: float) -> Outcome | None:
        run = self.run
        self.now.value = t
        if run.watch_steps:
            run.watch(self.comp.instance, t)
        status = self.do_step(self.pointer, self.now, self.size, 1, *self.outputs)
        if run.watch_steps:
            run.watch(None)
        return self.judge(status, t)

    def judge(self, status: int, t: float) -> Outcome | None:
        """What the step from ``t`` that returned ``status`` means: None (go on), or its Outcome."""
        asked = self.asked
        if status > Status.WARNING or (asked is not None and (asked[0].value or asked[1].value)):
            return step_outcome(self.run, self.comp, status if status > Status.WARNING else native.RETURNED_EARLY if asked[1].value
                                else native.TERMINATE_ASKED, t)
        return None


def plan_loop(run: Run) -> Outcome:
    """The plan's batched calls, then the steps, at every point; stop() ends it between two
    points (after the row of the first)."""
    program = program_of(run)
    steppers = [Stepper(run, comp) for comp in run.components]
    slots = [0.0] * run.slot_count
    record = run.record_slots
    whole_row = record == list(range(run.slot_count))
    stops, add = run.stops, run.add
    t0, h, n = run.t0, run.h, run.n
    if run.watch_steps:  # each step told to the watchdog: Stepper.step
        stepping = [(stepper.step, None, None, None, None) for stepper in steppers]
    else:  # the raw calls inline, the hot path: a step that asks for more is the Stepper's to judge
        stepping = [(None, s.do_step, s.pointer, s.outputs, s) for s in steppers]
    now, size = ctypes.c_double(), ctypes.c_double(h)
    for k in range(n + 1):
        t = t0 + k * h
        exchange(program, slots, t)
        add((t, *slots) if whole_row else (t, *[slots[i] for i in record]))  # tuples of floats: untracked by the GC
        if stops:
            return Outcome("stopped", t)
        if k < n:
            now.value = t
            for watched, do_step, pointer, outputs, stepper in stepping:
                if watched is not None:
                    ended = watched(t)
                    if ended is not None:
                        return ended
                    continue
                status = do_step(pointer, now, size, 1, *outputs)
                if status > Status.WARNING or stepper.asked is not None:
                    ended = stepper.judge(status, t)
                    if ended is not None:
                        return ended
    return Outcome("done", t0 + n * h)


def raise_failure(comp: Component, function: str, status: int, t: float):
    """Raise the FMUError of ``function`` of ``comp`` returning ``status`` at ``t``."""
    raise comp.status_error(function, status, t)


def step_outcome(run: Run, comp: Component, status: int, t: float) -> Outcome:
    """DoStep of ``comp`` from ``t`` returned ``status`` > fmi2Warning, or (FMI 3.0) asked to end
    or returned early (native.TERMINATE_ASKED, RETURNED_EARLY): the Outcome of an FMU that asked
    to terminate (the run ends normally, as FMPy ends it), else the FMUError raised.

    fmi2Discard, per the standard: the FMU completed only part of the step.  If it reports
    fmi2Terminated (pythonfmu's FMUs always do after a refused step) and has logged no error,
    it wants the simulation to end, and the run ends there normally, with one more row at its
    last successful time when that lies within the step (read as every output is then; the
    components after it in this step did not step); otherwise a fixed-step master without
    rollback cannot continue, so the run stops with an error."""
    function = comp.function_name("doStep")
    if status == native.TERMINATE_ASKED:  # fmi3OK with terminateSimulation: the run ends where the FMU stopped
        return ended(run, comp, t, comp.step_outputs[3].value)
    if status == native.RETURNED_EARLY:
        last = comp.step_outputs[3].value
        raise FMUError(comp.instance, function, t, Status.OK.label_in(comp.fmi_version),
                       f"but it returned early (at t = {last:.9g} s), which this master does not allow (earlyReturnAllowed = false): "
                       "the FMU breaks the standard")
    exc = comp.step_error(status, t)
    if status != Status.DISCARD:
        raise exc
    terminate, last = comp.discard_details()
    where = f"; its last successful time is {last:.9g} s" if last is not None else ""
    if not terminate or comp.log.errors:
        raise FMUError(comp.instance, function, t, Status.DISCARD.label_in(comp.fmi_version),
                       (exc.detail or "the step was not completed") + where + "; a fixed-step master cannot repeat the step")
    return ended(run, comp, t, last)


def ended(run: Run, comp: Component, t: float, last: float | None) -> Outcome:
    """``comp``, stepping from ``t``, asked to end the run: the row at its last successful time
    when that lies within the step (read as every output is then), as FMPy ends a run there."""
    if last is not None and t < last <= t + run.h * (1 + 1e-9):
        slots = [0.0] * run.slot_count
        exchange(program_of(run), slots, last)
        return Outcome("ended", t, comp.instance, last, (last, *[slots[i] for i in run.record_slots]))
    return Outcome("ended", t, comp.instance, last)


class RunEnded(Exception):
    """A component asked to end the run (raised by Point.step, caught by algorithm_loop)."""

    def __init__(self, outcome: Outcome):
        super().__init__(outcome.instance)
        self.outcome = outcome


class Point:
    """One communication point as an algorithm's ``exchange`` and ``step`` see it
    (cosim/master/algorithms/): ``k`` (0 at the run's first point), ``t``, ``h``; ``ops``, the
    plan's transfers in the algorithm's order (cosim.master.plan: a Get reads ``names`` of
    ``comp`` into ``slots[slot:]``, a Set writes ``slots[i] for i in slots`` of the op to its
    ``names``, an array's elements each a slot); ``slots``, the values last moved; ``components``,
    in stepping order.  What is recorded is read from ``slots`` after ``exchange``."""

    def __init__(self, run: Run):
        self.run, self.h = run, run.h
        self.k, self.t = 0, run.t0
        self.ops, self.components = run.ops, run.components
        self.slots = [0.0] * run.slot_count
        self.program = program_of(run)
        self.entries = {id(op): entry for op, entry in zip(run.ops, self.program)}
        self.steppers = {id(comp): Stepper(run, comp) for comp in run.components}

    def read(self, op: plan.Get) -> list:
        """Make the Get ``op``: its values, also left in ``slots``."""
        exchange([self.entries[id(op)]], self.slots, self.t)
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
        exchange([self.entries[id(op)]], slots, self.t)

    def transfer_all(self) -> None:
        """Every op of the plan, in order."""
        exchange(self.program, self.slots, self.t)

    def step(self, comp: Component) -> None:
        """``comp``'s step from ``t`` to ``t + h``; a failure raises as in the other loops, and a
        component that asks to end the run ends it (RunEnded)."""
        outcome = self.steppers[id(comp)].step(self.t)
        if outcome is not None:
            raise RunEnded(outcome)

    def step_all(self) -> None:
        """Every component's step, in order."""
        for comp in self.components:
            self.step(comp)


def algorithm_loop(run: Run) -> Outcome:
    """The Python loop for an algorithm that makes its own exchange or step: the same rows,
    stops and faults as the plan loop, each communication point on a Point."""
    algorithm, point = run.algorithm, Point(run)
    record = run.record_slots
    for k in range(run.n + 1):
        point.k, point.t = k, run.t0 + k * run.h
        algorithm.exchange(point)
        run.add((point.t, *[point.slots[i] for i in record]))
        if run.stops:
            return Outcome("stopped", point.t)
        if k < run.n:
            try:
                algorithm.step(point)
            except RunEnded as ended_run:
                return ended_run.outcome
    return Outcome("done", run.t0 + run.n * run.h)
