"""The dependency order of the exchange (cosim/master/ordering.py): the connections in the topological order of
the direct feedthrough, a real algebraic loop refused with its variables named, and feedback
through a component without feedthrough not taken for one."""
import numpy as np
import pytest

from cosim.master import Master
from cosim.master.errors import AlgebraicLoopError
from cosim.master.system import Connection, System


def test_a_real_algebraic_loop_is_reported_with_its_variables(toy_fmus):
    system = System(
        components={"a": str(toy_fmus["Gain"]), "b": str(toy_fmus["Gain"])},
        connections=[Connection("a.y", "b.u"), Connection("b.y", "a.u")],
    )
    with pytest.raises(AlgebraicLoopError, match=r"algebraic loop") as info:
        Master(system)
    for name in ("a.y", "b.u", "b.y", "a.u"):
        assert name in str(info.value)


@pytest.mark.usefixtures("each_loop")
def test_feedback_through_an_integrator_is_not_a_loop(toy_fmus):
    system = System(
        components={"i": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
        connections=[Connection("i.y", "g.u"), Connection("g.y", "i.u")],
        parameters={"g.k": -1.0, "i.x0": 1.0},
        stop_time=0.3,
        step=0.1,
    )
    r = Master(system).run()
    np.testing.assert_allclose(r.column("i.y"), [1.0, 0.9, 0.81, 0.729], rtol=1e-14)


def test_the_cycle_named_runs_among_the_components_left_in_the_loop_only():
    """A component that feeds the loop from outside ("a", before its members by name) is no part
    of the cycle named."""
    from cosim.master.ordering import _cycle

    assert _cycle({"a": ["b"], "b": ["c"], "c": ["b", "d"]}, {"b", "c"}) == ["b", "c", "b"]
