"""The study engine in process (cosim/studies/, and cosim.sweep: cosim/studies/sweep.py with the paper's defaults): a
study's columns before it runs, its points run in order on toy FMUs whose results are computed
here by hand, failures as rows, the distribution (this process, forked workers, a dask cluster in
threads, a stop), the table's cells and files, resuming, the metrics and the result array's
types.  The command line's sweeps (processes of their own) are in tests/test_sweep.py."""
import json
import os
import signal
import sys
import threading

import numpy as np
import pytest

import cosim
from cosim.master.errors import UsageError
from cosim.master.system import Connection, System
from cosim.paper import sweeps
from cosim.paper.system import paper_system
from cosim.studies import distribute as distribution
from cosim.studies import metrics as metric_module
from cosim.studies import table as tables
from cosim.studies.distribute import Stop, distribute, materialize, start_method
from cosim.studies.metrics import DEFAULT, METRICS, Metric, PerOutput, final, max_abs, per_output
from cosim.studies.points import Vary, make_points
from cosim.studies.study import ERROR, Study, _with, run_point
from cosim.studies.sweep import as_array

STEP, STOP = 0.001, 0.01


@pytest.fixture
def chain(toy_fmus):
    """i (x' = u, y = x, u = 1 unconnected) -> g (y = k u): i.y = x0 + t, g.y = k (x0 + t)."""
    return System(components={"i": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
                  connections=[Connection("i.y", "g.u")], stop_time=STOP, step=STEP)


def integrated(x0: float, steps: int = round(STOP / STEP), u: float = 1.0) -> list[float]:
    """Forward Euler as the Integrator takes it, computed here: x after 0, 1, ... steps."""
    xs = [x0]
    for _ in range(steps):
        xs.append(xs[-1] + STEP * u)
    return xs


# ---- Study: its columns and checks, before anything runs

def test_a_study_knows_its_columns_before_it_runs(chain):
    study = Study(chain, [{"i.x0": 1.0}, {"i.x0": 2.0}])
    assert study.varied == ["i.x0"]
    assert study.signals == ["i.y", "g.y"]
    assert study.needed == ["i.y", "g.y"]
    assert study.result_columns == ["final(i.y)", "final(g.y)", "max_abs(i.y)", "max_abs(g.y)"]
    assert study.columns == ["i.x0", *study.result_columns, ERROR] and ERROR == "error"


def test_record_chooses_the_signals_and_a_metric_of_its_own_variables_adds_only_those(chain):
    assert Study(chain, [{"i.x0": 1.0}], record=["g.*"]).signals == ["g.y"]

    class Span(Metric):  # reads i.y only, whatever the study records
        name, record = "span", ("i.y",)

        def columns(self, recorded):
            return [f"span of {', '.join(recorded)}"]

        def compute(self, time, signals):
            return [float(signals["i.y"][-1] - signals["i.y"][0])]

    alone = Study(chain, [{"i.x0": 1.0}], metrics=(Span(),))
    assert alone.signals == [] and alone.needed == ["i.y"] and alone.result_columns == ["span of i.y"]
    both = Study(chain, [{"i.x0": 1.0}], metrics=(Span(), final), record=["g.y"])
    assert both.signals == ["g.y"] and both.needed == ["g.y", "i.y"] and both.result_columns == ["span of i.y", "final(g.y)"]
    [row] = both.run(workers=1)
    assert row["results"][0] == integrated(1.0)[-1] - 1.0 and row["results"][1] == integrated(1.0)[-1] and row["error"] == ""


@pytest.mark.parametrize("points, metrics, message", [
    ([], DEFAULT, "a study needs at least one point"),
    ([{}], DEFAULT, "a study varies at least one variable (--vary)"),
    ([{"i.x0": 1.0}], (), "a study reports at least one metric"),
])
def test_a_study_without_points_variables_or_metrics_is_refused(chain, points, metrics, message):
    with pytest.raises(UsageError) as info:
        Study(chain, points, metrics=metrics)
    assert str(info.value) == message


def test_a_study_is_checked_with_its_first_point_before_it_runs(chain):
    class Needs(PerOutput):
        record = ("i.nothing",)

    with pytest.raises(UsageError) as info:
        Study(chain, [{"i.x0": 1.0}], metrics=(Needs(max),))
    assert str(info.value) == "the metrics need 'i.nothing', which this system does not have"
    with pytest.raises(UsageError, match="instance 'i' has no variable 'nothing'"):
        Study(chain, [{"i.nothing": 1.0}])
    with pytest.raises(UsageError, match=r"^.*'no'"):
        Study(chain, [{"no.x0": 1.0}])


# ---- running the points

def test_each_point_runs_with_its_values_in_the_points_order(chain):
    points = [{"i.x0": 2.0, "g.k": 3.0}, {"i.x0": -5.0, "g.k": 0.5}, {"i.x0": 0.0, "g.k": -1.0}]
    study = Study(chain, points)
    seen = []
    rows = study.run(workers=1, on_result=seen.append)
    assert [r["index"] for r in rows] == [0, 1, 2] and seen == rows
    for row, point in zip(rows, points):
        xs = integrated(point["i.x0"])
        assert row["values"] == point and row["error"] == ""
        assert row["results"] == [xs[-1], point["g.k"] * xs[-1], max(abs(x) for x in xs), max(abs(point["g.k"] * x) for x in xs)]
    assert chain.parameters == {}  # the base system is left as it was


def test_skipped_points_are_not_run(chain):
    study = Study(chain, [{"i.x0": float(v)} for v in range(4)])
    assert [r["index"] for r in study.run(workers=1, skip={0, 2})] == [1, 3]
    assert [t.index for t in study.tasks({1})] == [0, 2, 3]


def test_a_failing_point_is_a_row_with_its_error_in_one_line_and_the_others_run(toy_fmus):
    system = System(components={"f": str(toy_fmus["Faulty"])}, connections=[], stop_time=STOP, step=STEP)
    study = Study(system, [{"f.mode": 0}, {"f.mode": 5}, {"f.mode": 3}, {"f.mode": 0}], record=["f.y"])
    ok, failed, ended, again = study.run(workers=1)
    assert ok["error"] == again["error"] == "" and ok["results"] == again["results"]
    assert ok["results"][0] == pytest.approx(STOP, abs=1e-15)
    assert failed["results"] == [None, None] and failed["values"] == {"f.mode": 5}
    assert "fmi2DoStep" in failed["error"] and "announced error" in failed["error"]
    assert "\n" not in failed["error"] and "  " not in failed["error"]
    assert ended["results"] == [None, None]  # fmi2Discard: the run ended before its stop time, and the point has no results
    assert ended["error"] == "the run ended early: instance 'f' asked to terminate at t = 0 s (its last successful time)"


def test_a_point_whose_metric_fails_says_why(chain):
    def broken(values):
        raise ValueError("cannot")

    [row] = Study(chain, [{"i.x0": 1.0}], metrics=(per_output(broken),), record=["i.y"]).run(workers=1)
    assert row == {"index": 0, "values": {"i.x0": 1.0}, "results": [None], "error": "cannot"}

    def silent(values):
        raise ArithmeticError()

    [row] = Study(chain, [{"i.x0": 1.0}], metrics=(per_output(silent),), record=["i.y"]).run(workers=1)
    assert row["error"] == "ArithmeticError"


def test_run_point_gives_metrics_numpy_arrays_of_the_recorded_types(chain):
    got = {}

    def keep(values):
        got.setdefault("arrays", []).append(values)
        return values[-1]

    study = Study(chain, [{"i.x0": 1.5}], metrics=(per_output(keep, "last"),))
    task = study.tasks()[0]
    result = run_point(task, study.bundle())
    assert result["results"] == [integrated(1.5)[-1], integrated(1.5)[-1]] and type(result["results"][0]) is float
    assert all(a.dtype == np.float64 and a.shape == (11,) for a in got["arrays"])
    assert study.bundle() == chain.components and study.bundle() is not chain.components


# ---- distribution

def _where(task: dict, bundle: dict) -> dict:
    return {"index": task["index"], "pid": os.getpid(), "bundle": bundle,
            "signals": (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))}


