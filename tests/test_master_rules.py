"""The master's rules, each at its boundary, in-process: the time grid (a whole number of steps,
within 1e-9 relative), the FMI types an override must fit (fmi2Integer is int32), what can be
recorded, and the observer protocol's call order (started, rows in blocks, finished, whatever the
end).  Expectations come from the FMI standard and the documented protocol, not from the code."""
import math
from typing import ClassVar

import pytest
from fmi_helpers import Spy

from cosim.master.errors import FMUError, UsageError
from cosim.master.execution import Master, Observer, _type_rule, step_count
from cosim.master.loops import BLOCK
from cosim.master.system import Connection, System

pytestmark = pytest.mark.usefixtures("each_loop")  # every test with the C loop and with the Python loop


@pytest.mark.parametrize("start, stop, step, n", [
    (0.0, 1.0, 0.1, 10),
    (1.0, 1.5, 0.1, 5),  # from a start other than 0
    (0.0, 0.001, 0.001, 1),  # one step is a run
    (0.0, 10000.00000001, 1.0, 10000),  # within 1e-9 of the stop time, relative to it
    (-2.0, -1.0, 0.25, 4),
    (0.0, 2147483647.0, 1.0, 2147483647),  # the most a run takes
])
def test_step_count_is_the_whole_number_of_steps(start, stop, step, n):
    assert step_count(start, stop, step) == n


@pytest.mark.parametrize("start, stop, step, words", [
    (0.0, 1.0, 0.0, "communication step 0.0 must be a finite number > 0"),
    (0.0, 1.0, -0.1, "communication step -0.1 must be a finite number > 0"),
    (0.0, 1.0, math.inf, "communication step inf must be a finite number > 0"),
    (0.0, 1.0, math.nan, "communication step nan must be a finite number > 0"),
    (1.0, 1.0, 0.1, "stop time 1.0 must be a finite number after the start time 1.0"),
    (1.0, 0.5, 0.1, "stop time 0.5 must be a finite number after the start time 1.0"),
    (0.0, math.inf, 0.1, "stop time inf must be a finite number after the start time 0.0"),
    (0.0, 0.0015, 0.001, "stop time 0.0015 is not a whole number of steps of 0.001 from 0.0"),
    (0.0, 0.5 + 1.5e-9, 0.5, "is not a whole number of steps of 0.5"),  # 1.5e-9 off: beyond 1e-9 (of max(1, |stop|))
    (0.0, 0.0004, 0.001, "stop time 0.0004 is not a whole number of steps of 0.001 from 0.0"),  # rounds to no step
    (0.0, 1e40, 0.001, "stop time 1e+40 is 1e+43 steps of 0.001 from 0.0: a run takes at most 2147483647 steps"),
    (0.0, 1e19, 1.0, "stop time 1e+19 is 1e+19 steps of 1.0 from 0.0: a run takes at most 2147483647 steps"),
    (0.0, 1e300, 1e-300, "stop time 1e+300 is inf steps of 1e-300 from 0.0: a run takes at most 2147483647 steps"),
    (0.0, 2147483648.0, 1.0, "is 2.15e+09 steps of 1.0 from 0.0: a run takes at most 2147483647 steps"),
])
def test_step_count_refuses_with_the_rule(start, stop, step, words):
    with pytest.raises(UsageError) as info:
        step_count(start, stop, step)
    assert words in str(info.value)


INTEGER_RULE = "takes a whole number in [-2147483648, 2147483647]"


@pytest.mark.parametrize("kind, value, rule", [
    ("Boolean", True, ""), ("Boolean", False, ""), ("Boolean", 1, "takes true or false"), ("Boolean", "true", "takes true or false"),
    ("Integer", 0, ""), ("Integer", -2**31, ""), ("Integer", 2**31 - 1, ""),
    ("Integer", 2**31, INTEGER_RULE), ("Integer", -2**31 - 1, INTEGER_RULE), ("Integer", True, INTEGER_RULE),
    ("Integer", 3.0, INTEGER_RULE), ("Integer", "3", INTEGER_RULE),
    ("Real", 1, ""), ("Real", -1.5, ""), ("Real", 1e308, ""),
    ("Real", True, "takes a finite number"), ("Real", math.inf, "takes a finite number"), ("Real", math.nan, "takes a finite number"),
    ("Real", "1.0", "takes a finite number"),
    ("String", "text", ""), ("String", "", ""), ("String", 1, "takes a string"), ("String", None, "takes a string"),
])
def test_an_override_must_fit_its_fmi_type(kind, value, rule):
    assert _type_rule(kind, value) == rule


