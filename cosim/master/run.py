"""One run's state, shared by the loop that steps it (loops.py) and the master that hands its rows
on (execution.py): the plan's calls and slots, the rows recorded and not yet handed on, their
lock, the C loop's control block and row buffer while it runs, the stop requests and the step
under way.  The loop reads and writes only this; the master reads it, and gives it the function
that hands a block of rows to the observers, so neither module calls back into the other."""
from __future__ import annotations

import threading
from collections.abc import Callable

from . import native


class Run:
    """``ops``, ``record_slots``, ``slot_count``: the plan (cosim.master.plan.build).
    ``components``: the instances in stepping order.  ``stops``: the reasons stop() was given,
    shared with the Master.  ``hand_on``: called with each block of rows, under no lock of ours
    but in row order.  ``watch_steps``: keep ``running`` up to date for a watchdog.  ``native``:
    the Master's choice of loop (None, True, False).  ``algorithm``: the one whose plan this is
    (cosim.master.algorithms), which owns each communication point."""

    def __init__(self, components: list, ops: list, record_slots: list[int], slot_count: int, stops: list[str],
                 hand_on: Callable[[list], None], watch_steps: bool = False, native: bool | None = None, algorithm=None):
        self.components = components
        self.algorithm = algorithm
        self.ops, self.record_slots, self.slot_count = ops, record_slots, slot_count
        self.stops = stops
        self.hand_on = hand_on
        self.watch_steps, self.native = watch_steps, native
        self.pending: list[tuple] = []  # rows recorded and not yet handed on
        self.lock = threading.RLock()  # over pending and block: the loop's, or a watchdog's deliver()
        self.control = None  # the C loop's control block while it runs
        self.block = None  # (its row buffer, row width, rows of the buffer already taken)
        self.stepping: list[str] = []  # the C loop's components by index: their instance names
        self.python_running: tuple | None = None  # the Python loop's step under way, with watch_steps

    def stop(self) -> None:
        """Ask the C loop, if it runs, to end after the step in progress (the Python loop reads
        ``stops`` itself)."""
        control = self.control
        if control is not None:
            native.request_stop(control)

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
            self.hand_on(block)