def test_one_worker_runs_in_this_process_and_more_in_workers_that_leave_signals_to_the_parent():
    tasks = [{"index": i} for i in range(6)]
    here = distribute(_where, tasks, {"a": "/x.fmu"}, workers=1)
    assert [r["index"] for r in here] == list(range(6)) and {r["pid"] for r in here} == {os.getpid()}
    assert here[0]["bundle"] == {"a": "/x.fmu"}
    lone = distribute(_where, tasks[:1], {}, workers=8)  # no more workers than tasks: one, this process
    assert lone[0]["pid"] == os.getpid()
    seen = []
    there = distribute(_where, list(reversed(tasks)), {}, workers=2, on_result=seen.append)
    assert [r["index"] for r in there] == list(range(6)) and sorted(r["index"] for r in seen) == list(range(6))
    assert os.getpid() not in {r["pid"] for r in there} and len({r["pid"] for r in there}) <= 2
    assert {r["signals"] for r in there} == {(signal.SIG_IGN, signal.SIG_DFL)}


def test_by_default_there_is_a_worker_per_core_and_none_beyond_the_tasks(monkeypatch):
    monkeypatch.setattr(distribution.os, "cpu_count", lambda: 1)
    assert {r["pid"] for r in distribute(_where, [{"index": i} for i in range(3)], {})} == {os.getpid()}
    monkeypatch.setattr(distribution.os, "cpu_count", lambda: None)
    assert {r["pid"] for r in distribute(_where, [{"index": i} for i in range(3)], {})} == {os.getpid()}


def test_a_stop_starts_no_other_task_and_returns_the_finished_ones():
    stop = Stop()
    done = []

    def first_then_stop(result):
        done.append(result["index"])
        stop.stop("enough")

    rows = distribute(_where, [{"index": i} for i in range(5)], {}, workers=1, stop=stop, on_result=first_then_stop)
    assert [r["index"] for r in rows] == [0] == done and stop.reason == "enough"
    stop.stop("again")
    assert stop.reason == "enough"  # the first reason stays
    assert Stop().reason is None


def _slow(task: dict, bundle: dict) -> dict:
    import time

    time.sleep(0.02 * task["index"])
    return {"index": task["index"]}


def test_a_stop_in_workers_lets_the_tasks_under_way_finish_and_returns_them_in_order():
    stop = Stop()
    rows = distribute(_slow, [{"index": i} for i in range(12)], {}, workers=2, stop=stop, on_result=lambda r: stop.stop())
    indices = [r["index"] for r in rows]
    assert indices == sorted(indices) and 1 <= len(indices) < 12


def test_a_worker_is_forked_only_on_linux_where_no_other_thread_runs(monkeypatch):
    threads = [1]
    monkeypatch.setattr(distribution.threading, "active_count", lambda: threads[0])
    assert start_method() == ("fork" if sys.platform.startswith("linux") else "spawn")
    threads[0] = 2
    assert start_method() == "spawn"
    threads[0] = 1
    monkeypatch.setattr(distribution.sys, "platform", "win32")
    assert start_method() == "spawn"
    monkeypatch.undo()
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        assert start_method() == "spawn"  # the real count
    finally:
        release.set()
        other.join()


