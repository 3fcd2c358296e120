"""The master facing FMUs that misbehave: each fault is named (instance, FMI function, time),
what was recorded before it is kept, and the host process survives."""
import math
import tempfile

import pytest

from cosim.master import Master
from cosim.master.errors import FMUError
from cosim.master.system import Connection, System

pytestmark = pytest.mark.usefixtures("each_loop")  # every test with the C loop and with the Python loop


def faulty_system(toy_fmus, mode, fault_time=0.3):
    return System(
        components={"clock": str(toy_fmus["Integrator"]), "bad": str(toy_fmus["Faulty"])},
        connections=[Connection("clock.y", "bad.u")],
        parameters={"bad.mode": mode, "bad.fault_time": fault_time},
        stop_time=1.0,
        step=0.1,
    )


def run_until_fault(system):
    """The FMUError a run of ``system`` ends in, and the master's result so far."""
    with Master(system) as master:
        with pytest.raises(FMUError) as info:
            master.run()
    return info.value, master.result


@pytest.mark.parametrize(
    "mode, function, status, words",
    [
        (1, "fmi2DoStep", "fmi2Error", "the slave raised RuntimeError: unannounced"),
        (2, "fmi2GetReal", "fmi2OK", "y = nan is not finite"),
        (5, "fmi2DoStep", "fmi2Error", "announced error"),
    ],
)
def test_a_fault_is_named_and_the_recorded_rows_are_kept(toy_fmus, mode, function, status, words, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the FMUs are extracted here, and removed
    exc, partial = run_until_fault(faulty_system(toy_fmus, mode))
    assert list(tmp_path.iterdir()) == []
    assert (exc.instance, exc.function, exc.status) == ("bad", function, status)
    assert math.isclose(exc.time, 0.3, abs_tol=1e-12)
    assert words in str(exc) and "'bad'" in str(exc) and "t = 0.3" in str(exc)
    rows = partial.rows
    last = 0.2 if mode == 2 else 0.3  # a NaN output is caught while sampling t = 0.3
    assert [round(r[0], 12) for r in rows] == [round(0.1 * k, 12) for k in range(round(last / 0.1) + 1)]
    assert all(math.isfinite(x) for row in rows for x in row)
    assert partial.stopped == str(exc) and partial.count == len(rows) and partial.last_time == rows[-1][0]


def test_after_a_slaves_exception_the_master_frees_the_instance_and_the_process_lives_on(toy_fmus):
    """A slave that raises is fmi2Error (pythonfmu's library would say fmi2Fatal and release the
    slave, so that freeing it corrupts the interpreter): the master frees the instance.  Several
    such runs in a row, with garbage collection between, leave this process sound."""
    import gc

    for _ in range(5):
        exc, _ = run_until_fault(faulty_system(toy_fmus, 1, fault_time=0.0))
        assert (exc.function, exc.status) == ("fmi2DoStep", "fmi2Error")
        assert "the slave raised" in str(exc) and "\n" not in str(exc) and "Traceback" not in str(exc)  # one line ...
        assert "Traceback (most recent call last)" in exc.logged and exc.logged in exc.__notes__[0]  # ... the traceback beside it
        gc.collect()
    [dict(a=list(range(10))) for _ in range(10_000)]
    gc.collect()
    with Master(faulty_system(toy_fmus, 0)) as master:  # and the same FMU still works in it
        result = master.run()
    assert [round(r[0], 12) for r in result.rows] == [round(0.1 * k, 12) for k in range(11)] and result.stopped is None
    assert [round(v, 12) for v in result.column("bad.y")] == [round(0.1 * k, 12) for k in range(11)]


def test_a_refused_step_that_asks_to_terminate_ends_the_run_normally(toy_fmus):
    """fmi2Discard plus fmi2Terminated = the FMU asks to end the simulation (FMI 2.0, 4.2.3);
    pythonfmu reports fmi2Terminated after every refused step."""
    with Master(faulty_system(toy_fmus, 3)) as master:
        result = master.run()
    assert result.terminated and "'bad' asked to terminate at t = 0.3" in result.stopped
    assert [round(r[0], 12) for r in result.rows] == [0.0, 0.1, 0.2, 0.3]


def test_a_discard_without_terminated_stops_the_run_with_an_error(toy_fmus, monkeypatch):
    """A fixed-step master without rollback cannot repeat a partial step.  pythonfmu cannot
    answer fmi2Terminated = false, so the status query is replaced here."""
    from cosim.master.component import Component

    monkeypatch.setattr(Component, "discard_details", lambda self: (False, 0.3))
    exc, partial = run_until_fault(faulty_system(toy_fmus, 3))
    assert (exc.instance, exc.function, exc.status) == ("bad", "fmi2DoStep", "fmi2Discard")
    assert "last successful time is 0.3 s" in str(exc) and "cannot repeat the step" in str(exc)
    assert round(partial.rows[-1][0], 12) == 0.3


def test_a_refused_step_with_an_error_logged_is_not_a_normal_end(fmus, tmp_path):
    """Our slaves on pythonfmu's own library refuse to step (fmi2Discard) after an error; the
    logged error tells the master that this is no request to terminate."""
    from fmi_helpers import on_pythonfmus_library

    bare = on_pythonfmus_library(fmus["TwoLinkArm"], tmp_path)
    system = System(components={"arm": str(bare)}, connections=[], parameters={"arm.m1": -1.0}, stop_time=0.01, step=1e-3)
    exc, _ = run_until_fault(system)
    assert (exc.function, exc.status) == ("fmi2DoStep", "fmi2Discard") and "parameter m1 = -1.0" in str(exc)


def test_after_fmi2Fatal_the_master_calls_nothing_more_on_that_instance(toy_fmus, monkeypatch):
    """The standard: after fmi2Fatal no function may be called, fmi2FreeInstance included (a
    slave that logs a fatal error makes its call fmi2Fatal)."""
    from fmpy.fmi2 import FMU2Slave

    calls = []
    for name in ("terminate", "freeInstance"):
        original = getattr(FMU2Slave, name)
        monkeypatch.setattr(FMU2Slave, name, lambda self, *a, _f=original, _n=name: (calls.append((self.instanceName, _n)), _f(self, *a))[1])
    exc, _ = run_until_fault(faulty_system(toy_fmus, 7))
    assert exc.status == "fmi2Fatal" and "beyond repair" in str(exc)
    assert ("clock", "freeInstance") in calls and not [c for c in calls if c[0] == "bad"], calls


def test_a_warning_answered_while_an_output_is_computed_makes_fmi2GetReal_return_fmi2Warning(toy_fmus, new_instance):
    """FMI 2.0: the status of a call is the one the slave answered for it; the value is valid."""
    import ctypes

    inst = new_instance(toy_fmus["Faulty"], "warns").initialize({"mode": 6, "fault_time": 0.0})
    try:
        vr, value = (ctypes.c_uint * 1)(inst.vr["y"]), (ctypes.c_double * 1)()
        inst.fmu.dll.fmi2GetReal(inst.fmu.component, vr, 1, value)
        assert inst.fmu.dll.fmi2DoStep(inst.fmu.component, 0.0, 0.1, 1) == 0  # y is stale now
        inst.log.clear()
        status = inst.fmu.dll.fmi2GetReal(inst.fmu.component, vr, 1, value)
        assert status == 1 and value[0] == 0.1  # fmi2Warning, and y = t
        assert [s for s, m in inst.log if "only approximate" in m] == [1]
        assert inst.fmu.dll.fmi2GetReal(inst.fmu.component, vr, 1, value) == 0  # fresh now: nothing computed, nothing logged
    finally:
        inst.free()


def test_a_discard_from_an_fmu_that_cannot_say_its_last_time_is_named_without_it(toy_fmus, monkeypatch):
    from cosim.master.component import Component

    monkeypatch.setattr(Component, "discard_details", lambda self: (False, None))
    exc, _partial = run_until_fault(faulty_system(toy_fmus, 3))
    assert str(exc) == ("instance 'bad': fmi2DoStep returned fmi2Discard at t = 0.3 s: the step was not completed; "
                        "a fixed-step master cannot repeat the step")


def test_a_warning_from_a_read_does_not_stop_the_run(toy_fmus):
    """fmi2Warning from fmi2GetReal (Faulty mode 6 warns whenever it computes y) is a valid value:
    both loops go on to the stop time with every row, y the time."""
    with Master(faulty_system(toy_fmus, 6, fault_time=0.0)) as master:
        result = master.run()
    assert result.stopped is None and len(result.rows) == 11
    assert result.column("bad.y") == pytest.approx([0.1 * k for k in range(11)], abs=1e-12)
