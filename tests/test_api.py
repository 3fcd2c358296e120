"""The Python API as a notebook user meets it: the README's example runs as written in a process
where nothing was prepared, and simulate() returns what the master recorded, typed, for a System,
an SSP archive or an SSD, leaving the given System as it was."""
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.master import Master, UsageError
from cosim.paper.system import paper_system

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow  # starts a process of its own
def test_the_readmes_example_runs_as_written(tmp_path):
    text = README.read_text()
    section = text[text.index("## The Python API"):]
    code = re.search(r"```python\n(.*?)```", section, re.S)[1]
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}  # a user who never built anything
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    names, last = done.stdout.splitlines()
    assert names == "('time', 'plant.q[1]', 'controller.tau[1]', 'controller.tau[2]')"
    assert abs(float(last) - 1.0) < 0.5  # joint 1 near its reference after 3 s (the figures themselves are tested elsewhere)


@pytest.fixture
def system(fmus, fmu_dir):
    s = paper_system("apidsm", fmu_dir)
    s.stop_time = 0.05
    return s


def test_simulate_returns_the_masters_rows_typed_and_leaves_the_system_alone(system):
    before = (dict(system.parameters), system.stop_time, system.step)
    result = cosim.simulate(system, stop_time=0.02, parameters={"plant.m2": 1.8}, record=["plant.q[1]", "plant.m2"])
    assert (dict(system.parameters), system.stop_time, system.step) == before
    changed = paper_system("apidsm", Path(system.components["plant"]).parent)
    changed.stop_time, changed.parameters = 0.02, {"plant.m2": 1.8}
    with Master(changed, record=["plant.q[1]", "plant.m2"]) as master:
        rows = master.run().rows
    assert result.dtype.names == ("time", "plant.q[1]", "plant.m2") and len(result) == 21
    assert [tuple(r) for r in result.tolist()] == rows and set(result["plant.m2"]) == {1.8}


def test_simulate_reads_an_archive_and_a_bare_ssd_alike(system, tmp_path):
    from fmi_helpers import ssd_folder

    from cosim.master.ssp import SSD, write_ssp

    archive = write_ssp(system, tmp_path / "p.ssp")
    ssd = ssd_folder(system, tmp_path / "folder")
    folder = ssd.parent
    direct = cosim.simulate(system, algorithm="jacobi")
    for source in (archive, folder / SSD, folder):
        again = cosim.simulate(source, algorithm="jacobi")
        assert again.dtype == direct.dtype and np.array_equal(again, direct)


def test_simulate_refuses_bad_arguments_by_name(system):
    with pytest.raises(UsageError, match="algorithm 'euler' is not one of ordered-jacobi, gauss-seidel, jacobi"):
        cosim.simulate(system, algorithm="euler")
    with pytest.raises(UsageError, match=r"stop time 0.0015 is not a whole number of steps of 0.001"):
        cosim.simulate(system, stop_time=0.0015)
    with pytest.raises(UsageError, match="controller 'pid' is not one of apidsm, itsm, anftsm"):
        paper_system("pid")


def test_every_argument_reaches_the_run_for_a_system_and_for_a_file(system, tmp_path):
    from cosim.master.ssp import write_ssp

    archive = write_ssp(system, tmp_path / "p.ssp")
    for source in (system, archive):
        r = cosim.simulate(source, start_time=0.5, stop_time=0.51, step=0.002, parameters={"plant.m2": 2.5, "plant.q0[1]": 0.7},
                           record=["plant.m2", "plant.q[1]"], algorithm="jacobi")
        assert r.dtype.names == ("time", "plant.m2", "plant.q[1]")
        assert len(r) == 6 and r["time"][0] == 0.5 and abs(r["time"][-1] - 0.51) < 1e-12
        assert set(r["plant.m2"]) == {2.5} and r["plant.q[1]"][0] == 0.7
    assert system.start_time == 0.0 and system.components and "plant.m2" not in system.parameters


def test_numpy_scalars_are_taken_as_the_python_values_they_hold(system):
    """A sweep over np.arange hands simulate() NumPy scalars: each counts as the int, float or
    bool it holds, with the same result."""
    record = ["plant.q[1]", "plant.m2", "plant.substeps", "plant.disturbance"]
    plain = cosim.simulate(system, stop_time=0.02, record=record,
                           parameters={"plant.m2": 1.75, "plant.substeps": 3, "plant.disturbance": False})
    for m2, substeps, disturbance in ((np.float32(1.75), np.int64(3), np.bool_(False)),
                                      (np.float64(1.75), np.int32(3), np.False_),
                                      (np.arange(1.75, 2.0, 0.5)[0], np.arange(3, 4)[0], np.array(False)[()])):
        result = cosim.simulate(system, stop_time=0.02, record=record,
                                parameters={"plant.m2": m2, "plant.substeps": substeps, "plant.disturbance": disturbance})
        assert np.array_equal(result, plain)
    assert set(plain["plant.substeps"]) == {3} and not plain["plant.disturbance"].any()