def test_a_bundle_of_bytes_is_written_once_per_content_and_again_if_removed(tmp_path):
    original = tmp_path / "model.fmu"
    original.write_bytes(b"PK one")
    paths = materialize({"a": original, "b": b"PK two", "c": b"PK two", "d": b"PK three"})
    assert paths["a"] == str(original) and isinstance(paths["a"], str)
    assert paths["b"] == paths["c"] != paths["d"] and os.path.basename(paths["b"]) == "b.fmu"
    assert open(paths["b"], "rb").read() == b"PK two" and open(paths["d"], "rb").read() == b"PK three"
    assert materialize({"x": bytearray(b"PK two")})["x"] == paths["b"]
    os.remove(paths["d"])
    again = materialize({"d": b"PK three"})["d"]
    assert os.path.isfile(again) and open(again, "rb").read() == b"PK three"


def _read_bundle(task: dict, bundle: dict) -> dict:
    return {"index": task["index"], "kinds": sorted(type(v).__name__ for v in bundle.values()),
            "sizes": sorted(len(v) for v in bundle.values())}


def test_on_a_dask_cluster_the_fmus_travel_as_bytes_and_the_results_come_back_in_order(tmp_path):
    distributed = pytest.importorskip("distributed", reason="the test extras' dask.distributed")
    fmu = tmp_path / "a.fmu"
    fmu.write_bytes(b"x" * 1234)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        seen = []
        rows = distribute(_read_bundle, [{"index": i} for i in (3, 1, 2, 0)], {"a": str(fmu)}, scheduler=cluster.scheduler_address,
                          on_result=seen.append)
        assert [r["index"] for r in rows] == [0, 1, 2, 3] and len(seen) == 4
        assert all(r["kinds"] == ["bytes"] and r["sizes"] == [1234] for r in rows)
        stop = Stop()
        some = distribute(_slow, [{"index": i} for i in range(12)], {"a": str(fmu)}, scheduler=cluster.scheduler_address, stop=stop,
                          on_result=lambda r: stop.stop())
        assert 1 <= len(some) < 12 and [r["index"] for r in some] == sorted(r["index"] for r in some)


@pytest.mark.slow  # waits out the client's 3 s timeout
def test_a_scheduler_that_does_not_answer_is_named():
    pytest.importorskip("distributed", reason="the test extras' dask.distributed")
    with pytest.raises(UsageError) as info:
        distribute(_where, [{"index": 0}], {}, scheduler="tcp://127.0.0.1:9")
    assert str(info.value).startswith("--scheduler 'tcp://127.0.0.1:9': cannot connect: ")


# ---- the table

@pytest.mark.parametrize("value, text", [
    (None, ""), (True, "true"), (False, "false"), (b"\x00\xff", "00ff"), (bytearray(b"\x10"), "10"),
    (0.1, "0.1"), (1e-300, "1e-300"), (2.0, "2.0"), (7, "7"), (2**64 - 1, "18446744073709551615"), ("a,b", "a,b"),
    (np.float64(0.1), "0.1"),
])
def test_a_cell_is_the_value_as_python_writes_it(value, text):
    assert tables.cell(value) == text


