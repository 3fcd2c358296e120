"""The master's algorithms own each communication point (cosim/master/algorithms/): ordered Jacobi
and Jacobi leave the exchange and the step to the plan and may run in the C loop; the sequential
Gauss-Seidel, one file of the registry, steps the components one after another in the Python loop,
judged against a loop written by hand on fmpy and by the invariant its scheme (symplectic Euler on
an oscillator) keeps; an algorithm written in a file of its own
(tests/algorithms/extrapolating_jacobi.py), which makes its own exchange, runs in the Python loop
with nothing else touched.  Judged against the exact solution of x' = g x (an integrator fed back
through a gain), and by its convergence as the step shrinks.  The registry (cosim/master/plugins.py)
finds each algorithm in its file."""
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from fmi_helpers import Instance, Spy, chain

from cosim.master import Master, simulate
from cosim.master.algorithms import FixedStep, make, native, registry
from cosim.master.algorithms.gauss_seidel import GaussSeidel
from cosim.master.algorithms.jacobi import Jacobi
from cosim.master.algorithms.ordered_jacobi import OrderedJacobi
from cosim.master.errors import UsageError
from cosim.master.system import Connection, System

sys.path.insert(0, str(Path(__file__).parent / "algorithms"))
import algorithm_list
from extrapolating_jacobi import ExtrapolatingJacobi

G = -1.0  # x' = G x, x(0) = 1


def feedback(toy_fmus, step: float, stop: float = 1.0) -> System:
    return System(components={"integrator": str(toy_fmus["Integrator"]), "gain": str(toy_fmus["Gain"])},
                  connections=[Connection("integrator.y", "gain.u"), Connection("gain.y", "integrator.u")],
                  parameters={"gain.k": G, "integrator.x0": 1.0}, stop_time=stop, step=step)


def error_at_the_end(toy_fmus, algorithm, step: float, native_loop=None) -> float:
    result = Master(feedback(toy_fmus, step), algorithm=algorithm, native=native_loop).run()
    t, x = result.rows[-1][0], result.column("integrator.y")[-1]
    assert t == pytest.approx(1.0)
    return abs(x - math.exp(G * t))


def test_the_algorithms_that_keep_the_plans_exchange_and_step_declare_the_c_loop():
    assert native(OrderedJacobi()) and native(Jacobi()) and native(FixedStep())
    assert not native(ExtrapolatingJacobi()) and not native(GaussSeidel())
    assert {name: native(factory()) for name, factory in registry().items()} == {"ordered-jacobi": True, "gauss-seidel": False, "jacobi": True}

    class Ordering:  # an object of its own that only orders: the plan's calls
        name = "mine"

        def order(self, components, connections):
            return list(connections)

        def groups(self, links):
            return [list(links)]

    assert native(Ordering())

    class Exchanging(Ordering):  # its own exchange, or its own step, and no word on native: the Python loop
        def exchange(self, point):
            point.transfer_all()

    class Stepping(Ordering):
        def step(self, point):
            point.step_all()

    assert not native(Exchanging()) and not native(Stepping())
    assert not native(type("Own", (OrderedJacobi,), {"step": lambda self, point: point.step_all()})())
    assert native(type("Said", (Jacobi,), {"native": True, "exchange": lambda self, point: point.transfer_all()})())

    class Declared(Jacobi):
        native = True  # says so itself: believed

        def step(self, point):
            point.step_all()

    assert native(Declared())


def test_an_algorithm_in_a_file_of_its_own_runs_in_the_python_loop_and_converges_an_order_faster(toy_fmus):
    """Plain Jacobi holds each input at a value a step old over the step: first order.  Held at
    the extrapolated middle of the step instead, the error is a twentieth or less and falls with
    the square of the step."""
    steps = (0.02, 0.01, 0.005)
    plain = [error_at_the_end(toy_fmus, "jacobi", h) for h in steps]
    extrapolated = [error_at_the_end(toy_fmus, ExtrapolatingJacobi(), h) for h in steps]
    for mine, theirs in zip(extrapolated, plain):
        assert mine < theirs / 20, (extrapolated, plain)
    for errors, order in ((plain, 1), (extrapolated, 2)):  # half the step: the error over 2, over 4
        for coarse, fine in itertools.pairwise(errors):
            assert 0.9 * 2**order < coarse / fine < 1.1 * 2**order, errors