def chain(toy_fmus, **changes):
    system = System(components={"src": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
                    connections=[Connection("src.y", "g.u")], parameters={"g.k": 2.0, "src.x0": 1.0}, stop_time=0.5, step=0.1)
    for name, value in changes.items():
        setattr(system, name, value)
    return system


def test_record_takes_any_variable_by_name_and_patterns_over_outputs(toy_fmus):
    with Master(chain(toy_fmus), record=["g.k", "src.*", "g.y", "src.y"]) as master:
        assert master.columns == ["time", "g.k", "src.y", "g.y"]  # in the order asked, each once
        result = master.run()
    assert result.column("g.k") == [2.0] * 6  # a parameter, recorded by its exact name
    with Master(chain(toy_fmus)) as master:
        assert master.columns == ["time", "src.y", "g.y"]  # by default every output
    for entry in ("g.nope", "nope.y", "*.u"):
        with pytest.raises(UsageError) as info:
            Master(chain(toy_fmus), record=[entry])
        assert str(info.value) == f"record {entry!r} names no variable and matches no output"


def test_record_takes_a_variable_whose_name_holds_a_dot(fmus, fmu_dir):
    from cosim.paper.system import paper_system

    system = paper_system("apidsm", fmu_dir)
    system.stop_time = 0.002
    with Master(system, record=["controller.nominal.m1"]) as master:
        declared = float(master.components["controller"].variable("nominal.m1").start)
        assert master.run().column("controller.nominal.m1") == [declared] * 3


class Log(Observer):
    def __init__(self):
        self.calls = []

    def started(self, columns, steps, start_time, step):
        self.calls.append(("started", list(columns), steps, start_time, step))

    def rows(self, block):
        self.calls.append(("rows", list(block)))

    def finished(self, result):
        self.calls.append(("finished", result))


def test_observers_get_started_every_row_once_in_blocks_then_finished(toy_fmus):
    log = Log()
    system = chain(toy_fmus, start_time=0.5, stop_time=0.5 + (BLOCK + 10) * 0.001, step=0.001)
    with Master(system) as master:
        result = master.run([log])
        assert master.running is None
    kinds = [c[0] for c in log.calls]
    assert kinds == ["started", "rows", "rows", "finished"]
    assert log.calls[0][1:] == (["time", "src.y", "g.y"], BLOCK + 10, 0.5, 0.001)
    assert len(log.calls[1][1]) == BLOCK and len(log.calls[2][1]) == 11
    assert log.calls[1][1] + log.calls[2][1] == result.rows and log.calls[3][1] is result
    assert result.count == BLOCK + 11 and result.last_time == result.rows[-1][0] and result.stopped is None
    assert [round(r[0], 9) for r in result.rows[:3]] == [0.5, 0.501, 0.502]


def test_without_keep_rows_the_observers_alone_get_the_rows(toy_fmus):
    log = Log()
    with Master(chain(toy_fmus)) as master:
        result = master.run([log], keep_rows=False)
    assert result.rows == [] and result.count == 6 and round(result.last_time, 12) == 0.5
    assert [round(r[0], 12) for r in log.calls[1][1]] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]


def test_after_a_fault_the_observers_have_every_row_and_finished(toy_fmus):
    log = Log()
    system = System(components={"clock": str(toy_fmus["Integrator"]), "bad": str(toy_fmus["Faulty"])},
                    connections=[Connection("clock.y", "bad.u")], parameters={"bad.mode": 5, "bad.fault_time": 0.3},
                    stop_time=1.0, step=0.1)
    with Master(system) as master:
        with pytest.raises(FMUError) as info:
            master.run([log])
    assert [c[0] for c in log.calls] == ["started", "rows", "finished"]
    assert [round(r[0], 12) for r in log.calls[1][1]] == [0.0, 0.1, 0.2, 0.3]
    assert log.calls[2][1] is master.result and master.result.stopped == str(info.value)


def test_stop_ends_the_run_after_the_step_under_way(toy_fmus):
    class StopAt(Observer):
        def __init__(self, master):
            self.master = master

        def rows(self, block):
            self.master.stop("enough")

    system = chain(toy_fmus, stop_time=(3 * BLOCK) * 0.001, step=0.001)
    with Master(system) as master:
        result = master.run([StopAt(master)])
    assert result.stop_requested and not result.terminated and result.count == BLOCK  # asked while its row was handed over
    assert result.stopped == f"enough at t = {result.rows[-1][0]:.9g} s"


