"""The master's algorithms own each communication point (cosim/master/algorithms.py): Gauss-Seidel
and Jacobi leave the exchange and the step to the plan and may run in the C loop; an algorithm
written in a file of its own (tests/algorithms/extrapolating_jacobi.py), which makes its own
exchange, runs in the Python loop with nothing else touched.  Judged against the exact solution of
x' = g x (an integrator fed back through a gain), and by its convergence as the step shrinks."""
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from fmi_helpers import Spy, chain

from cosim.master import Master
from cosim.master.algorithms import ALGORITHMS, FixedStep, GaussSeidel, Jacobi, native
from cosim.master.errors import UsageError
from cosim.master.system import Connection, System

sys.path.insert(0, str(Path(__file__).parent / "algorithms"))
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
    assert native(GaussSeidel()) and native(Jacobi()) and native(FixedStep())
    assert not native(ExtrapolatingJacobi())
    assert all(native(algorithm) for algorithm in ALGORITHMS.values())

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
    assert not native(type("Own", (GaussSeidel,), {"step": lambda self, point: point.step_all()})())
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


@pytest.mark.usefixtures("each_loop")
def test_gauss_seidel_follows_the_feedthrough_chain(toy_fmus):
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