class SpeltOut(Jacobi):
    """Jacobi's own exchange and step, spelt out through the Point: the Python loop of an algorithm
    of its own."""

    def exchange(self, point):
        for op in point.ops:
            point.read(op) if not hasattr(op, "sources") else point.write(op)

    def step(self, point):
        for comp in point.components:
            point.step(comp)


def test_a_run_of_an_algorithm_of_its_own_is_the_same_in_its_loop_and_repeats(toy_fmus):
    """Jacobi's own exchange and step, spelt out in a subclass, give the plan's rows to the bit:
    the Point's reads, writes and steps are the loops' own calls."""
    assert not native(SpeltOut())
    system = feedback(toy_fmus, 0.01)
    ours = Master(system, algorithm=SpeltOut()).run()
    theirs = Master(system, algorithm="jacobi", native=False).run()
    assert ours.rows == theirs.rows and ours.columns == theirs.columns
    again = Master(system, algorithm=ExtrapolatingJacobi()).run()
    assert again.rows == Master(system, algorithm=ExtrapolatingJacobi()).run().rows  # its state starts anew each run


def test_the_c_loop_asked_for_an_algorithm_that_makes_its_own_exchange_is_refused(toy_fmus):
    with pytest.raises(UsageError, match=r"jacobi-extrapolating.*makes its own"):
        Master(feedback(toy_fmus, 0.01), algorithm=ExtrapolatingJacobi(), native=True).run()


def test_stop_and_a_failing_step_end_an_algorithms_run_as_they_end_the_others(toy_fmus):
    from cosim.master import Observer
    from cosim.master.errors import FMUError

    master = Master(feedback(toy_fmus, 0.01), algorithm=ExtrapolatingJacobi())

    class StopAtOnce(Observer):
        def started(self, *args):
            master.stop("asked")

    result = master.run([StopAtOnce()])
    assert result.stop_requested and result.stopped == "asked at t = 0 s" and len(result.rows) == 1
    faulty = System(components={"faulty": str(toy_fmus["Faulty"]), "gain": str(toy_fmus["Gain"])},
                    connections=[Connection("gain.y", "faulty.u")], parameters={"faulty.mode": 5, "faulty.fault_time": 0.05},
                    stop_time=0.1, step=0.01)
    said = []
    for algorithm in ("jacobi", ExtrapolatingJacobi()):
        with pytest.raises(FMUError) as caught:
            Master(faulty, algorithm=algorithm, native=False).run()
        said.append(str(caught.value))
    assert said[0] == said[1] and "t = 0.05" in said[0]


def test_the_command_lines_page_lists_the_registrys_algorithms():
    assert algorithm_list.page_section() == algorithm_list.markdown(), "python tests/algorithm_list.py --write"


