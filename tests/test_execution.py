"""The fixed-step run (cosim/master/execution.py) against the monolithic reference run and its checks before anything runs."""

import numpy as np
import pytest
from fmi_helpers import REFERENCE_FMUS, chain

from cosim.master import Master
from cosim.master.errors import ConfigurationError, UsageError
from cosim.master.system import Connection, System
from cosim.paper.reference import simulate
from cosim.paper.system import paper_system
from fmu_src.laws import make_law
from fmu_src.plant import PlantParams

pytestmark = pytest.mark.usefixtures("each_loop")  # every test with the C loop and with the Python loop


def run(system, algorithm="ordered-jacobi"):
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


@pytest.mark.parametrize("output_interval, step, every", [
    (None, 0.1, 1), (0.1, 0.1, 1), (0.3, 0.1, 3), (0.30000000000000004, 0.1, 3), (100.00000001, 1.0, 100), (2.5, 0.5, 5),
])
def test_an_output_interval_is_a_whole_number_of_steps_to_a_billionth(output_interval, step, every):
    """The interval as a count of steps: the step itself is one, a float's round-off (a relative
    billionth of the interval) is forgiven."""
    from cosim.master.execution import interval_steps

    assert interval_steps(output_interval, step) == every


@pytest.mark.parametrize("output_interval", [0.0, -0.2, float("nan"), float("inf"), float("-inf"), 0.05, 0.15, 100.000001])
def test_an_output_interval_that_is_no_whole_number_of_steps_is_refused_naming_both(output_interval):
    from cosim.master.execution import interval_steps

    step = 0.1 if output_interval != 100.000001 else 1.0
    with pytest.raises(UsageError) as info:
        interval_steps(output_interval, step, ("output_interval", "step"))
    assert str(info.value) == f"output_interval {output_interval:g} must be a whole multiple of step {step:g}"


def test_an_array_value_is_taken_flat_in_row_major_order_however_it_is_nested():
    """What a user gives an FMI 3.0 array: a sequence, nested or flat, NumPy's included; a text or
    a number is not one.  A shape is written as the messages write it."""
    from cosim.master.execution import _flat, _shape

    assert _flat([[1, 2], (3, np.float64(4.5))]) == [1, 2, 3, 4.5] and type(_flat([np.float64(1.0)])[0]) is float
    assert _flat(np.arange(6.0).reshape(2, 3)) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert _flat([b"\x01", "ab"]) == [b"\x01", "ab"]
    assert _flat("abc") is None and _flat(b"ab") is None and _flat(2.0) is None
    assert _shape(()) == "scalar" and _shape((3,)) == "[3]" and _shape((2, 3)) == "[2,3]"