def test_a_numpy_array_is_no_scalar_and_is_refused_by_name(system):
    with pytest.raises(UsageError, match=r"cannot set 'plant.m2' to array\(\[1.8, 1.9\]\): Real 'plant.m2' takes a finite number"):
        cosim.simulate(system, stop_time=0.02, parameters={"plant.m2": np.array([1.8, 1.9])})


def test_one_fmu_runs_alone_from_the_api_with_its_columns_named_by_its_model(fmus):
    result = cosim.simulate(fmus["TwoLinkArm"], stop_time=0.01, step=1e-3, parameters={"TwoLinkArm.tau[1]": 5.0})
    assert result.dtype.names == ("time", "TwoLinkArm.q[1]", "TwoLinkArm.q[2]", "TwoLinkArm.qdot[1]", "TwoLinkArm.qdot[2]")
    assert len(result) == 11 and result["TwoLinkArm.qdot[1]"][-1] != 0.0
    assert result.stopped is None and not result.terminated


@pytest.mark.slow  # starts a process of its own
def test_the_apis_names_are_visible_to_dir_and_tab_completion_before_any_is_used():
    code = "import cosim, cosim.master; print(sorted(dir(cosim))); print(sorted(dir(cosim.master)))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    top, master = (eval(line) for line in done.stdout.splitlines())
    assert {"simulate", "System", "Connection", "Master", "Observer", "open_system", "write_ssp", "paper_system",
            "SimulationResult", "EndedEarly", "master"} <= set(top)
    assert {"simulate", "CsvWriter", "OutputError", "UsageError", "ConfigurationError", "FMUError", "Status"} <= set(master)
    assert not {"importlib", "annotations", "TYPE_CHECKING"} & (set(top) | set(master))


def test_no_name_of_the_api_is_also_a_submodule_so_each_is_one_thing():
    import importlib.util

    assert [name for name in cosim.__all__ if importlib.util.find_spec(f"cosim.{name}") is not None] == []


SWEEP_TWICE = """
import sys, cosim, cosim.studies.points
print(cosim.sweep)
system = cosim.System(components={"i": sys.argv[1]}, connections=[], stop_time=0.01, step=0.001)
for _ in range(2):
    result = cosim.sweep(system, vary={"i.x0": [1.0, 2.0]}, metrics=[cosim.per_output(max)], workers=1)
    print(len(result), result.dtype.names)
"""


def test_cosim_sweep_is_the_function_however_often_it_is_called_and_whatever_was_imported_before(toy_fmus):
    """It was shadowed by its engine's subpackage once that was imported (its first call did so)."""
    done = subprocess.run([sys.executable, "-c", SWEEP_TWICE, str(toy_fmus["Integrator"])], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    first, *runs = done.stdout.splitlines()
    assert first.startswith("<function sweep at ") and len(runs) == 2 and runs[0] == runs[1] and runs[0].startswith("2 (")


def test_a_result_too_large_for_memory_is_refused_by_its_size(system):
    with pytest.raises(UsageError, match=r"^the result of 2,000,000,001 rows of 16 columns would take 256 GB: record fewer"):
        cosim.simulate(system, stop_time=2e6, step=1e-3)  # within the most steps a run takes


def test_simulate_keeps_a_row_every_output_interval_and_the_last_as_fmpy_does(tmp_path):
    from fmi_helpers import REFERENCE_FMUS
    from fmpy import simulate_fmu

    dahlquist = REFERENCE_FMUS / "Dahlquist.fmu"
    if not dahlquist.is_file():
        pytest.skip(f"the Reference FMUs are not at {REFERENCE_FMUS}")
    ours = cosim.simulate(str(dahlquist), output_interval=0.5)
    theirs = simulate_fmu(str(dahlquist), step_size=0.1, output_interval=0.5)
    assert len(ours) == len(theirs) == 21
    assert np.allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12) and np.array_equal(ours["Dahlquist.x"], theirs["x"])
    uneven = cosim.simulate(str(dahlquist), stop_time=1.0, output_interval=0.3)  # the last row in any case
    assert [round(t, 9) for t in uneven["time"]] == [0.0, 0.3, 0.6, 0.9, 1.0]
    with pytest.raises(UsageError, match=r"^output_interval 0.15 must be a whole multiple of the step 0.1$"):
        cosim.simulate(str(dahlquist), output_interval=0.15)