def oscillator(toy_fmus, step: float = 0.1, stop: float = 3.0) -> System:
    """x1' = -x2, x2' = x1: two integrators and a gain of -1, x1(0) = 1, x2(0) = 0."""
    return System(components={"i1": str(toy_fmus["Integrator"]), "i2": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
                  connections=[Connection("i1.y", "i2.u"), Connection("i2.y", "g.u"), Connection("g.y", "i1.u")],
                  parameters={"g.k": -1.0, "i1.x0": 1.0, "i2.x0": 0.0}, stop_time=stop, step=step)


def gauss_seidel_by_hand(toy_fmus, order: list[str], h: float = 0.1, n: int = 30) -> list[tuple]:
    """The literature's sequential Gauss-Seidel on the oscillator, on fmpy with nothing of the
    master's: at each point every input set in dependency order and the outputs read; then, in
    ``order``, each component's input set from its source's output as it is now, and its step."""
    source = {"i2": "i1", "g": "i2", "i1": "g"}
    fmus = {name: Instance(toy_fmus["Gain" if name == "g" else "Integrator"], name) for name in source}
    fmus["i1"].initialize({"x0": 1.0})
    fmus["i2"].initialize({"x0": 0.0})
    fmus["g"].initialize({"k": -1.0})

    def feed(name):
        fmus[name].set_reals(["u"], fmus[source[name]].get(["y"]))

    rows = []
    for k in range(n + 1):
        for name in ("i2", "g", "i1"):  # i1.y and i2.y feed through nothing; g.y after g.u
            feed(name)
        rows.append((k * h, *(fmus[name].get(["y"])[0] for name in ("i1", "i2", "g"))))
        if k < n:
            for name in order:
                feed(name)
                fmus[name].fmu.doStep(k * h, h)
    for instance in fmus.values():
        instance.free()
    return rows


@pytest.mark.parametrize("order", [["i1", "i2", "g"], ["g", "i2", "i1"], ["i2", "g", "i1"]])
def test_gauss_seidel_steps_in_the_order_given_as_the_loop_by_hand_does(toy_fmus, order):
    result = Master(oscillator(toy_fmus), algorithm=f"gauss-seidel:order={','.join(order)}").run()
    assert result.columns == ["time", "i1.y", "i2.y", "g.y"]
    assert [row[1:] for row in result.rows] == [row[1:] for row in gauss_seidel_by_hand(toy_fmus, order)]
    assert [row[0] for row in result.rows] == pytest.approx([k * 0.1 for k in range(31)], abs=1e-12)


def test_gauss_seidel_in_the_oscillators_order_is_symplectic_euler_and_keeps_its_invariant(toy_fmus):
    """x1 then x2: x1' = x1 - h x2, x2' = x2 + h x1', the symplectic Euler method, which keeps
    x1^2 + x2^2 - h x1 x2 = 1 to rounding; Jacobi's explicit Euler multiplies x1^2 + x2^2 by
    1 + h^2 each step.  Not naming g, the order is i1, i2 then the system's rest."""
    h = 0.1
    ours = simulate(oscillator(toy_fmus, h, stop=20.0), algorithm=GaussSeidel(order=["i1", "i2"]), progress=False)
    x1, x2 = ours["i1.y"], ours["i2.y"]
    np.testing.assert_allclose(x1 * x1 + x2 * x2 - h * x1 * x2, 1.0, rtol=0, atol=1e-13)
    a, b = 1.0, 0.0
    for _ in range(200):  # the recurrence itself, to the bit
        a = a - h * b
        b = b + h * a
    assert (x1[-1], x2[-1]) == (a, b)
    jacobi = simulate(oscillator(toy_fmus, h, stop=20.0), algorithm="ordered-jacobi", progress=False)
    np.testing.assert_allclose(jacobi["i1.y"] ** 2 + jacobi["i2.y"] ** 2, (1 + h * h) ** np.arange(201), rtol=1e-12)


def test_gauss_seidel_by_default_steps_in_the_systems_order_and_a_new_object_each_run(toy_fmus):
    system = oscillator(toy_fmus)
    by_default = Master(system, algorithm="gauss-seidel").run().rows
    assert by_default == Master(system, algorithm="gauss-seidel:order=i1,i2,g").run().rows  # the components' order: i1, i2, g
    assert make("gauss-seidel") is not make("gauss-seidel")
    reversed_order = Master(system.copy(components=dict(reversed(system.components.items()))), algorithm="gauss-seidel").run().rows
    assert reversed_order != by_default


@pytest.mark.parametrize("spec, said", [
    ("gauss-seidel:order=i1,i1", "gauss-seidel's order 'i1,i1' must name each instance once"),
    ("gauss-seidel:order=i1,,g", "gauss-seidel's order 'i1,,g' must name each instance once"),
    ("gauss-seidel:order=i1,x", "gauss-seidel's order names 'x', which the system does not have (its instances: i1, i2, g)"),
    ("gauss-seidel:sweeps=2", "algorithm 'gauss-seidel:sweeps=2': 'sweeps=2' is not OPTION=VALUE of an option of gauss-seidel "
                              "(its options: order)"),
    ("gauss-seidel:order", "algorithm 'gauss-seidel:order': 'order' is not OPTION=VALUE of an option of gauss-seidel (its options: order)"),
    ("jacobi:order=i1", "algorithm 'jacobi:order=i1': jacobi takes no options"),
    ("seidel", "algorithm 'seidel' is not one of ordered-jacobi, gauss-seidel, jacobi"),
])
def test_a_bad_algorithm_or_option_is_refused_naming_it(toy_fmus, spec, said):
    from cosim.master.errors import CosimError

    with pytest.raises(CosimError) as caught:
        Master(oscillator(toy_fmus), algorithm=spec)
    assert str(caught.value) == said


def test_gauss_seidel_from_the_command_line_equals_the_api(toy_fmus, tmp_path, cosim):
    from fmpy.util import read_csv

    from cosim.master.ssp import write_ssp

    write_ssp(oscillator(toy_fmus), tmp_path / "osc.ssp")
    done = cosim("run", "osc.ssp", "--algorithm", "gauss-seidel:order=i1,i2", "--output", "gs.csv", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = read_csv(str(tmp_path / "gs.csv"))
    api = simulate(oscillator(toy_fmus), algorithm="gauss-seidel:order=i1,i2", progress=False)
    for name in ("i1.y", "i2.y", "g.y"):
        assert table[name].tobytes() == api[name].tobytes()
    done = cosim("run", "osc.ssp", "--algorithm", "gauss-seidel:order=i9", cwd=tmp_path)
    assert done.returncode == 1 and done.stderr.strip() == (
        "cosim: error: gauss-seidel's order names 'i9', which the system does not have (its instances: i1, i2, g)")


@pytest.mark.usefixtures("each_loop")
def test_ordered_jacobi_follows_the_feedthrough_chain(toy_fmus):
    r = Master(chain(toy_fmus)).run()
    x = [1.0 + 0.1 * k for k in range(6)]  # integrator of u = 1 (its start value)
    np.testing.assert_allclose(r.column("src.y"), x, rtol=1e-15)
    np.testing.assert_allclose(r.column("g1.y"), [2 * v for v in x], rtol=1e-15)
    np.testing.assert_allclose(r.column("g2.y"), [6 * v for v in x], rtol=1e-15)


@pytest.mark.usefixtures("each_loop")
def test_jacobi_delays_each_feedthrough_by_one_step(toy_fmus):
    r = Master(chain(toy_fmus), algorithm="jacobi").run()
    x = [1.0 + 0.1 * k for k in range(6)]
    # inputs start at 0: g1.y(t_k) = 2 x_k (set at t_k, read after); g2 reads g1.y before g1's input is set
    g1_before = [0.0] + [2 * v for v in x[:-1]]
    np.testing.assert_allclose(r.column("g1.y"), [2 * v for v in x], rtol=1e-15)
    np.testing.assert_allclose(r.column("g2.y"), [3 * v for v in g1_before], rtol=1e-15)




def _outcome(system, algorithm, spied=None):
    """What a run ends with: its rows, why it stopped, its error (type, text, time), and the step
    under way each spied call saw (watch_steps)."""
    from cosim.master.errors import FMUError

    with Master(system, algorithm=algorithm, native=False, watch_steps=True) as master:
        spy = Spy(master, *spied) if spied else None
        try:
            result, error = master.run(), None
        except FMUError as exc:
            result, error = master.result, (type(exc).__name__, str(exc), exc.instance, exc.function, exc.status, exc.time)
    running = [r[:2] if r else r for r in spy.running] if spy else None  # (instance, t): its start is a clock's
    return [r for r in result.rows], result.stopped, error, running, spy.calls if spy else None


@pytest.mark.parametrize("instance, function, status", [("src", "fmi2GetReal", 3), ("g1", "fmi2SetReal", 3), ("g1", "fmi2DoStep", 3),
                                                       ("src", "fmi2DoStep", 2), ("g2", "fmi2DoStep", 4), ("g2", "fmi2DoStep", 1)])
def test_an_algorithm_of_its_own_meets_a_failing_call_as_the_plans_loop_does(toy_fmus, instance, function, status):
    """The same call answering Error, Discard, Fatal or Warning from its 4th time on: the Point's
    reads, writes and steps end the run (or go on) as the plan's Jacobi does, with the same rows,
    the same error named at the same time, and the step under way watched alike."""
    spelt, plans = (_outcome(chain(toy_fmus), algorithm, (instance, function, status, 3)) for algorithm in (SpeltOut(), "jacobi"))
    assert spelt == plans
    _, _, error, running, calls = spelt
    assert calls >= 4 and (error is None) == (status == 1)
    if function == "fmi2DoStep":
        assert all(r is not None and r[0] == instance for r in running)


@pytest.mark.parametrize("misbehaviour", [{"a.terminate_at": 0.2}, {"a.discard_at": 0.2}, {"a.early_at": 0.2}, {"a.error_at": 0.2}])
def test_an_algorithm_of_its_own_ends_where_an_fmi3_fmu_asks_or_fails_as_the_plans_loop_does(foreign3, misbehaviour):
    """Types3 asking to terminate, discarding, returning early unasked, failing at t = 0.2."""
    system = System(components={"a": str(foreign3["Types3"])}, connections=[], parameters=misbehaviour, stop_time=0.5, step=0.1)
    spelt, plans = (_outcome(system, algorithm) for algorithm in (SpeltOut(), "jacobi"))
    assert spelt == plans
    rows, stopped, error, _, _ = spelt
    assert rows[-1][0] <= 0.2 + 1e-12 and (stopped is not None or error is not None)
