"""The master library on FMUs that are not ours: the Modelica Association's Reference FMUs
(Dahlquist, Feedthrough, Stair, and every other FMI 2.0 co-simulation FMU in the folder that
$COSIM_REFERENCE_FMUS names), alone and connected, every FMI type set, connected and recorded,
each result equal to fmpy.simulate_fmu on the same FMU."""

import warnings

import numpy as np
import pytest
from fmi_helpers import REFERENCE_FMUS
from fmpy import read_model_description, simulate_fmu

from cosim.master import Connection, EndedEarly, System, simulate
from cosim.master.single import fmu_system

HERE = REFERENCE_FMUS
pytestmark = pytest.mark.skipif(not HERE.is_dir(), reason=f"the Reference FMUs are not at {HERE}")
# An FMU whose outputs are all Real runs with the C loop and with the Python loop (each_loop); any
# other type takes the Python loop, so its tests run once.


def in_each_loop(loop: str, name: str) -> None:
    """Skip the C loop's run of an FMU with outputs other than Real: the C loop does not serve it."""
    if loop == "C loop" and any(v.type != "Real" for v in read_model_description(fmu(name)).modelVariables if v.causality == "output"):
        pytest.skip(f"{name} has outputs other than Real, which the C loop does not serve: it runs in the Python loop")


def fmu(name):
    return str(HERE / f"{name}.fmu")


def co_simulation_fmus() -> list[str]:
    """The FMI 2.0 co-simulation FMUs among the Reference FMUs here, by name."""
    names = []
    for path in sorted(HERE.glob("*.fmu")) if HERE.is_dir() else []:
        md = read_model_description(str(path))
        if md.fmiVersion == "2.0" and md.coSimulation is not None:
            names.append(path.stem)
    return names


@pytest.mark.parametrize("name", co_simulation_fmus())
def test_one_fmu_alone_runs_as_fmpy_runs_it_row_for_row(name, each_loop):
    """simulate("X.fmu"): its DefaultExperiment, its outputs, the rows of
    fmpy.simulate_fmu(step_size=h, output_interval=h) in number, times and values (Stair asks to
    terminate at 9 s: both keep the row at its last successful time)."""
    in_each_loop(each_loop, name)
    h = fmu_system(fmu(name)).step
    with warnings.catch_warnings(record=True) as warned:
        warnings.simplefilter("always")
        ours = simulate(fmu(name))
    theirs = simulate_fmu(fmu(name), step_size=h, output_interval=h)
    assert len(ours) == len(theirs)
    np.testing.assert_array_equal(ours["time"], theirs["time"])
    for field in theirs.dtype.names[1:]:
        np.testing.assert_array_equal(ours[f"{name}.{field}"], theirs[field], err_msg=field)
    ended_early = ours["time"][-1] < fmu_system(fmu(name)).stop_time
    assert bool(ours.terminated) == ended_early and bool(ours.stopped) == ended_early
    assert [w.category for w in warned if issubclass(w.category, EndedEarly)] == ([EndedEarly] if ended_early else [])


def test_stair_asking_to_terminate_keeps_the_row_at_its_last_successful_time():
    with pytest.warns(EndedEarly, match="asked to terminate at t = 9 s"):
        ours = simulate(fmu("Stair"), stop_time=10.0, step=0.2)
    assert len(ours) == 46 and ours["time"][-1] == 9.0  # fmpy's rows: 0, 0.2, ..., 9.0
    assert ours.terminated and ours.stopped == "instance 'Stair' asked to terminate at t = 9 s (its last successful time)"


def fmpy_run(name, stop, step, start_values=None):
    return simulate_fmu(fmu(name), stop_time=stop, output_interval=step, fmi_type="CoSimulation", start_values=start_values or {})


@pytest.mark.parametrize("name, stop, step", [("Dahlquist", 1.0, 0.1), ("Stair", 3.0, 0.2)])
def test_alone_each_gives_fmpys_result(name, stop, step, each_loop):
    in_each_loop(each_loop, name)
    ours = simulate(System({"m": fmu(name)}, [], stop_time=stop, step=step))
    theirs = fmpy_run(name, stop, step)
    assert ours.dtype.names == ("time",) + tuple(f"m.{n}" for n in theirs.dtype.names[1:])
    for field in theirs.dtype.names[1:]:
        assert ours[f"m.{field}"].dtype == theirs[field].dtype
        np.testing.assert_array_equal(ours[f"m.{field}"], theirs[field])
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)


VALUES = {"Float64_continuous_input": 1.5, "Float64_discrete_input": -2.25, "Int32_input": -7, "Boolean_input": True,
          "Enumeration_input": 2, "String_input": "a, \"quoted\" text"}


def test_feedthrough_takes_and_gives_every_type():
    ours = simulate(System({"ft": fmu("Feedthrough")}, [], parameters={f"ft.{k}": v for k, v in VALUES.items()}, stop_time=0.3, step=0.1))
    theirs = fmpy_run("Feedthrough", 0.3, 0.1, VALUES)
    for field in theirs.dtype.names[1:]:
        np.testing.assert_array_equal(ours[f"ft.{field}"], theirs[field])
    assert ours.dtype["ft.Boolean_output"] == np.bool_ and ours.dtype["ft.Int32_output"] == np.int32
    assert list(ours["ft.String_output"]) == [VALUES["String_input"]] * 4  # FMPy does not record strings; we do


