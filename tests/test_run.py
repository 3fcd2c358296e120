"""A run's state (cosim/master/run.py), which the loops work on and the master reads: rows handed
on once each and in order, the C loop's completed rows taken from its buffer by count, a stop
request and the step under way through the C loop's atomics."""
import ctypes

import pytest

from cosim.master import native
from cosim.master.run import Run


def a_run(handed: list) -> Run:
    return Run(["plant", "controller"], [], [0, 1], 2, [], handed.append)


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
    run.stop()  # no C loop running: nothing to tell
    run.python_running = ("plant", 0.5, 12.0)
    assert run.running == ("plant", 0.5, 12.0)
    run.control = native.Control(running=-1)
    run.stepping = ["plant", "controller"]
    assert run.running is None
    run.control.running, run.control.running_t, run.control.running_since = 1, 0.25, 99.0
    assert run.running == ("controller", 0.25, 99.0)
    run.stop()
    assert run.control.stop == 1
