"""One run, owned by one object: the time grid (t0, h, n), the stop requests, the rows recorded and
not yet handed on (and their lock), the C loop's row buffer while it runs, the step under way, and
the Result.  A loop (loops.py) is a body the run drives: it advances over the communication
points, hands each row to ``add``, and returns an Outcome saying how it ended (or raises the
FMUError of a fault); it writes nothing else.  The run turns the outcome into the Result's words.
The master (execution.py) makes the run and gives it the function that hands a block of rows to
the observers, so no module here calls back into the other."""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from . import native

BLOCK = 1024  # rows handed to the observers at a time


@dataclass(frozen=True)
class Column:
    """One recorded column as the FMUs declare it: ``name`` ("time" or "instance.variable", an
    array's element each), ``unit``, ``description``, ``kind`` (cosim.master.kinds; None for the
    time) and ``constant``, whether its value stays that of the first row through the run."""

    name: str
    unit: str | None
    description: str
    kind: object
    constant: bool


@dataclass
class Result:
    """What a run recorded: ``columns`` ("time", then "instance.variable"), ``rows`` (one tuple
    per communication point, when the run keeps them), ``count`` rows recorded in all."""

    columns: list[str]
    rows: list[tuple] = field(default_factory=list)
    units: list[str | None] = field(default_factory=list)  # of each column, "s" for the time
    count: int = 0
    last_time: float | None = None  # the time of the last recorded row
    last_row: tuple | None = None  # the last recorded row itself (kept whether or not the rows are)
    stopped: str | None = None  # why the run ended early, if it did (a stopped run's last row is at the time it names)
    terminated: bool = False  # it ended early because an FMU asked to terminate (not an error)
    stop_requested: bool = False  # it ended early because stop() was called

    def column(self, name: str) -> list:
        j = self.columns.index(name)
        return [row[j] for row in self.rows]


@dataclass(frozen=True)
class Outcome:
    """How a loop ended: ``what`` is "done" (every point), "stopped" (a stop request, after the
    row at ``t``) or "ended" (``instance``, stepping from ``t``, asked to end the run: at its last
    successful time ``last`` when that lies within the step, its ``row`` read there; else
    refusing the step from ``t``)."""

    what: str
    t: float
    instance: str = ""
    last: float | None = None
    row: tuple | None = None


