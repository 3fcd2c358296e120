"""The master against hand-computed toy systems and against the monolithic reference run."""

import numpy as np
import pytest
from fmi_helpers import REFERENCE_FMUS

from cosim.master import Master
from cosim.master.errors import AlgebraicLoopError, ConfigurationError, UsageError
from cosim.master.system import Connection, System
from cosim.paper.reference import simulate
from cosim.paper.system import paper_system
from fmu_src.laws import make_law
from fmu_src.plant import PlantParams

pytestmark = pytest.mark.usefixtures("each_loop")  # every test with the C loop and with the Python loop


def run(system, algorithm="gauss-seidel"):
    with Master(system, algorithm=algorithm) as m:
        return m.run()


@pytest.mark.parametrize("law", ["apidsm", "itsm", "anftsm"])
def test_cosimulation_equals_the_monolithic_reference(fmus, law, fmu_dir):
    system = paper_system(law, fmu_dir)
    system.stop_time = 2.5  # through the payload pick-up at 2 s
    result = run(system)
    ref = simulate(make_law(law), stop_time=2.5)
    q = np.column_stack([result.column("plant.q[1]"), result.column("plant.q[2]")])
    np.testing.assert_array_equal(result.column("time"), ref.time)
    assert np.abs(q - ref.q).max() < 1e-9


def test_cosimulation_converges_as_the_communication_step_shrinks(fmus, fmu_dir):
    finals = {}
    for h in (4e-3, 2e-3, 1e-3, 5e-4):
        system = paper_system("apidsm", fmu_dir)
        system.stop_time, system.step = 1.0, h
        system.parameters["plant.substeps"] = max(1, round(4e-3 / h))  # same plant sub-step size
        r = run(system)
        finals[h] = np.array([r.column("plant.q[1]")[-1], r.column("plant.q[2]")[-1]])
    truth = simulate(make_law("apidsm"), PlantParams(substeps=2), stop_time=1.0, step=1.25e-4).q[-1]
    errors = [np.abs(finals[h] - truth).max() for h in (4e-3, 2e-3, 1e-3, 5e-4)]
    orders = [np.log2(errors[i] / errors[i + 1]) for i in range(3)]
    # zero-order hold of the controller: first order; the last ratio is pulled up by the finite truth
    assert all(0.7 < p < 1.6 for p in orders), (errors, orders)


def chain(toy_fmus):
    return System(
        components={"src": str(toy_fmus["Integrator"]), "g1": str(toy_fmus["Gain"]), "g2": str(toy_fmus["Gain"])},
        connections=[Connection("g1.y", "g2.u"), Connection("src.y", "g1.u")],  # listed out of order on purpose
        parameters={"g1.k": 2.0, "g2.k": 3.0, "src.x0": 1.0},
        stop_time=0.5,
        step=0.1,
    )


def test_gauss_seidel_follows_the_feedthrough_chain(toy_fmus):
    r = run(chain(toy_fmus))
    x = [1.0 + 0.1 * k for k in range(6)]  # integrator of u = 1 (its start value)
    np.testing.assert_allclose(r.column("src.y"), x, rtol=1e-15)
    np.testing.assert_allclose(r.column("g1.y"), [2 * v for v in x], rtol=1e-15)
    np.testing.assert_allclose(r.column("g2.y"), [6 * v for v in x], rtol=1e-15)


def test_jacobi_delays_each_feedthrough_by_one_step(toy_fmus):
    r = run(chain(toy_fmus), algorithm="jacobi")
    x = [1.0 + 0.1 * k for k in range(6)]
    # inputs start at 0: g1.y(t_k) = 2 x_k (set at t_k, read after); g2 reads g1.y before g1's input is set
    g1_before = [0.0] + [2 * v for v in x[:-1]]
    np.testing.assert_allclose(r.column("g1.y"), [2 * v for v in x], rtol=1e-15)
    np.testing.assert_allclose(r.column("g2.y"), [3 * v for v in g1_before], rtol=1e-15)