@pytest.mark.parametrize("every", [1, 2, 3, 7, 2500, 4000])
def test_a_row_every_output_interval_counted_from_the_start_across_blocks(toy_fmus, every):
    """2500 steps arrive in blocks of 1024 rows: the kept rows are every every-th from the first,
    wherever a block starts, and the last in any case."""
    system = cosim.System(components={"i": str(toy_fmus["Integrator"])}, connections=[], stop_time=2.5, step=0.001,
                          parameters={"i.x0": 2.0})
    result = cosim.simulate(system, output_interval=every * 0.001 if every > 1 else None, progress=False)
    kept = list(range(0, 2501, every)) + ([2500] if 2500 % every else [])
    assert [round(t * 1000) for t in result["time"]] == kept
    assert np.allclose(result["i.y"], [2.0 + k / 1000 for k in kept], rtol=0, atol=1e-9)


@pytest.mark.parametrize("every", [1, 2, 3, 5, 40])
@pytest.mark.parametrize("sizes", [[10], [3, 4, 3], [1] * 10, [7, 0, 3], [9, 1]])
def test_every_nth_keeps_the_rows_of_its_interval_and_holds_the_last_whatever_the_blocks(every, sizes):
    """One rule for the API's result, the CSV file and the plot: rows 0, every, 2 every, ... and
    the last row in any case (computed here from the whole list)."""
    from cosim.master.execution import EveryNth

    rows = list(range(sum(sizes)))
    kept, got, at = EveryNth(every), [], 0
    for size in sizes:
        start, block = kept.take(rows[at:at + size])
        assert all(row == start + i * every for i, row in enumerate(block))
        got += block
        at += size
    expected = [r for r in rows if r % every == 0]
    assert got == expected
    assert kept.held == (None if rows[-1] % every == 0 else (rows[-1], rows[-1]))


def test_an_enumerations_column_is_as_wide_as_its_standard_moves_it():
    """FMI 2.0 moves an Enumeration as an fmi2Integer (int32), FMI 3.0 as an Int64; the column's
    type follows the range the kind can hold, to the value."""
    from cosim.master.api import _dtype
    from cosim.master.kinds import FMI2, FMI3

    assert _dtype(FMI2["Enumeration"]) is np.int32 and _dtype(FMI3["Enumeration"]) is np.int64
    fits, wider = (FMI3["Enumeration"]._replace(bounds=(0, high)) for high in (2**31 - 1, 2**31))
    assert _dtype(fits) is np.int32 and _dtype(wider) is np.int64
    assert _dtype(FMI3["Int32"]) is np.int32 and _dtype(FMI2["Real"]) is np.float64


@pytest.mark.parametrize("tty, progress, shown", [(True, None, True), (True, True, True), (True, False, False), (False, None, False)])
def test_simulate_shows_its_bar_on_a_terminal_unless_told_not_to_and_is_silent_elsewhere(toy_fmus, monkeypatch, tty, progress, shown):
    """The bar by default (progress=True) on a terminal, none with progress=False; and where no
    bar can be shown, no note either (the command line's "this will take a while" is not the
    API's to say), however long the run takes."""
    import itertools

    from test_progress import Terminal

    import cosim.master.progress as bar

    ticks = itertools.count(0.0, 0.5)  # half a second a look at the clock: a long run
    monkeypatch.setattr(bar.time, "perf_counter", lambda: next(ticks))
    monkeypatch.setattr(bar, "in_notebook", lambda: False)
    terminal = Terminal(tty)
    monkeypatch.setattr(sys, "stderr", terminal)
    system = cosim.System(components={"i": str(toy_fmus["Integrator"])}, connections=[], stop_time=2.0, step=0.001)
    result = cosim.simulate(system) if progress is None else cosim.simulate(system, progress=progress)
    assert len(result) == 2001
    assert bool(terminal.parts) is shown, terminal.parts


def test_a_run_that_ends_early_warns_at_the_line_that_called_simulate(foreign3):
    """EndedEarly points at the user's own line, as a warning of a library should."""
    if "mutmut" in sys.modules:
        pytest.skip("mutmut's trampoline puts frames of its own between the caller and the library")
    system = cosim.System(components={"a": str(foreign3["Types3"])}, connections=[], parameters={"a.terminate_at": 0.2},
                          stop_time=0.5, step=0.1)
    with pytest.warns(cosim.EndedEarly) as warned:
        line = sys._getframe().f_lineno + 1
        result = cosim.simulate(system, progress=False)
    assert [round(t, 12) for t in result["time"]] == [0.0, 0.1, 0.2]
    [warning] = [w for w in warned if issubclass(w.category, cosim.EndedEarly)]
    assert (warning.filename, warning.lineno) == (__file__, line)