def test_connected_integer_real_boolean_and_string_flow_through():
    """Stair's counter (Integer) and Dahlquist's x (Real) into Feedthrough: with ordered Jacobi the
    outputs are the sources' values at the same point, which FMPy gives for each source alone."""
    system = System({"stair": fmu("Stair"), "dq": fmu("Dahlquist"), "ft": fmu("Feedthrough"), "ft2": fmu("Feedthrough")},
                    [Connection("stair.counter", "ft.Int32_input"), Connection("dq.x", "ft.Float64_continuous_input"),
                     Connection("ft.Boolean_output", "ft2.Boolean_input"), Connection("ft.String_output", "ft2.String_input"),
                     Connection("ft.Enumeration_output", "ft2.Enumeration_input"), Connection("ft.Int32_output", "ft2.Int32_input")],
                    parameters={"ft.Boolean_input": True, "ft.String_input": "through", "ft.Enumeration_input": 2}, stop_time=2.0, step=0.2)
    ours = simulate(system)
    np.testing.assert_array_equal(ours["ft.Int32_output"], fmpy_run("Stair", 2.0, 0.2)["counter"])
    np.testing.assert_array_equal(ours["ft.Float64_continuous_output"], fmpy_run("Dahlquist", 2.0, 0.2)["x"])
    assert list(ours["ft2.Boolean_output"]) == [True] * 11 and list(ours["ft2.String_output"]) == ["through"] * 11
    assert list(ours["ft2.Enumeration_output"]) == [2] * 11
    counter = fmpy_run("Stair", 2.0, 0.2)["counter"]
    np.testing.assert_array_equal(ours["ft2.Int32_output"], counter)
    jacobi = simulate(system, algorithm="jacobi")  # every output read before any input is set: one step late per hop
    np.testing.assert_array_equal(jacobi["ft.Int32_output"], counter)
    np.testing.assert_array_equal(jacobi["ft2.Int32_output"], np.concatenate(([0], counter[:-1])))


def test_a_csv_of_every_type_reads_back(tmp_path):
    from cosim.master import CsvWriter

    writer = CsvWriter(tmp_path / "ft.csv")
    simulate(System({"ft": fmu("Feedthrough")}, [], parameters={f"ft.{k}": v for k, v in VALUES.items()}, stop_time=0.1, step=0.1),
             observers=[writer])
    import csv

    with open(tmp_path / "ft.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["ft.String_output"] for r in rows] == [VALUES["String_input"]] * 2
    assert [r["ft.Boolean_output"] for r in rows] == ["1", "1"] and [r["ft.Int32_output"] for r in rows] == ["-7", "-7"]


@pytest.mark.parametrize("experiment, grid", [
    (b'<DefaultExperiment startTime="1" stopTime="3" stepSize="0.25"/>', (1.0, 3.0, 0.25)),
    (b'<DefaultExperiment startTime="2" stepSize="0.1"/>', (2.0, 3.0, 0.1)),  # no stop time: a second, as FMPy takes it
    (b'<DefaultExperiment startTime="0.5" stopTime="2.5"/>', (0.5, 2.5, 0.004)),  # no step: FMPy's automatic interval over 2 s
    (b"", (0.0, 1.0, 0.002)),  # none at all
])
def test_a_lone_fmus_time_grid_is_its_default_experiment_read_as_fmpy_reads_it(tmp_path, experiment, grid):
    import re

    from fmi_helpers import edited_fmu

    def edit(xml):
        return re.sub(rb"<DefaultExperiment[^>]*/>", experiment, xml)

    path = edited_fmu(fmu("Dahlquist"), tmp_path / "Dahlquist.fmu", edit)
    system = fmu_system(path)
    assert (system.start_time, system.stop_time, system.step) == grid
    assert system.components == {"Dahlquist": str(path.absolute())} and system.connections == [] and system.parameters == {}
    ours = simulate(path)
    assert ours["time"][0] == grid[0] and abs(ours["time"][-1] - grid[1]) < 1e-12


def test_a_lone_fmu_with_model_exchange_alone_runs_as_fmpy_runs_it(tmp_path):
    """An FMU a tool exported for someone else's solver (its model exchange interface alone) runs
    with nothing asked, as fmpy.simulate_fmu runs it (CVODE with FMPy's settings)."""
    import re

    from fmi_helpers import edited_fmu

    path = edited_fmu(fmu("Dahlquist"), tmp_path / "me.fmu", lambda xml: re.sub(rb"<CoSimulation.*?</CoSimulation>", b"", xml, flags=re.S))
    ours = simulate(path, progress=False)
    theirs = simulate_fmu(str(path), output_interval=ours["time"][1])  # its DefaultExperiment's stepSize, our step
    assert len(ours) == len(theirs) and ours["Dahlquist.x"] == pytest.approx(theirs["x"], rel=1e-12)


def test_a_lone_fmu_without_either_interface_is_refused_by_name(tmp_path):
    import re

    from fmi_helpers import edited_fmu

    from cosim.master import UsageError

    path = edited_fmu(fmu("Dahlquist"), tmp_path / "none.fmu", lambda xml: re.sub(rb"<(CoSimulation|ModelExchange)\b.*?</\1>", b"", xml, flags=re.S))
    with pytest.raises(UsageError, match=rf"^{re.escape(repr(str(path)))} offers neither a co-simulation nor a model exchange interface$"):
        fmu_system(path)