@pytest.mark.parametrize("instance, function", [("src", "fmi2GetReal"), ("g", "fmi2SetReal"), ("g", "fmi2DoStep"), ("src", "fmi2DoStep")])
def test_fmi2warning_from_any_call_of_the_loop_lets_the_run_go_on_unchanged(toy_fmus, instance, function):
    with Master(chain(toy_fmus)) as master:
        expected = master.run()
    with Master(chain(toy_fmus)) as master:
        spy = Spy(master, instance, function, status=1)
        result = master.run()
    assert spy.calls >= 5 and result.rows == expected.rows and result.stopped is None


@pytest.mark.parametrize("instance, function, status", [("src", "fmi2GetReal", 3), ("g", "fmi2SetReal", 3), ("g", "fmi2SetReal", 2),
                                                         ("src", "fmi2GetReal", 4)])
def test_a_bad_status_from_a_transfer_stops_the_run_naming_the_call(toy_fmus, instance, function, status):
    names = {2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal"}
    with Master(chain(toy_fmus)) as master:
        Spy(master, instance, function, status=status, at=3)  # the 4th call: at t = 0.3
        with pytest.raises(FMUError) as info:
            master.run()
    exc = info.value
    assert (exc.instance, exc.function, exc.status) == (instance, function, names[status])
    assert exc.time == pytest.approx(0.3, abs=1e-12) and f"returned {names[status]} at t = 0.3 s" in str(exc)
    assert [round(r[0], 12) for r in master.result.rows] == [0.0, 0.1, 0.2]


def test_with_watch_steps_running_names_the_step_under_way_and_only_then(toy_fmus):
    import time

    with Master(chain(toy_fmus), watch_steps=True) as master:
        spy = Spy(master, "g", "fmi2DoStep")
        before = time.monotonic()
        master.run()
        assert master.running is None
    assert [(r[0], round(r[1], 12)) for r in spy.running] == [("g", round(0.1 * k, 12)) for k in range(5)]
    assert all(before <= r[2] <= time.monotonic() for r in spy.running)
    with Master(chain(toy_fmus)) as master:
        spy = Spy(master, "g", "fmi2DoStep")
        master.run()
    assert spy.running == [None] * 5  # not watched: nothing is kept up to date


def test_the_components_step_exactly_to_the_stop_time_and_are_told_it(toy_fmus, monkeypatch):
    from cosim.master.component import Component

    told = []
    real = Component.instantiate
    monkeypatch.setattr(Component, "instantiate", lambda self, start, stop: told.append((self.instance, start, stop)) or real(self, start, stop))
    class AtTheEnd(Observer):  # the run frees the FMUs when it ends: read them before that
        def finished(self, result):
            component = master.components["src"]
            self.after, = component.call("getReal", [component.variable("y").value_reference])

    at_the_end = AtTheEnd()
    with Master(chain(toy_fmus, start_time=0.2, stop_time=0.7)) as master:
        spy = Spy(master, "src", "fmi2DoStep")
        result = master.run([at_the_end])
    after = at_the_end.after
    assert told == [("src", 0.2, 0.2 + 5 * 0.1), ("g", 0.2, 0.2 + 5 * 0.1)]
    assert spy.calls == 5 and after == result.rows[-1][1]  # no step beyond the last row


def test_jacobi_reads_every_output_before_any_input_is_set_whatever_the_connection_order(toy_fmus):
    system = chain(toy_fmus)
    system.components["g2"] = str(toy_fmus["Gain"])
    system.connections = [Connection("src.y", "g.u"), Connection("g.y", "g2.u")]  # in dependency order this time
    system.parameters["g2.k"] = 3.0
    with Master(system, algorithm="jacobi") as master:
        r = master.run()
    x = [1.0 + 0.1 * k for k in range(6)]
    assert r.column("g.y") == pytest.approx([2 * v for v in x], rel=1e-15)
    assert r.column("g2.y") == pytest.approx([0.0] + [6 * v for v in x[:-1]], rel=1e-15)  # one step late: read before g.u was set


def test_the_algorithm_is_named_or_refused_with_the_choices(toy_fmus):
    with pytest.raises(UsageError) as info:
        Master(chain(toy_fmus), algorithm="euler")
    assert str(info.value) == "algorithm 'euler' is not one of ordered-jacobi, gauss-seidel, jacobi"
    with Master(chain(toy_fmus), algorithm="jacobi") as master:
        assert master.algorithm.name == "jacobi"


def test_jacobi_runs_a_feedthrough_cycle_that_ordered_jacobi_refuses(toy_fmus):
    """Jacobi reads every output of the previous point first, so a cycle of direct feedthrough is
    no algebraic loop for it: each gain sees the other's output one step late."""
    from cosim.master.errors import AlgebraicLoopError

    system = System(components={"a": str(toy_fmus["Gain"]), "b": str(toy_fmus["Gain"])},
                    connections=[Connection("a.y", "b.u"), Connection("b.y", "a.u")], parameters={"a.k": 2.0, "b.k": 3.0},
                    stop_time=0.3, step=0.1)
    with pytest.raises(AlgebraicLoopError) as info:
        Master(system)
    assert str(info.value) == ("algebraic loop (a cycle of direct feedthrough) through a.u -> a.y -> b.u -> b.y -> a.u. "
                               "Ways out: the Jacobi algorithm (--algorithm jacobi), which takes every connection one step late")
    with Master(system, algorithm="jacobi") as master:
        r = master.run()
    assert r.column("a.y") == [0.0] * 4 and r.column("b.y") == [0.0] * 4  # zero start inputs: the loop stays at rest


def test_an_unknown_instance_is_named_with_those_there_are(toy_fmus):
    system = chain(toy_fmus)
    system.connections = [Connection("nope.y", "g.u")]
    with pytest.raises(UsageError) as info:
        Master(system)
    assert str(info.value) == "'nope.y': no component named 'nope' (have src, g)"


@pytest.mark.parametrize("change, message", [
    (lambda s: s.parameters.update({"g.k": "text"}), "cannot set 'g.k' to 'text': Real 'g.k' takes a finite number"),
    (lambda s: s.parameters.update({"g.u": 1.0}), "cannot set 'g.u': it is an input connected to 'src.y', which sets it at every step"),
    (lambda s: s.parameters.update({"g.y": 1.0}),
     "cannot set 'g.y': causality 'output', variability 'continuous' (only parameters and unconnected inputs can be set)"),
])
def test_an_override_that_cannot_be_set_is_refused_before_anything_runs(toy_fmus, change, message):
    system = chain(toy_fmus)
    change(system)
    with pytest.raises(UsageError) as info:
        Master(system)
    assert str(info.value) == message


def test_an_unconnected_input_can_be_set(toy_fmus):
    system = chain(toy_fmus)
    system.connections = []
    system.parameters["g.u"] = 4.0
    with Master(system, record=["g.y"]) as master:
        assert master.run().column("g.y") == [8.0] * 6


def test_a_type_mismatch_between_connected_variables_is_named(toy_fmus):
    system = System(components={"s": str(toy_fmus["Faulty"]), "g": str(toy_fmus["Gain"])}, connections=[Connection("s.mode", "g.u")])
    with pytest.raises(UsageError) as info:
        Master(system)
    assert "source 's.mode' has causality 'parameter', must be 'output'" in str(info.value)


def test_stop_without_a_reason_says_stopped_and_an_interrupt_without_words_is_named(toy_fmus):
    class Stopper(Observer):
        def __init__(self, master, raise_it=False):
            self.master, self.raise_it = master, raise_it

        def started(self, columns, steps, start_time, step):
            if self.raise_it:
                raise KeyboardInterrupt()
            self.master.stop()

    with Master(chain(toy_fmus)) as master:
        result = master.run([Stopper(master)])
    assert result.stopped == "stopped at t = 0 s" and result.count == 1
    with Master(chain(toy_fmus)) as master:
        with pytest.raises(KeyboardInterrupt):
            master.run([Stopper(master, raise_it=True)])
    assert master.result.stopped == "KeyboardInterrupt"


def test_between_steps_nothing_is_running_and_rows_are_as_wide_as_the_columns(fmus, fmu_dir):
    from cosim.paper.system import paper_system

    seen = []

    class Look(Observer):
        def __init__(self, master):
            self.master = master

        def rows(self, block):
            seen.append((self.master.running, {len(r) for r in block}))

    system = paper_system("apidsm", fmu_dir)
    system.stop_time = 1.5  # more than one block
    with Master(system, watch_steps=True) as master:
        master.run([Look(master)])
        width = len(master.columns)
    assert seen == [(None, {width})] * len(seen) and len(seen) == 2


def test_a_component_whose_outputs_declare_no_dependencies_is_taken_as_feedthrough_from_every_input(toy_fmus, tmp_path):
    from fmi_helpers import edited_fmu

    blind = edited_fmu(toy_fmus["Gain"], tmp_path / "Gain.fmu", lambda xml: xml.replace(b' dependencies="1"', b"").replace(b' dependencies="2"', b""))
    system = chain(toy_fmus)
    system.components["g"] = str(blind)
    with Master(system) as master:
        r = master.run()
    assert r.column("g.y") == pytest.approx([2 * (1.0 + 0.1 * k) for k in range(6)], rel=1e-15)  # read after its input was set


def test_jacobi_reads_a_recorded_output_again_after_its_input_is_set(toy_fmus):
    """The recorded g.y rides along with the transfer read only if no input it depends on is set
    after that read; under Jacobi g.u is set after every read, so g.y is read again, fresh
    (inputs with names that differ from g's, so that only the right component counts)."""
    from test_reference_fmus import HERE

    if not HERE.is_dir():
        pytest.skip(f"the Reference FMUs are not at {HERE}")
    system = chain(toy_fmus)
    system.components["ft"] = str(HERE / "Feedthrough.fmu")
    system.connections = [Connection("src.y", "g.u"), Connection("g.y", "ft.Float64_continuous_input")]
    with Master(system, algorithm="jacobi", record=["g.y", "ft.Float64_continuous_output"]) as master:
        r = master.run()
    x = [1.0 + 0.1 * k for k in range(6)]
    assert r.column("g.y") == pytest.approx([2 * v for v in x], rel=1e-15)
    assert r.column("ft.Float64_continuous_output") == pytest.approx([0.0] + [2 * v for v in x[:-1]], rel=1e-15)


def test_an_algebraic_loop_is_named_without_what_hangs_off_it(toy_fmus):
    from cosim.master.errors import AlgebraicLoopError

    system = System(components={"a": str(toy_fmus["Gain"]), "b": str(toy_fmus["Gain"]), "c": str(toy_fmus["Gain"])},
                    connections=[Connection("b.y", "c.u"), Connection("a.y", "b.u"), Connection("b.y", "a.u")])
    with pytest.raises(AlgebraicLoopError) as info:
        Master(system)
    assert str(info.value).startswith("algebraic loop (a cycle of direct feedthrough) through a.u -> a.y -> b.u -> b.y -> a.u. ")


def test_an_algorithm_is_an_object_a_new_one_can_be_given(toy_fmus):
    from cosim.master import Jacobi, OrderedJacobi
    from cosim.master.algorithms import registry

    assert set(registry()) == {"ordered-jacobi", "gauss-seidel", "jacobi"}

    class Traced(OrderedJacobi):
        name = "traced"
        seen: ClassVar[list] = []

        def groups(self, links):
            self.seen.append(len(links))
            return super().groups(links)

    results = {}
    for algorithm in ("ordered-jacobi", Traced(), "jacobi", Jacobi()):
        with Master(chain(toy_fmus), algorithm=algorithm) as master:
            results[master.algorithm.name if isinstance(algorithm, str) else f"{master.algorithm.name} object"] = master.run().rows
    assert results["traced object"] == results["ordered-jacobi"] and results["jacobi object"] == results["jacobi"]
    assert Traced.seen == [1]  # one connection, one group


def counting(monkeypatch):
    """{"instantiate": n, "free": n} of the FMU instances made and freed (freeInstance reached)."""
    from cosim.master.component import Component

    counts = {"instantiate": 0, "free": 0}
    instantiate, free = Component.instantiate, Component.free

    def counted_instantiate(self, start, stop):
        counts["instantiate"] += 1
        return instantiate(self, start, stop)

    def counted_free(self):
        counts["free"] += self._instantiated
        return free(self)

    monkeypatch.setattr(Component, "instantiate", counted_instantiate)
    monkeypatch.setattr(Component, "free", counted_free)
    return counts


def test_initialize_then_run_instantiates_each_fmu_once_and_the_run_frees_them(toy_fmus, monkeypatch):
    counts = counting(monkeypatch)
    master = Master(chain(toy_fmus))
    assert master.initialize() == 5
    result = master.run()
    assert counts == {"instantiate": 2, "free": 2} and len(result.rows) == 6  # freed by the run itself, no `with` needed
    with pytest.raises(UsageError, match="has run already: a new run needs a new Master"):
        master.run()
    with pytest.raises(UsageError, match="initialized its FMUs already"):
        master.initialize()
    master.close()
    assert counts == {"instantiate": 2, "free": 2}


def test_a_run_that_fails_frees_every_instance_too(toy_fmus, monkeypatch):
    from cosim.master.errors import FMUError

    counts = counting(monkeypatch)
    master = Master(chain(toy_fmus))
    Spy(master, "g", "fmi2DoStep", status=3, at=2)
    with pytest.raises(FMUError):
        master.run()
    assert counts == {"instantiate": 2, "free": 2}


def test_a_freed_instance_is_refused_by_name_not_called(toy_fmus):
    master = Master(chain(toy_fmus))
    master.run()
    component = master.components["src"]
    with pytest.raises(UsageError, match="instance 'src' is not instantiated"):
        component.call("getReal", [component.variable("y").value_reference])
