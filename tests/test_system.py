"""cosim/master/system.py: a System is data; ``copy`` gives one whose dicts and list are its own,
``override`` a copy with the time grid and parameters given, the original left as it was; a
connection's ends are instance.variable."""
import pytest

from cosim.master.errors import UsageError
from cosim.master.system import Connection, System


def base() -> System:
    return System(components={"a": "/a.fmu", "b": "/b.fmu"}, connections=[Connection("a.y", "b.u")], parameters={"a.k": 1.0},
                  start_time=0.5, stop_time=2.0, step=0.25)


def test_a_copy_holds_its_own_dicts_and_list_and_takes_changes():
    original = base()
    copy = original.copy()
    assert copy == original and copy is not original
    assert copy.components is not original.components and copy.connections is not original.connections
    assert copy.parameters is not original.parameters
    copy.components["c"] = "/c.fmu"
    copy.connections.append(Connection("b.y", "a.u"))
    copy.parameters["a.k"] = 2.0
    assert original == base()
    changed = original.copy(stop_time=3.0, components={"z": "/z.fmu"})
    assert (changed.stop_time, changed.components, changed.step) == (3.0, {"z": "/z.fmu"}, 0.25)
    with pytest.raises(TypeError):
        original.copy(nothing=1)


def test_override_gives_a_copy_with_what_is_given_and_leaves_the_system_alone():
    original = base()
    same = original.override()
    assert same == original and same is not original
    moved = original.override(start_time=0.0, stop_time=4.0, step=0.5, parameters={"b.g": 3, "a.k": 9.0})
    assert (moved.start_time, moved.stop_time, moved.step) == (0.0, 4.0, 0.5)
    assert moved.parameters == {"a.k": 9.0, "b.g": 3}
    assert original == base()
    partly = original.override(stop_time=5.0)
    assert (partly.start_time, partly.stop_time, partly.step, partly.parameters) == (0.5, 5.0, 0.25, {"a.k": 1.0})
    zero = original.override(start_time=0.0)
    assert zero.start_time == 0.0  # zero is a value, not "keep"


def test_a_connections_end_is_instance_dot_variable():
    assert Connection.split("plant.q[1]") == ("plant", "q[1]")
    assert Connection.split("a.b.c") == ("a", "b.c")
    for bad in ("plant", ".q", "plant.", ""):
        with pytest.raises(UsageError) as info:
            Connection.split(bad)
        assert str(info.value) == f"{bad!r} is not of the form instance.variable"


def test_the_papers_system_is_our_plant_and_one_of_our_controllers_by_their_model_identifiers():
    """The one test of "is this the paper's system?" (cosim.paper.system.paper_law), which cosim
    run and cosim sweep both ask before computing the paper's figures."""
    from cosim.paper.system import paper_law

    assert paper_law({"plant": "TwoLinkArm", "controller": "APIDSMController"}) == "apidsm"
    assert paper_law({"plant": "TwoLinkArm", "controller": "ANFTSMController", "extra": "Gain"}) == "anftsm"
    for other in ({"plant": "TwoLinkArm", "controller": "Gain"}, {"plant": "Gain", "controller": "ITSMController"},
                  {"plant": "ITSMController", "controller": "TwoLinkArm"}, {"controller": "APIDSMController"},
                  {"arm": "TwoLinkArm", "law": "APIDSMController"}, {}):
        assert paper_law(other) is None, other
