"""A run (cosim/master/run.py), which owns its state and drives a loop's body: rows handed on once
each and in order (a block when full), the C loop's completed rows taken from its buffer by
count, a stop request and the step under way through the C loop's atomics, and each outcome a
body returns turned into the Result's words (a fault's too)."""
import ctypes

import pytest

from cosim.master import native
from cosim.master.run import BLOCK, Outcome, Result, Run


def a_run(handed: list) -> Run:
    return Run(["plant", "controller"], [], [0, 1], 2, Result(["time", "a", "b"]), handed.append, t0=0.0, h=0.1, n=10)


def test_deliver_hands_the_pending_rows_on_once_in_order_and_nothing_when_there_are_none():
    handed = []
    run = a_run(handed)
    run.deliver()
    assert handed == []
    run.pending.extend([(0.0, 1.0, 2.0), (0.1, 3.0, 4.0)])
    run.deliver()
    run.pending.append((0.2, 5.0, 6.0))
    run.deliver()
    run.deliver()
    assert handed == [[(0.0, 1.0, 2.0), (0.1, 3.0, 4.0)], [(0.2, 5.0, 6.0)]] and run.pending == []


@pytest.fixture
def loop_library():
    entry, why = native.library()
    if entry is None:
        pytest.skip(f"no C loop here: {why}")


@pytest.mark.usefixtures("loop_library")
def test_the_rows_the_c_loop_counts_are_taken_from_its_buffer_once_each():
    handed = []
    run = a_run(handed)
    width = 3
    rows = (ctypes.c_double * (4 * width))(*range(12))
    run.control = native.Control(running=-1)
    run.block = (rows, width, 0)
    run.control.rows_done = 2
    run.deliver()
    run.control.rows_done = 3
    run.deliver()
    run.deliver()
    assert handed == [[(0.0, 1.0, 2.0), (3.0, 4.0, 5.0)], [(6.0, 7.0, 8.0)]]
    run.block = None
    run.control.rows_done = 4
    run.deliver()
    assert len(handed) == 2  # no buffer: nothing to take


@pytest.mark.usefixtures("loop_library")
def test_a_stop_and_the_step_under_way_go_through_the_c_loops_control():
    run = a_run([])
    run.stop("first")  # no C loop running: the Python loops read the reason
    assert run.stops == ["first"]
    run.python_running = ("plant", 0.5, 12.0)
    assert run.running == ("plant", 0.5, 12.0)
    run.control = native.Control(running=-1)
    run.stepping = ["plant", "controller"]
    assert run.running is None
    run.control.running, run.control.running_t, run.control.running_since = 1, 0.25, 99.0
    assert run.running == ("controller", 0.25, 99.0)
    run.stop("again")
    assert run.control.stop == 1 and run.stops == ["first", "again"]


def test_rows_added_are_handed_on_a_block_at_a_time():
    handed = []
    run = a_run(handed)
    for k in range(BLOCK + 3):
        run.add((k * 0.1, 1.0, 2.0))
    assert [len(block) for block in handed] == [BLOCK] and len(run.pending) == 3
    run.deliver()
    assert [len(block) for block in handed] == [BLOCK, 3] and [row[0] for block in handed for row in block] == [k * 0.1 for k in range(BLOCK + 3)]


@pytest.mark.parametrize("outcome, stopped, terminated, requested, extra", [
    (Outcome("done", 1.0), None, False, False, None),
    (Outcome("stopped", 0.3), "Ctrl-C at t = 0.3 s", False, True, None),
    (Outcome("ended", 0.3, "plant", 0.35, (0.35, 1.0, 2.0)), "instance 'plant' asked to terminate at t = 0.35 s (its last successful time)",
     True, False, (0.35, 1.0, 2.0)),
    (Outcome("ended", 0.3, "plant", 0.3), "instance 'plant' asked to terminate at t = 0.3 s (its last successful time)", True, False, None),
    (Outcome("ended", 0.3, "plant"), "instance 'plant' asked to terminate at t = 0.3 s, refusing the step from there", True, False, None),
])
def test_a_bodys_outcome_becomes_the_results_words(outcome, stopped, terminated, requested, extra):
    run = a_run([])
    run.stops.append("Ctrl-C")
    run.drive(lambda r: outcome)
    result = run.result
    assert (result.stopped, result.terminated, result.stop_requested) == (stopped, terminated, requested)
    assert run.pending == ([extra] if extra else [])


def test_a_fault_in_the_body_is_the_results_words_and_is_raised_on():
    run = a_run([])

    def body(r):
        r.python_running = ("plant", 0.2, 1.0)
        raise RuntimeError("it broke")

    with pytest.raises(RuntimeError, match="it broke"):
        run.drive(body)
    assert run.result.stopped == "it broke" and run.running is None  # no step is left under way for a watchdog