def test_the_table_keeps_the_points_order_and_writes_at_most_once_a_second(tmp_path, monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(tables.time, "monotonic", lambda: clock[0])
    path = tmp_path / "t.csv"
    points = [{"a.x": 1.5}, {"a.x": 2.5}, {"a.x": 3.5}]
    table = tables.Table(path, ["a.x", "r", ERROR], ["a.x"], points)
    table.add({"index": 2, "values": points[2], "results": [None], "error": "failed, badly"})
    assert path.read_text() == 'a.x,r,error\n3.5,,"failed, badly"\n' and not table.complete
    clock[0] += 0.5
    table.add({"index": 0, "values": points[0], "results": [0.1], "error": ""})
    assert path.read_text() == 'a.x,r,error\n3.5,,"failed, badly"\n'  # half a second: not yet
    clock[0] += 0.5
    table.add({"index": 1, "values": points[1], "results": [True], "error": ""})
    expected = 'a.x,r,error\n1.5,0.1,\n2.5,true,\n3.5,,"failed, badly"\n'
    assert path.read_text() == expected == table.text() and table.complete
    table.write_json(tmp_path / "t.json", table.complete)
    assert json.loads((tmp_path / "t.json").read_text()) == {
        "columns": ["a.x", "r", "error"], "points": 3, "complete": True,
        "rows": [{"a.x": "1.5", "r": "0.1", "error": ""}, {"a.x": "2.5", "r": "true", "error": ""},
                 {"a.x": "3.5", "r": "", "error": "failed, badly"}]}
    assert (tmp_path / "t.json").read_text().endswith("}\n")
    kept = tables.Table(None, ["a.x", "r", ERROR], ["a.x"], points, kept={0: ["1.5", "0.1", ""]})
    kept.write()  # no file: nothing
    assert kept.rows == {0: ["1.5", "0.1", ""]} and not kept.complete and list(tmp_path.iterdir()) == [path, tmp_path / "t.json"]


def test_resume_keeps_the_rows_of_the_same_study_and_refuses_another(tmp_path):
    columns, varied = ["a.x", "b.y", "r", ERROR], ["a.x", "b.y"]
    points = [{"a.x": 1.0, "b.y": "p"}, {"a.x": 2.0, "b.y": "q"}, {"a.x": 3.0, "b.y": "r"}]
    path = tmp_path / "partial.csv"
    assert tables.resume(path, columns, varied, points) == {}  # no file yet
    path.write_text("")
    assert tables.resume(path, columns, varied, points) == {}
    path.write_text("a.x,b.y,r,error\n3.0,r,9.5,\n1.0,p,1\n1.0,p,,it failed\n")  # the second row was cut short
    assert tables.resume(path, columns, varied, points) == {2: ["3.0", "r", "9.5", ""], 0: ["1.0", "p", "", "it failed"]}
    path.write_text("a.x,b.y,r,error\n4.0,p,1,\n")
    with pytest.raises(UsageError) as info:
        tables.resume(path, columns, varied, points)
    assert str(info.value) == f"--resume: row 2 of {str(path)!r} (4.0, p) is no point of this sweep"
    path.write_text("a.x,c,d,e,f,error\n")
    with pytest.raises(UsageError) as info:
        tables.resume(path, columns, varied, points)
    assert str(info.value) == (f"--resume: {str(path)!r} has the columns a.x, c, d, e, ..., not this sweep's (a.x, b.y, r, error): "
                               "give the file of the same sweep")
    path.write_text("a.x\n")
    with pytest.raises(UsageError) as info:
        tables.resume(path, ["a", "b", "c", "d", "e"], ["a"], [{"a": 1}])
    assert str(info.value).endswith("has the columns a.x, not this sweep's (a, b, c, d, ...): give the file of the same sweep")
    with pytest.raises(UsageError) as info:
        tables.resume(tmp_path, columns, varied, points)
    assert str(info.value).startswith(f"--resume: cannot read {str(tmp_path)!r}: ")


# ---- metrics

def test_per_output_names_its_columns_and_computes_in_the_recorded_order():
    def spread(values):
        return float(values.max() - values.min())

    metric = per_output(spread)
    assert isinstance(metric, PerOutput) and metric.name == "spread" and metric.record is None and repr(metric) == "<metric spread>"
    assert per_output(spread, "range").columns(["a.y", "b.z"]) == ["range(a.y)", "range(b.z)"]
    assert metric.compute(np.arange(3.0), {"a.y": np.array([1.0, 4.0, 2.0]), "b.z": np.array([0.0, -1.0, 0.5])}) == [3.0, 1.5]


def test_the_built_in_metrics_are_the_final_and_the_largest_absolute_value():
    assert METRICS == {"final": final, "max_abs": max_abs} and DEFAULT == (final, max_abs)
    assert final.compute(None, {"a": np.array([3, -7, 2], dtype=np.int32)}) == [2] and type(final.compute(None, {"a": np.array([2])})[0]) is int
    assert final.compute(None, {"a": np.array([True, False])}) == [False]
    assert final.compute(None, {"a": np.array(["x", "y"], dtype=object)}) == ["y"]
    assert max_abs.compute(None, {"a": np.array([3, -7, 2]), "b": np.array([-0.5, 0.25])}) == [7.0, 0.5]
    assert type(max_abs.compute(None, {"a": np.array([3])})[0]) is float
    assert metric_module.final_value(np.array([1.0, 2.5])) == 2.5


def test_a_metric_must_say_its_columns_and_results():
    with pytest.raises(NotImplementedError):
        Metric().columns([])
    with pytest.raises(NotImplementedError):
        Metric().compute(None, {})
    assert Metric.name == "" and Metric.record is None


# ---- cosim.sweep, its points and its metrics

def test_sweep_gives_a_row_per_point_typed_and_leaves_the_system_alone(chain):
    result = cosim.sweep(chain, vary={"i.x0": [1.0, -2.0], "g.k": (0.0, 2.0, 3)}, workers=1, progress=False)
    assert result.dtype.names == ("i.x0", "g.k", "final(i.y)", "final(g.y)", "max_abs(i.y)", "max_abs(g.y)", "error")
    assert [result.dtype[n] for n in result.dtype.names] == [np.dtype(float)] * 6 + [np.dtype(object)]
    assert list(result["i.x0"]) == [1.0, 1.0, 1.0, -2.0, -2.0, -2.0] and list(result["g.k"]) == [0.0, 1.0, 2.0] * 2
    for row in result:
        xs = integrated(row["i.x0"])
        assert row["final(i.y)"] == xs[-1] and row["final(g.y)"] == row["g.k"] * xs[-1] and row["error"] == ""
    assert chain.parameters == {} and chain.stop_time == STOP


def test_sweep_takes_the_run_and_the_overrides_and_reports_what_failed(toy_fmus, chain):
    result = cosim.sweep(chain, vary={"i.x0": [1.0]}, stop_time=0.005, step=0.0005, parameters={"g.k": 4.0}, record=["g.y"],
                         metrics=[final], algorithm="jacobi", workers=1, progress=False)
    xs = [1.0]
    for _ in range(10):  # 0.005 s at 0.5 ms
        xs.append(xs[-1] + 0.0005)
    assert result.dtype.names == ("i.x0", "final(g.y)", "error")
    assert result["final(g.y)"][0] == 4.0 * xs[-1]
    faulty = System(components={"f": str(toy_fmus["Faulty"])}, connections=[], stop_time=STOP, step=STEP)
    failed = cosim.sweep(faulty, vary={"f.mode": [0, 5]}, workers=1, progress=False)
    assert np.isnan(failed["final(f.y)"][1]) and failed["error"][0] == "" and "fmi2DoStep" in failed["error"][1]
    assert failed["f.mode"].dtype == np.int64 and list(failed["f.mode"]) == [0, 5]


def test_sweep_draws_a_latin_hypercube_of_its_seed(chain):
    a = cosim.sweep(chain, vary={"i.x0": (0.0, 1.0), "g.k": (-1.0, 1.0)}, samples=4, seed=7, metrics=[final], workers=1, progress=False)
    b = cosim.sweep(chain, vary={"i.x0": (0.0, 1.0), "g.k": (-1.0, 1.0)}, samples=4, seed=7, metrics=[final], workers=1, progress=False)
    c = cosim.sweep(chain, vary={"i.x0": (0.0, 1.0), "g.k": (-1.0, 1.0)}, samples=4, seed=8, metrics=[final], workers=1, progress=False)
    assert len(a) == 4 and np.array_equal(a, b) and not np.array_equal(a["i.x0"], c["i.x0"])
    assert sorted(int(v * 4) for v in a["i.x0"]) == [0, 1, 2, 3] and sorted(int((v + 1) * 2) for v in a["g.k"]) == [0, 1, 2, 3]


def test_sweep_opens_a_file_and_refuses_without_vary(chain, tmp_path):
    from cosim.master.ssp import write_ssp

    archive = write_ssp(chain, tmp_path / "chain.ssp")
    result = cosim.sweep(str(archive), vary={"i.x0": [3.0]}, metrics=[final], workers=1, progress=False)
    assert result["final(i.y)"][0] == integrated(3.0)[-1]
    for vary in (None, {}):
        with pytest.raises(UsageError) as info:
            cosim.sweep(chain, vary=vary)
        assert str(info.value) == "sweep() needs vary={'instance.variable': [values] or (start, stop, count)}"


@pytest.mark.parametrize("spec, expected", [
    ([1, 2], {"values": (1, 2)}),
    (np.array([0.5, 1.5]), {"values": (0.5, 1.5)}),
    ((1, 3, 3), {"span": (1.0, 3.0, 3)}),
    ((1, 3), {"span": (1.0, 3.0, None)}),
    ((1, 3, True), {"values": (1, 3, True)}),  # a Boolean is no count
    ((True, 3), {"values": (True, 3)}),  # nor an end of a range
    (("a", "b"), {"values": ("a", "b")}),
    (range(2), {"values": (0, 1)}),
])
def test_vary_of_the_api_is_a_list_or_a_range(spec, expected):
    varies, _ = make_points({"a.x": spec}, samples=None if expected.get("span", (0, 0, 1))[2] is not None else 2)
    assert varies == [Vary("a.x", **expected)]
    assert all(type(v) in (int, float, bool, str) for v in varies[0].values or ())


@pytest.mark.parametrize("vary, message", [
    ({"a.x": []}, "vary 'a.x': no values given"),
    ({"a.x": "12"}, "vary 'a.x': give a list of values or a (start, stop, count) range, not '12'"),
    ({"a.x": 5}, "vary 'a.x': give a list of values or a (start, stop, count) range, not 5"),
    ({}, "a sweep varies at least one variable (--vary NAME=V1,V2,..., NAME=START:STOP:N or, with --samples, NAME=START:STOP)"),
])
def test_a_bad_vary_of_the_api_is_named(vary, message):
    with pytest.raises(UsageError) as info:
        make_points(vary)
    assert str(info.value) == message


def test_make_points_takes_parsed_varies_too():
    from cosim.studies.points import parse_vary

    varies, points = make_points([parse_vary("a.x=1,2"), parse_vary("b.y=0:1:2")])
    assert [v.name for v in varies] == ["a.x", "b.y"] and points == [{"a.x": 1, "b.y": 0.0}, {"a.x": 1, "b.y": 1.0},
                                                                       {"a.x": 2, "b.y": 0.0}, {"a.x": 2, "b.y": 1.0}]


def test_the_paper_system_is_told_apart_and_gets_the_papers_figures(fmu_dir, chain):
    paper = paper_system("apidsm", fmu_dir)
    assert sweeps.is_paper_system(paper) and not sweeps.is_paper_system(chain)
    swapped = System(components={"plant": paper.components["controller"], "controller": paper.components["plant"]}, connections=[])
    assert not sweeps.is_paper_system(swapped)
    assert not sweeps.is_paper_system(System(components={"plant": paper.components["plant"]}, connections=[]))
    assert not sweeps.is_paper_system(System(components={"plant": "/no/such.fmu", "controller": "/no/such.fmu"}, connections=[]))
    [figures] = sweeps.default_metrics(paper, None)
    assert isinstance(figures, sweeps.PaperFigures) and figures.horizon == 2.0 and figures.record == sweeps.ERROR_COLUMNS + sweeps.TORQUE_COLUMNS
    assert sweeps.default_metrics(paper, 1.5)[0].horizon == 1.5
    assert sweeps.default_metrics(chain, None) == DEFAULT
    with pytest.raises(UsageError) as info:
        sweeps.default_metrics(chain, 1.0)
    assert str(info.value) == "--horizon is the window of the paper's figures; this system is not the paper's"
    assert figures.columns([]) == ["IAE[1]", "IAE[2]", "ITAE[1]", "ITAE[2]", "TV[1]", "TV[2]"]


def test_metrics_are_named_as_the_command_line_names_them(fmu_dir, chain):
    paper = paper_system("apidsm", fmu_dir)
    assert sweeps.metrics_named([], chain, None) == DEFAULT
    assert sweeps.metrics_named(["max_abs", "final"], chain, None) == (max_abs, final)
    [figures] = sweeps.metrics_named(["paper"], paper, 1.0)
    assert isinstance(figures, sweeps.PaperFigures) and figures.horizon == 1.0
    with pytest.raises(UsageError) as info:
        sweeps.metrics_named(["paper"], chain, None)
    assert str(info.value) == "--metric paper: the paper's figures need the paper's system (a plant and one of our controllers)"
    with pytest.raises(UsageError) as info:
        sweeps.metrics_named(["final", "rms"], chain, None)
    assert str(info.value) == "--metric 'rms' is not one of paper, final, max_abs"


def test_the_papers_figures_of_a_point_are_the_trapezoid_sums_of_its_run(fmu_dir):
    """IAE, ITAE over [0, 1] s and TV after 0.5 s per joint, summed here from the recorded run."""
    paper = paper_system("apidsm", fmu_dir)
    result = cosim.sweep(paper, vary={"plant.m2": [2.2]}, stop_time=1.2, workers=1, horizon=1.0, progress=False)
    run = cosim.simulate(paper, stop_time=1.2, parameters={"plant.m2": 2.2}, record=["controller.e*", "controller.tau*"], progress=False)
    t = run["time"]
    inside = t <= 1.0 + 1e-9
    for j in (1, 2):
        e, tau = np.abs(run[f"controller.e[{j}]"]), run[f"controller.tau[{j}]"]
        iae = sum(0.5 * (t[k] - t[k - 1]) * (e[k - 1] + e[k]) for k in range(1, len(t)) if inside[k])
        itae = sum(0.5 * (t[k] - t[k - 1]) * (t[k - 1] * e[k - 1] + t[k] * e[k]) for k in range(1, len(t)) if inside[k])
        tail = t >= 0.5 - 1e-9
        tv = np.sum(np.abs(np.diff(tau[tail]))) / (t[-1] - t[tail][0])
        assert result[f"IAE[{j}]"][0] == pytest.approx(iae, rel=1e-12)
        assert result[f"ITAE[{j}]"][0] == pytest.approx(itae, rel=1e-12)
        assert result[f"TV[{j}]"][0] == pytest.approx(tv, rel=1e-12)
    assert result["IAE[1]"][0] != result["IAE[2]"][0]


@pytest.mark.parametrize("rows, kinds", [
    ([[1, ""], [2, ""]], [np.int64]),
    ([[True, ""], [False, ""]], [np.bool_]),
    ([[True, ""], [None, "x"]], [object]),  # a missing Boolean is no False
    ([[2**63, ""], [1, ""]], [np.uint64]),
    ([[-1, ""], [2**64, ""]], [object]),
    ([[1, ""], [None, "x"]], [np.float64]),
    ([[2**60 + 1, ""], [None, "x"]], [object]),  # not exact as a float
    ([[1.5, ""], [2, ""]], [np.float64]),
    ([[None, "x"], [None, "y"]], [np.float64]),
    ([["a", ""], [1, ""]], [object]),
    ([[b"\x01", ""], [b"\x02", ""]], [object]),
    ([[True, ""], [1, ""]], [object]),
])
def test_the_result_array_holds_each_column_as_exactly_as_its_values_allow(rows, kinds):
    array = as_array(["v", ERROR], rows)
    assert array.dtype["v"] == np.dtype(kinds[0]) and array.dtype[ERROR] == np.dtype(object)
    for got, row in zip(array, rows):
        if row[0] is None and kinds[0] is np.float64:
            assert np.isnan(got["v"])
        else:
            assert got["v"] == row[0] and type(got["v"].item() if hasattr(got["v"], "item") else got["v"]) in (type(row[0]), int, float)
        assert got[ERROR] == row[1]


# ---- what the first run of the mutation score let through

def test_a_study_of_every_fmi3_type_reads_the_numeric_outputs_an_arrays_elements_each_and_keeps_their_types(foreign3):
    system = System(components={"a": str(foreign3["Types3"])}, connections=[], stop_time=0.2, step=0.1,
                    parameters={"a.Int32_in": 7, "a.UInt64_in": 2**64 - 1, "a.Boolean_in": True, "a.String_in": "s"})
    study = Study(system, [{"a.Int8_in": -3}, {"a.Int8_in": 4}], metrics=(final,))
    numeric = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean")
    assert study.signals == [f"a.{kind}_out" for kind in numeric] + ["a.vector_out[1]", "a.vector_out[2]", "a.vector_out[3]"]
    assert "a.vector_out" in study.needed and "a.String_out" not in study.needed
    first, second = study.run(workers=1)
    got = dict(zip(study.signals, first["results"]))
    assert got["a.Int32_out"] == 7 and type(got["a.Int32_out"]) is int
    assert got["a.UInt64_out"] == 2**64 - 1 and type(got["a.UInt64_out"]) is int
    assert got["a.Boolean_out"] is True and got["a.Int8_out"] == -3 and dict(zip(study.signals, second["results"]))["a.Int8_out"] == 4
    assert type(got["a.Float64_out"]) is float and first["error"] == ""
    table = as_array(study.columns, [[r["values"]["a.Int8_in"], *r["results"], r["error"]] for r in (first, second)])
    assert table["final(a.UInt64_out)"].dtype == np.uint64 and table["final(a.Boolean_out)"].dtype == np.bool_
    assert table["final(a.Int32_out)"].dtype == np.int64 and table["a.Int8_in"].dtype == np.int64


def test_a_point_runs_the_fmus_its_bundle_names(chain, tmp_path):
    """The tasks carry no FMU (they travel once, in the bundle, and a worker of a cluster gets them
    as bytes): the point runs the bundle's, and every task shares one frame of the system."""
    study = Study(chain, [{"i.x0": 2.0}, {"i.x0": 3.0}], metrics=(final,), record=["i.y"])
    task, other = study.tasks()
    assert task.shared is other.shared and task.shared.frame.components == {} and chain.components
    assert task.shared.frame.connections == chain.connections and task.shared.frame.stop_time == chain.stop_time
    shipped = {name: open(path, "rb").read() for name, path in chain.components.items()}
    result = run_point(task, shipped)
    assert result["error"] == "" and result["results"] == [integrated(2.0)[-1]]
    copied = _with(chain, {"g.k": 2.0}, {"i": "/a.fmu", "g": "/b.fmu"})
    assert copied.components == {"i": "/a.fmu", "g": "/b.fmu"} and copied.parameters == {"g.k": 2.0} and chain.components != copied.components
    assert copied.connections == chain.connections and copied.connections is not chain.connections
    assert _with(chain, {}).components == chain.components and _with(chain, {}).components is not chain.components


def test_a_study_checks_its_algorithm_and_hands_its_distribution_on(chain, monkeypatch):
    with pytest.raises(UsageError, match="bogus"):
        Study(chain, [{"i.x0": 1.0}], algorithm="bogus")
    import cosim.studies.study as study_module

    seen = {}

    def spy(function, tasks, bundle, workers, scheduler, stop, on_result):
        seen.update(function=function, tasks=tasks, bundle=bundle, workers=workers, scheduler=scheduler, stop=stop, on_result=on_result)
        return []

    monkeypatch.setattr(study_module, "distribute", spy)
    stop, note = Stop(), print
    Study(chain, [{"i.x0": 1.0}, {"i.x0": 2.0}]).run(workers=3, scheduler="tcp://h:1", stop=stop, on_result=note, skip={0})
    assert seen["function"] is run_point and [t.index for t in seen["tasks"]] == [1] and seen["bundle"] == chain.components
    assert (seen["workers"], seen["scheduler"], seen["stop"], seen["on_result"]) == (3, "tcp://h:1", stop, note)


def _pid(values) -> int:
    return os.getpid()


def feedback(toy_fmus) -> System:
    """i -> g -> i: x' = k x; the order of the transfers matters (Jacobi lags g's output a step)."""
    return System(components={"i": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
                  connections=[Connection("i.y", "g.u"), Connection("g.y", "i.u")], stop_time=STOP, step=STEP)


def test_sweep_takes_each_of_its_arguments(toy_fmus, chain):
    loop = feedback(toy_fmus)
    rows = {algorithm: cosim.sweep(loop, vary={"g.k": [2.0]}, parameters={"i.x0": 1.0}, metrics=[final], record=["i.y"],
                                   algorithm=algorithm, workers=1, progress=False) for algorithm in ("ordered-jacobi", "jacobi")}
    x = 1.0
    for _ in range(10):  # ordered Jacobi: g reads i's output of this instant, i reads g's
        x += STEP * 2.0 * x
    assert rows["ordered-jacobi"]["final(i.y)"][0] == x and rows["jacobi"]["final(i.y)"][0] != x
    counted = cosim.sweep(chain, vary={"i.x0": [1.0]}, stop_time=0.004, step=0.0005, metrics=[per_output(len, "rows")], record=["i.y"],
                          workers=1, progress=False)
    assert counted["rows(i.y)"][0] == 9  # 0.004 s at 0.5 ms: 8 steps, 9 rows
    here = cosim.sweep(chain, vary={"i.x0": [1.0, 2.0]}, metrics=[per_output(_pid, "pid")], record=["i.y"], workers=1, progress=False)
    assert set(here["pid(i.y)"]) == {os.getpid()}
    there = cosim.sweep(chain, vary={"i.x0": [1.0, 2.0]}, metrics=[per_output(_pid, "pid")], record=["i.y"], workers=2, progress=False)
    assert os.getpid() not in set(there["pid(i.y)"])


def test_sweep_without_a_system_studies_the_papers_loop_of_the_controller_named(fmu_dir, monkeypatch):
    import cosim.paper.system as paper_module

    asked = []

    def paper(controller="apidsm", fmu_dir_=None, fmi_version=2):
        asked.append(controller)
        return paper_system(controller, fmu_dir)

    monkeypatch.setattr(paper_module, "paper_system", paper)
    result = cosim.sweep(vary={"plant.m2": [2.0]}, stop_time=0.6, workers=1, progress=False)
    assert asked == ["apidsm"] and result.dtype.names[:3] == ("plant.m2", "IAE[1]", "IAE[2]")
    cosim.sweep(vary={"plant.m2": [2.0]}, controller="itsm", stop_time=0.6, workers=1, progress=False)
    assert asked == ["apidsm", "itsm"]
    assert sweeps.metrics_named([], paper_system("apidsm", fmu_dir), 1.5)[0].horizon == 1.5


class _Terminal:
    def __init__(self):
        self.text = []

    def isatty(self):
        return True

    def write(self, text):
        self.text.append(text)

    def flush(self):
        pass


def test_sweep_shows_a_bar_counting_its_points_unless_told_not_to(chain, monkeypatch):
    import cosim.master.progress as progress

    clock = [0.0]

    def tick():
        clock[0] += 1.0  # every look at the clock a second later: past the bar's half second at once
        return clock[0]

    monkeypatch.setattr(progress.time, "perf_counter", tick)
    for shown in (True, False):
        terminal = _Terminal()
        monkeypatch.setattr(progress.sys, "stderr", terminal)
        cosim.sweep(chain, vary={"i.x0": [1.0, 2.0, 3.0]}, metrics=[final], workers=1, **({} if shown else {"progress": False}))
        drawn = "".join(terminal.text)
        if shown:
            assert "3/3 points" in drawn and "1/3 points" in drawn and drawn.endswith("\r" + " " * 79 + "\r")
        else:
            assert drawn == ""


def test_a_bundles_folder_is_named_for_the_study_and_removed_at_exit(monkeypatch):
    registered = []
    monkeypatch.setattr(distribution.atexit, "register", lambda *args: registered.append(args))
    path = materialize({"m": b"PK a bundle of its own " + os.urandom(8)})["m"]
    folder = os.path.dirname(path)
    assert os.path.basename(folder).startswith("cosim-study-")
    assert registered == [(distribution.shutil.rmtree, folder, True)]
    distribution.shutil.rmtree(folder, True)


# ---- what the second run let through

def _thread(values) -> str:
    return threading.current_thread().name


def test_sweep_runs_on_the_scheduler_given_and_leaves_the_systems_parameters_alone(chain):
    distributed = pytest.importorskip("distributed", reason="the test extras' dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        result = cosim.sweep(chain, vary={"i.x0": [1.0, 2.0]}, parameters={"g.k": 4.0}, metrics=[per_output(_thread, "thread")],
                             record=["i.y"], scheduler=cluster.scheduler_address, progress=False)
    assert all(name != "MainThread" for name in result["thread(i.y)"]) and list(result["error"]) == ["", ""]
    assert chain.parameters == {}


def test_only_our_plant_with_one_of_our_controllers_is_the_papers_system(fmu_dir, toy_fmus):
    paper = paper_system("apidsm", fmu_dir)
    assert not sweeps.is_paper_system(System(components={"plant": paper.components["plant"], "controller": str(toy_fmus["Gain"])},
                                             connections=[]))
    assert not sweeps.is_paper_system(System(components={"plant": str(toy_fmus["Gain"]), "controller": paper.components["controller"]},
                                             connections=[]))


@pytest.mark.parametrize("values, kind", [
    ([-(2**63), 2**63 - 1], np.int64), ([0, 2**63], np.uint64), ([2**64 - 1, 1], np.uint64), ([-1, 2**63], object),
    ([0, 2**64], object), ([2**53, None], np.float64), ([-(2**53), None], np.float64), ([2**53 + 1, None], object),
])
def test_whole_numbers_take_the_narrowest_exact_type(values, kind):
    array = as_array(["v", ERROR], [[v, ""] for v in values])
    assert array.dtype["v"] == np.dtype(kind)
    assert [None if v is None or (isinstance(v, float) and np.isnan(v)) else int(v) for v in array["v"].tolist()] == values


def test_a_variable_with_dots_in_its_name_is_found_by_its_instance(toy_fmus, tmp_path):
    from fmi_helpers import edited_fmu

    dotted = edited_fmu(toy_fmus["Integrator"], tmp_path / "Integrator.fmu", lambda xml: xml.replace(b'name="y"', b'name="body.y"'))

    class Last(PerOutput):
        record = ("i.body.y",)

        def columns(self, recorded):
            return ["last body.y"]

        def compute(self, time, signals):
            return [float(signals["i.body.y"][-1])]

    system = System(components={"i": str(dotted)}, connections=[], stop_time=STOP, step=STEP)
    [row] = Study(system, [{"i.x0": 1.0}], metrics=(Last(max),)).run(workers=1)
    assert row["results"] == [integrated(1.0)[-1]] and row["error"] == ""


def test_the_largest_absolute_value_of_booleans_and_of_whole_numbers_past_int64():
    assert max_abs.compute(None, {"b": np.array([False, True]), "u": np.array([2**64 - 1, 3], dtype=object)}) == [1.0, float(2**64 - 1)]


def test_the_table_writes_its_first_row_at_once_and_its_json_indented_by_one(tmp_path, monkeypatch):
    monkeypatch.setattr(tables.time, "monotonic", lambda: 0.5)  # a clock that started half a second ago
    table = tables.Table(tmp_path / "t.csv", ["a.x", ERROR], ["a.x"], [{"a.x": 1}])
    table.add({"index": 0, "values": {"a.x": 1}, "results": [], "error": ""})
    assert (tmp_path / "t.csv").read_text() == "a.x,error\n1,\n"
    table.write_json(tmp_path / "t.json", True)
    assert (tmp_path / "t.json").read_text() == ('{\n "columns": [\n  "a.x",\n  "error"\n ],\n "rows": [\n  {\n   "a.x": "1",\n   "error": ""\n'
                                                 '  }\n ],\n "points": 1,\n "complete": true\n}\n')


def test_resume_names_a_file_of_four_other_columns_whole_and_an_unreadable_one_by_its_reason(tmp_path):
    path = tmp_path / "four.csv"
    path.write_text("a,b,c,d\n")
    with pytest.raises(UsageError) as info:
        tables.resume(path, ["x", ERROR], ["x"], [{"x": 1}])
    assert str(info.value) == f"--resume: {str(path)!r} has the columns a, b, c, d, not this sweep's (x, error): give the file of the same sweep"
    with pytest.raises(UsageError) as info:
        tables.resume(tmp_path, ["x", ERROR], ["x"], [{"x": 1}])
    assert str(info.value) == f"--resume: cannot read {str(tmp_path)!r}: Is a directory"


@pytest.mark.parametrize("text, message", [
    ("a.x=nan:2", "--vary 'a.x=nan:2': 'nan' must be finite"),
    ("a.x=1:2:inf", "--vary 'a.x=1:2:inf': 'inf' must be finite"),
])
def test_a_bad_end_or_count_of_a_range_is_named_with_the_vary(text, message):
    from cosim.studies.points import parse_vary

    with pytest.raises(UsageError) as info:
        parse_vary(text)
    assert str(info.value) == message


def test_a_value_may_hold_an_equals_sign_and_a_grid_needs_a_count():
    from cosim.studies.points import latin_hypercube, parse_vary

    assert parse_vary("a.s=x=y,z") == Vary("a.s", values=("x=y", "z"))
    with pytest.raises(UsageError) as info:
        parse_vary("a.x=0:1").grid_values()
    assert str(info.value) == "--vary a.x=0.0:1.0 is a range for --samples; a grid takes START:STOP:N (N values, both ends included)"
    assert len(latin_hypercube([parse_vary("a.x=0:1")], 1, 0)) == 1
    with pytest.raises(UsageError) as info:
        latin_hypercube([parse_vary("a.x=0:1")], 0, 0)
    assert str(info.value) == "--samples 0 must be at least 1"