def test_a_real_algebraic_loop_is_reported_with_its_variables(toy_fmus):
    system = System(
        components={"a": str(toy_fmus["Gain"]), "b": str(toy_fmus["Gain"])},
        connections=[Connection("a.y", "b.u"), Connection("b.y", "a.u")],
    )
    with pytest.raises(AlgebraicLoopError, match=r"algebraic loop") as info:
        Master(system)
    for name in ("a.y", "b.u", "b.y", "a.u"):
        assert name in str(info.value)


def test_feedback_through_an_integrator_is_not_a_loop(toy_fmus):
    system = System(
        components={"i": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
        connections=[Connection("i.y", "g.u"), Connection("g.y", "i.u")],
        parameters={"g.k": -1.0, "i.x0": 1.0},
        stop_time=0.3,
        step=0.1,
    )
    r = run(system)
    np.testing.assert_allclose(r.column("i.y"), [1.0, 0.9, 0.81, 0.729], rtol=1e-14)


@pytest.mark.parametrize(
    "connection, message",
    [
        (Connection("g1.nope", "g2.u"), "has no variable 'nope'"),
        (Connection("gx.y", "g2.u"), "no component named 'gx'"),
        (Connection("g1.u", "g2.u"), "causality 'input', must be 'output'"),
        (Connection("g1.y", "g2.y"), "causality 'output', must be 'input'"),
        (Connection("g1y", "g2.u"), "instance.variable"),
    ],
)
def test_bad_connections_are_refused_before_anything_runs(toy_fmus, connection, message):
    system = System(components={"g1": str(toy_fmus["Gain"]), "g2": str(toy_fmus["Gain"])}, connections=[connection])
    with pytest.raises((ConfigurationError, UsageError), match=message):
        Master(system)




@pytest.mark.parametrize(
    "change, message",
    [
        (lambda s: s.connections.__setitem__(0, Connection("plant.q[1]", "controller.qdot[1]")),
         "connection plant.q[1] -> controller.qdot[1]: unit 'rad' does not match 'rad/s'"),
        (lambda s: s.connections.append(Connection("plant.q[2]", "controller.q[1]")),
         "input 'controller.q[1]' is fed twice: from 'plant.q[1]' and 'plant.q[2]'"),
        (lambda s: s.parameters.__setitem__("plant.q[1]", 1.0), "cannot set 'plant.q[1]': causality 'output'"),
        (lambda s: s.parameters.__setitem__("controller.tau[1]", 1.0), "cannot set 'controller.tau[1]': causality 'output'"),
    ],
)
def test_the_paper_system_with_a_wrong_connection_or_override_is_refused_with_the_rule(fmus, change, message, fmu_dir):
    system = paper_system("apidsm", fmu_dir)
    change(system)
    with pytest.raises((ConfigurationError, UsageError)) as info:
        Master(system)
    assert message in str(info.value)


@pytest.mark.skipif(not (REFERENCE_FMUS / "Feedthrough.fmu").exists(), reason=f"{REFERENCE_FMUS} is absent")
def test_a_connection_between_two_types_is_refused(fmus):
    system = System(components={"ft": str(REFERENCE_FMUS / "Feedthrough.fmu"), "plant": str(fmus["TwoLinkArm"])},
                    connections=[Connection("ft.Int32_output", "plant.tau[1]")])
    with pytest.raises(ConfigurationError, match=r"connection ft.Int32_output -> plant.tau\[1\]: type Integer does not match Real"):
        Master(system)


def test_stop_time_must_be_a_whole_number_of_steps(toy_fmus):
    system = chain(toy_fmus)
    system.stop_time = 0.55
    with pytest.raises(UsageError, match="whole number of steps"):
        run(system)


def test_the_paper_loop_costs_six_fmi_calls_per_step(fmus, fmu_dir):
    """Two batched reads, two batched writes (plus the two steps): the recorded outputs ride along
    with the transfer reads because nothing they depend on is set after them."""
    from cosim.master import plan

    with Master(paper_system("apidsm", fmu_dir)) as m:
        kinds = [(type(op).__name__, op.comp.instance, len(op.names)) for op in m._ops]
        assert kinds == [("Get", "plant", 4), ("Set", "controller", 4), ("Get", "controller", 11), ("Set", "plant", 2)]
        assert m._record_slots == list(range(15))
        assert plan.finite([1.0, 2.0]) and not plan.finite([1.0, float("nan")]) and plan.finite([1e308, 1e308])