class Run:
    """``ops``, ``record_slots``, ``slot_count``: the plan (cosim.master.plan.build).
    ``components``: the instances in stepping order.  ``t0``, ``h``, ``n``: the grid, t_k = t0 +
    k*h for k = 0..n.  ``hand_on``: called with each block of rows, under no lock of ours but in
    row order.  ``watch_steps``: keep ``running`` up to date for a watchdog.  ``native``: the
    Master's choice of loop (None, True, False).  ``algorithm``: the one whose plan this is
    (cosim.master.algorithms), which owns each communication point."""

    def __init__(self, components: list, ops: list, record_slots: list[int], slot_count: int, result: Result,
                 hand_on: Callable[[list], None], watch_steps: bool = False, native: bool | None = None, algorithm=None,
                 t0: float = 0.0, h: float = 1.0, n: int = 0):
        self.components = components
        self.algorithm = algorithm
        self.ops, self.record_slots, self.slot_count = ops, record_slots, slot_count
        self.result = result
        self.t0, self.h, self.n = t0, h, n
        self.stops: list[str] = []  # the reasons stop() was given; a loop reads it between two points
        self.hand_on = hand_on
        self.watch_steps, self.native = watch_steps, native
        self.pending: list[tuple] = []  # rows recorded and not yet handed on
        self.lock = threading.RLock()  # over pending and block: the loop's, or a watchdog's deliver()
        self.control = None  # the C loop's control block while it runs
        self.block = None  # (its row buffer, row width, rows of the buffer already taken)
        self.stepping: list[str] = []  # the C loop's components by index: their instance names
        self.python_running: tuple | None = None  # the Python loop's step under way, with watch_steps

    def stop(self, reason: str) -> None:
        """End the run after the step in progress: the Python loops read ``stops``, the C loop is
        asked through its control block."""
        self.stops.append(reason)
        control = self.control
        if control is not None:
            native.request_stop(control)

    def drive(self, body: Callable[[Run], Outcome]) -> None:
        """Run ``body`` over the grid and write how it ended into the Result; a fault raises, its
        words the Result's ``stopped``."""
        try:
            outcome = body(self)
        except BaseException as exc:
            self.failed(exc)
            raise
        finally:
            self.python_running = None
        self.end_with(outcome)

    def failed(self, exc: BaseException) -> None:
        """The run ended on ``exc`` (in its body, or before it: the master's initialization): its words the Result's
        ``stopped``, unless the run had already said why it stopped."""
        if self.result.stopped is None:
            self.result.stopped = str(exc) or type(exc).__name__

    def watch(self, instance: str | None, t: float = 0.0) -> None:
        """With ``watch_steps``: the Python loops' doStep of ``instance`` from ``t`` begins (None: it ended)."""
        self.python_running = (instance, t, time.monotonic()) if instance is not None else None

    def end_with(self, outcome: Outcome) -> None:
        """Write how the run ended (``outcome``) into the Result."""
        result, t = self.result, outcome.t
        if outcome.what == "stopped":
            result.stopped = f"{self.stops[0] if self.stops else 'stopped'} at t = {t:.9g} s"
            result.stop_requested = True
        elif outcome.what == "ended":
            result.terminated = True
            if outcome.row is not None:
                with self.lock:
                    self.take_block()
                    self.pending.append(outcome.row)
            end = outcome.last if outcome.row is not None else t
            said = " (its last successful time)" if end == outcome.last else ", refusing the step from there"
            result.stopped = f"instance {outcome.instance!r} asked to terminate at t = {end:.9g} s{said}"

    # -- what the loops call ----------------------------------------------------------------
    def add(self, row: tuple) -> None:
        """A recorded row; a block of them handed on when it is full.  Under the lock only with
        ``watch_steps``: only a watchdog's thread delivers while the loop runs."""
        if self.watch_steps:
            with self.lock:  # read anew at every row: deliver() hands over the list and starts another
                self.pending.append(row)
        else:
            self.pending.append(row)
        if len(self.pending) >= BLOCK:
            self.deliver()

    def attach(self, control, block) -> None:
        """The C loop's control block and row buffer, while it runs (for stop and deliver)."""
        with self.lock:
            self.control, self.block = control, block
        if self.stops:
            native.request_stop(control)

    def detach(self) -> None:
        with self.lock:
            self.take_block()
            self.control = self.block = None

    @property
    def running(self) -> tuple | None:
        """With ``watch_steps``: (instance, t, monotonic start) of the doStep under way, else None."""
        control = self.control
        if control is not None:
            j, t, since = native.running(control)
            return (self.stepping[j], t, since) if j >= 0 else None
        return self.python_running

    def take_block(self) -> None:
        """Move the rows the C loop completed since the last take into ``pending`` (under ``lock``).
        The C loop writes a row whole before it counts it in ``rows_done``, read with acquire."""
        control, block = self.control, self.block
        if control is None or block is None:
            return
        rows, width, taken = block
        done = native.rows_done(control)
        if done > taken:
            flat = rows[taken * width:done * width]
            self.pending.extend(zip(*[iter(flat)] * width))
            self.block = (rows, width, done)

    def deliver(self) -> None:
        """Hand the rows recorded since the last block on (the loop does it every BLOCK rows and
        at the end; a watchdog may do it while a step hangs)."""
        with self.lock:
            self.take_block()
            block, self.pending = self.pending, []
            if block:
                result = self.result
                result.count += len(block)
                result.last_time, result.last_row = block[-1][0], block[-1]
        if block:
            self.hand_on(block)
