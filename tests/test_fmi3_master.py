"""The master's generic FMI 3.0 paths, on FMI 3.0 FMUs that are not ours (tests/fmi3_fmus.py):
Types3, in C, with every type a fixed-step master transfers (an array and Binary among them),
and Mirror3, a PythonFMU3 slave on PythonFMU3's own binary.  Alone and connected, values set
and read back in each type, the rules of each type, FMPy's own results as the reference, both
loops, and the faults an FMI 3.0 FMU reports."""
import csv
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.master import Master, simulate
from cosim.master.errors import ConfigurationError, FMUError, UsageError
from cosim.master.system import Connection, System

VALUES = {"Float32": 0.1, "Float64": -2.5, "Int8": -128, "UInt8": 255, "Int16": -32768, "UInt16": 65535, "Int32": -(2**31),
          "UInt32": 2**32 - 1, "Int64": -(2**63), "UInt64": 2**64 - 1, "Boolean": True, "String": "héllo, \"world\"",
          "Binary": b"\x00\x01\xfe\xff"}
DTYPES = {"Float32": np.float32, "Float64": np.float64, "Int8": np.int8, "UInt8": np.uint8, "Int16": np.int16, "UInt16": np.uint16,
          "Int32": np.int32, "UInt32": np.uint32, "Int64": np.int64, "UInt64": np.uint64, "Boolean": np.bool_, "String": object,
          "Binary": object}
VECTOR = [1.0, -2.0, 3.5]


def as_stored(kind, value):
    """What the FMU holds after it was given ``value``: a Float32 rounds to single precision."""
    return float(np.float32(value)) if kind == "Float32" else value


def chain(foreign3, **changes):
    """a -> b: every <Type>_out of a into <Type>_in of b, and a's vector into b's; a's inputs set
    (and ``changes`` on top)."""
    parameters = {f"a.{kind}_in": value for kind, value in VALUES.items()} | {"a.vector_in": VECTOR} | changes
    connections = [Connection(f"a.{kind}_out", f"b.{kind}_in") for kind in VALUES] + [Connection("a.vector_out", "b.vector_in")]
    return System(components={"a": str(foreign3["Types3"]), "b": str(foreign3["Types3"])}, connections=connections,
                  parameters=parameters, stop_time=0.3, step=0.1)


@pytest.mark.parametrize("algorithm", ["ordered-jacobi", "jacobi"])
def test_every_fmi3_type_and_an_array_travel_through_a_connection(foreign3, algorithm):  # the Python loop: the C loop is Float64's
    """a's output is its input one step late, b's a step later again: b's outputs are the values
    set from t = 0.2 on, zero before (the start values); the vector doubles at each FMU."""
    with Master(chain(foreign3), algorithm=algorithm) as master:
        result = master.run()
    assert [round(t, 12) for t in result.column("time")] == [0.0, 0.1, 0.2, 0.3]
    for kind, value in VALUES.items():
        start = {"Boolean": False, "String": "", "Binary": b""}.get(kind, 0)
        assert result.column(f"b.{kind}_out") == [start, start, as_stored(kind, value), as_stored(kind, value)], kind
    for i, v in enumerate(VECTOR, start=1):
        assert result.column(f"b.vector_out[{i}]") == [0.0, 0.0, 4 * v, 4 * v]
        assert result.column(f"a.vector_out[{i}]") == [0.0, 2 * v, 2 * v, 2 * v]


def test_the_api_gives_each_fmi3_type_its_numpy_type(foreign3):
    result = simulate(chain(foreign3))
    for kind, dtype in DTYPES.items():
        assert result.dtype[f"b.{kind}_out"] == dtype, kind
    assert result.dtype["b.vector_out[3]"] == np.float64
    assert result["b.UInt64_out"][-1] == 2**64 - 1 and result["b.Binary_out"][-1] == VALUES["Binary"]


def test_the_csv_holds_each_fmi3_type_as_text_that_reads_back(foreign3, tmp_path, cosim):
    from fmi_helpers import ssd_folder

    ssd = ssd_folder(System(components={"a": str(foreign3["Types3"])}, connections=[], stop_time=0.2, step=0.1), tmp_path / "sys")
    sets = [f"a.{kind}_in={value}" for kind, value in VALUES.items() if kind not in ("Binary", "String", "Boolean")]
    options = [word for item in sets for word in ("--set", item)]
    done = cosim("run", str(ssd), "--output", "out.csv", *options, "--set", "a.Boolean_in=true", "--set", 'a.String_in="a, b"', cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "out.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, last = rows[0], dict(zip(rows[0], rows[-1]))
    assert header[:3] == ["time", "a.Float32_out", "a.Float64_out"] and header[-3:] == ["a.vector_out[1]", "a.vector_out[2]", "a.vector_out[3]"]
    assert float(last["a.Float32_out"]) == as_stored("Float32", 0.1)
    for kind in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64"):
        assert int(last[f"a.{kind}_out"]) == VALUES[kind], kind
    assert last["a.Boolean_out"] == "1" and last["a.String_out"] == "a, b" and last["a.Binary_out"] == ""


@pytest.mark.parametrize("sets, column, expected", [
    (["a.Binary_in=0aff00"], "a.Binary_out", "0aff00"),  # hex, as the CSV writes it
    (["a.vector_in=1 2 3"], "a.vector_out[3]", "6.0"),  # space-separated, as FMPy's start values
    (["a.vector_in=[1, 2, 4]"], "a.vector_out[3]", "8.0"),
    (["a.vector_in=1,2,5"], "a.vector_out[3]", "10.0"),
    (["a.vector_in[2]=7", "a.vector_in[3]=1.5"], "a.vector_out[2]", "14.0"),  # one element each, the others their start
])
def test_values_typed_at_the_command_line_are_read_by_the_variables_type(foreign3, tmp_path, cosim, sets, column, expected):
    from fmi_helpers import ssd_folder

    ssd = ssd_folder(System(components={"a": str(foreign3["Types3"])}, connections=[], stop_time=0.2, step=0.1), tmp_path / "sys")
    done = cosim("run", str(ssd), "--output", "out.csv", *(w for item in sets for w in ("--set", item)), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "out.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert dict(zip(rows[0], rows[-1]))[column] == expected
    if sets[0].startswith("a.vector_in[2]"):
        assert dict(zip(rows[0], rows[-1]))["a.vector_out[1]"] == "0.0" and dict(zip(rows[0], rows[-1]))["a.vector_out[3]"] == "3.0"


@pytest.mark.parametrize("item, words", [
    ("a.Binary_in=0xyz", "cannot set 'a.Binary_in' to '0xyz': Binary 'a.Binary_in' takes bytes (or their hex, as the CSV writes them)"),
    ("a.vector_in=1 2", "is an array of shape [3]: it takes a sequence of 3 values"),
    ("a.vector_in[4]=1", "cannot set a.vector_in[4]: vector_in has shape [3], its elements are vector_in[1] to vector_in[3]"),
])
def test_a_typed_value_that_does_not_read_is_refused_by_its_rule(foreign3, tmp_path, cosim, item, words):
    from fmi_helpers import ssd_folder

    ssd = ssd_folder(System(components={"a": str(foreign3["Types3"])}, connections=[], stop_time=0.2, step=0.1), tmp_path / "sys")
    done = cosim("run", str(ssd), "--set", item, cwd=tmp_path)
    assert done.returncode == 1 and words in done.stderr, done.stderr


def test_a_lone_fmi3_fmu_runs_as_fmpy_simulates_it(foreign3):
    """FMPy's simulate_fmu of the same FMU, the same start values, is the reference."""
    start = {"Float64_in": 1.25, "Int16_in": -7, "UInt32_in": 7, "Boolean_in": True, "vector_in": VECTOR}
    theirs = simulate_fmu(str(foreign3["Types3"]), start_values=start, step_size=0.1, output_interval=0.1,
                          output=["Float64_out", "Int16_out", "UInt32_out", "Boolean_out", "vector_out"])
    ours = simulate(str(foreign3["Types3"]), parameters={f"Types3.{k}": v for k, v in start.items()})
    assert len(ours) == len(theirs) == 11
    assert np.array_equal(ours["time"], theirs["time"])
    for name in ("Float64_out", "Int16_out", "UInt32_out", "Boolean_out"):
        assert np.array_equal(ours[f"Types3.{name}"], theirs[name]), name
    for i in range(3):
        assert np.array_equal(ours[f"Types3.vector_out[{i + 1}]"], theirs["vector_out"][:, i])


def test_a_pythonfmu3_fmu_connects_to_the_c_one_and_runs_on_pythonfmu3s_binary(foreign3):
    names = ("x", "n", "big", "count", "flag", "text")
    kinds = ("Float64", "Int32", "Int64", "UInt64", "Boolean", "String")
    system = System(components={"a": str(foreign3["Types3"]), "m": str(foreign3["Mirror3"])},
                    connections=[Connection(f"a.{kind}_out", f"m.{name}_in") for kind, name in zip(kinds, names)],
                    parameters={f"a.{kind}_in": VALUES[kind] for kind in kinds}, stop_time=0.3, step=0.1)
    result = simulate(system)
    for kind, name in zip(kinds, names):
        assert result[f"m.{name}_out"][-1] == VALUES[kind], name
        assert result[f"m.{name}_out"][1] == {"Boolean": False, "String": ""}.get(kind, 0), name


@pytest.mark.parametrize("name, value, words", [
    ("a.Int8_in", 128, "takes a whole number in [-128, 127]"),
    ("a.UInt8_in", -1, "takes a whole number in [0, 255]"),
    ("a.UInt64_in", 2**64, "takes a whole number in [0, 18446744073709551615]"),
    ("a.Float32_in", 1e39, "takes a finite number in"),
    ("a.Float64_in", math.inf, "takes a finite number"),
    ("a.Boolean_in", 1, "takes true or false"),
    ("a.Binary_in", "text", "takes bytes"),
    ("a.vector_in", [1.0, 2.0], "is an array of shape [3]: it takes a sequence of 3 values"),
    ("a.vector_in", 1.0, "is an array of shape [3]: it takes a sequence of 3 values"),
    ("a.vector_in", [1.0, "x", 3.0], "is an array whose elements each takes a finite number ('x' does not)"),
])
def test_a_value_that_does_not_fit_its_fmi3_type_is_refused_by_name(foreign3, name, value, words):
    with pytest.raises(UsageError) as info:
        Master(chain(foreign3, **{name: value}))
    assert f"cannot set {name!r}" in str(info.value) and words in str(info.value)


def test_a_numpy_array_fills_an_array_variable(foreign3):
    result = simulate(chain(foreign3, **{"a.vector_in": np.array(VECTOR)}))
    assert [result[f"a.vector_out[{i}]"][-1] for i in (1, 2, 3)] == [2 * v for v in VECTOR]


@pytest.mark.parametrize("src, dst, words", [
    ("a.Float32_out", "b.Float64_in", "type Float32 does not match Float64"),
    ("a.Int64_out", "b.UInt64_in", "type Int64 does not match UInt64"),
    ("a.vector_out", "b.Float64_in", "shape [3] does not match scalar"),
])
def test_a_connection_needs_the_same_type_and_shape_at_both_ends(foreign3, src, dst, words):
    system = System(components={"a": str(foreign3["Types3"]), "b": str(foreign3["Types3"])}, connections=[Connection(src, dst)],
                    stop_time=0.3, step=0.1)
    with pytest.raises(ConfigurationError, match=words.replace("[", r"\[").replace("]", r"\]")):
        Master(system)


def test_an_fmi3_float64_is_an_fmi2_real_across_a_connection(foreign3, toy_fmus):
    """A 2.0 Integrator (x' = u, y = x, x0 = 1) and the 3.0 Types3 (its Float64 a step late) in a loop."""
    system = System(components={"a": str(foreign3["Types3"]), "i": str(toy_fmus["Integrator"])},
                    connections=[Connection("a.Float64_out", "i.u"), Connection("i.y", "a.Float64_in")],
                    parameters={"i.x0": 1.0}, stop_time=0.3, step=0.1)
    with Master(system) as master:
        result = master.run()
    assert [round(v, 12) for v in result.column("a.Float64_out")] == [0.0, 1.0, 1.0, 1.1]
    assert [round(v, 12) for v in result.column("i.y")] == [1.0, 1.0, 1.1, 1.2]


CHAIN_RECORD = ["a.Float64_out", "a.vector_out", "b.Float64_out", "b.vector_out"]  # Float64 alone: the C loop serves it


def float64_chain(foreign3):
    parameters = {"a.Float64_in": 1.5, "a.vector_in": VECTOR}
    return System(components={"a": str(foreign3["Types3"]), "b": str(foreign3["Types3"])},
                  connections=[Connection("a.Float64_out", "b.Float64_in"), Connection("a.vector_out", "b.vector_in")],
                  parameters=parameters, stop_time=0.5, step=0.1)


def test_the_c_loop_runs_fmi3_float64_arrays_as_the_python_loop_does(foreign3):
    rows = {}
    for native in (True, False):
        with Master(float64_chain(foreign3), native=native, record=["b.Float64_out", "b.vector_out", "a.vector_out"]) as master:
            result = master.run()
        rows[native] = result.rows
        assert result.columns == ["time", "b.Float64_out", "b.vector_out[1]", "b.vector_out[2]", "b.vector_out[3]",
                                  "a.vector_out[1]", "a.vector_out[2]", "a.vector_out[3]"]
    assert rows[True] == rows[False] and rows[True][-1][1:] == (1.5, *[4 * v for v in VECTOR], *[2 * v for v in VECTOR])


@pytest.mark.usefixtures("each_loop")
def test_an_fmi3_error_in_a_step_is_named_with_the_fmus_message(foreign3):
    system = float64_chain(foreign3)
    system.parameters["b.error_at"] = 0.2
    with Master(system, record=CHAIN_RECORD) as master:
        with pytest.raises(FMUError) as info:
            master.run()
    exc = info.value
    assert (exc.instance, exc.function, exc.status) == ("b", "fmi3DoStep", "fmi3Error") and "an error on purpose" in str(exc)
    assert len(master.result.rows) == 3


@pytest.mark.usefixtures("each_loop")
def test_an_fmi3_discard_asking_to_terminate_ends_the_run_at_its_last_successful_time(foreign3):
    system = float64_chain(foreign3)
    system.parameters["a.discard_at"] = 0.25
    with Master(system, record=CHAIN_RECORD) as master:
        result = master.run()
    assert result.terminated and "'a' asked to terminate at t = 0.3 s (its last successful time)" in result.stopped
    assert [round(r[0], 12) for r in result.rows] == [0.0, 0.1, 0.2, 0.3]


@pytest.mark.usefixtures("each_loop")
@pytest.mark.parametrize("step, stop, rows", [
    (0.1, 1.0, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]),  # it stops at a communication point: FMPy's rows
    (0.2, 1.0, [0.0, 0.2, 0.4, 0.5]),  # within a step: one more row, at its last successful time
    (1.0, 2.0, [0.0, 0.5]),  # not a row at 1, which it never reached
])
def test_an_fmi3_fmu_asking_to_terminate_with_fmi3ok_ends_the_run_where_it_stopped(foreign3, step, stop, rows):
    """The Reference FMUs' Stair asks it at t = 9 with fmi3OK; the run stepped on (and failed, or
    wrote a row the FMU never reached) before."""
    system = float64_chain(foreign3)
    system.parameters["a.terminate_at"] = 0.5
    system.stop_time, system.step = stop, step
    with Master(system, record=CHAIN_RECORD) as master:
        result = master.run()
    assert result.terminated and "'a' asked to terminate at t = 0.5 s (its last successful time)" in result.stopped
    assert [round(r[0], 12) for r in result.rows] == rows


@pytest.mark.usefixtures("each_loop")
def test_an_fmi3_fmu_that_returns_early_unasked_is_named_as_breaking_the_standard(foreign3):
    system = float64_chain(foreign3)
    system.parameters["b.early_at"] = 0.2
    with Master(system, record=CHAIN_RECORD) as master:
        with pytest.raises(FMUError) as info:
            master.run()
    exc = info.value
    assert (exc.instance, exc.function, exc.status) == ("b", "fmi3DoStep", "fmi3OK")
    assert "returned early (at t = 0.25 s), which this master does not allow" in str(exc)


def test_a_sweep_of_an_fmi3_fmu_reports_each_array_element(foreign3):
    from cosim.studies.study import Study

    system = System(components={"a": str(foreign3["Types3"])}, connections=[], stop_time=0.3, step=0.1)
    study = Study(system, [{"a.Float64_in": 1.0, "a.vector_in": [1.0, 2.0, 3.0]}, {"a.Float64_in": 2.0, "a.vector_in": [0.5, 0.0, -1.0]}],
                  record=["a.vector_out", "a.Int8_out"])
    assert study.columns == ["a.Float64_in", "a.vector_in", *(f"final(a.vector_out[{i}])" for i in (1, 2, 3)), "final(a.Int8_out)",
                             *(f"max_abs(a.vector_out[{i}])" for i in (1, 2, 3)), "max_abs(a.Int8_out)", "error"]
    rows = study.run(workers=1)
    assert [r["error"] for r in rows] == ["", ""]
    assert rows[0]["results"] == [2.0, 4.0, 6.0, 0, 2.0, 4.0, 6.0, 0.0] and rows[1]["results"][:3] == [1.0, 0.0, -2.0]


def test_a_sweep_varies_a_string_as_set_takes_one(foreign3, tmp_path, cosim):
    from fmi_helpers import ssd_folder

    ssd = ssd_folder(System(components={"a": str(foreign3["Types3"])}, connections=[], stop_time=0.2, step=0.1), tmp_path / "sys")
    done = cosim("sweep", str(ssd), "--vary", 'a.String_in=low,"2"', "--record", "a.Float64_out", "--workers", "1", "--quiet",
                 "--output", "out.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "out.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert [r[0] for r in rows] == ["a.String_in", "low", "2"] and all(r[-1] == "" for r in rows[1:])


def test_a_string_column_is_written_quoted_so_a_number_like_string_is_no_number(foreign3, tmp_path, cosim):
    from fmi_helpers import ssd_folder

    ssd = ssd_folder(System(components={"a": str(foreign3["Types3"])}, connections=[], stop_time=0.2, step=0.1), tmp_path / "sys")
    done = cosim("run", str(ssd), "--output", "out.csv", "--set", 'a.String_in="3"', "--record", "a.String_out", "--record",
                 "a.Int8_out", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = (tmp_path / "out.csv").read_text().splitlines()
    assert lines[0] == "time,a.String_out,a.Int8_out" and lines[-1] == '0.2,"3",0' and lines[1] == '0,"",0'


@pytest.mark.parametrize("who, function", [("a", "fmi3GetBinary"), ("b", "fmi3SetBinary")])  # Binary: the Python loop
def test_a_binary_transfer_that_fails_is_an_error_naming_its_instance_call_and_time(foreign3, who, function):
    """a's Binary output read, or b's Binary input set, returning fmi3Error from t = 0.2 on: the
    run ends there with an error naming the instance, the call, its status and the time."""
    parameters = {f"{who}.binary_error_at": 0.2}
    with Master(chain(foreign3, **parameters)) as master, pytest.raises(FMUError) as info:
        master.run()
    exc = info.value
    assert (exc.instance, exc.function, exc.status) == (who, function, "fmi3Error")
    assert exc.time == pytest.approx(0.2, abs=1e-12) and f"{function} returned fmi3Error at t = 0.2 s" in str(exc)
    assert [round(r[0], 12) for r in master.result.rows] == [0.0, 0.1]


@pytest.mark.parametrize("sets, column, expected", [
    ({"a.Binary_in": "0aff00"}, "a.Binary_out", b"\x0a\xff\x00"),
    ({"a.vector_in": "1 2 3"}, "a.vector_out[3]", 6.0),
    ({"a.vector_in": "[1, 2, 4]"}, "a.vector_out[3]", 8.0),
    ({"a.vector_in": "1,2,5"}, "a.vector_out[3]", 10.0),
    ({"a.vector_in[2]": 7, "a.vector_in[3]": 1.5}, "a.vector_out", [0.0, 14.0, 3.0]),  # one element each, the others their start
    ({"a.vector_in": [1.0, 2.0, 3.0], "a.vector_in[2]": 7.0}, "a.vector_out", [2.0, 14.0, 6.0]),  # an element over the whole
    ({"a.vector_in": "1 2 3", "a.vector_in[1]": -1.0}, "a.vector_out", [-2.0, 4.0, 6.0]),
])
def test_values_given_as_text_or_by_element_are_read_by_the_variables_type_in_process(foreign3, sets, column, expected):
    """The command line's --set, in process (the API takes the same text): a Binary's hex, an
    array's elements in text, one element of an array over its start values or over the whole
    array given beside it."""
    system = System(components={"a": str(foreign3["Types3"])}, connections=[], parameters=sets, stop_time=0.2, step=0.1)
    with Master(system) as master:
        result = master.run()
    if column == "a.vector_out":
        assert [result.column(f"a.vector_out[{i}]")[-1] for i in (1, 2, 3)] == expected
    else:
        assert result.column(column)[-1] == expected


@pytest.mark.parametrize("sets, words", [
    ({"a.Binary_in": "0xyz"}, "cannot set 'a.Binary_in' to '0xyz': Binary 'a.Binary_in' takes bytes (or their hex, as the CSV writes them)"),
    ({"a.vector_in": "1 2"}, "is an array of shape [3]: it takes a sequence of 3 values"),
    ({"a.vector_in[4]": 1.0}, "cannot set a.vector_in[4]: vector_in has shape [3], its elements are vector_in[1] to vector_in[3]"),
    ({"a.vector_in[0]": 1.0}, "cannot set a.vector_in[0]: vector_in has shape [3], its elements are vector_in[1] to vector_in[3]"),
    ({"a.vector_in[2]": "7"}, "is an array whose elements each takes a finite number ('7' does not)"),  # the API takes numbers as numbers
])
def test_a_value_given_as_text_or_by_element_that_does_not_read_is_refused_in_process(foreign3, sets, words):
    system = System(components={"a": str(foreign3["Types3"])}, connections=[], parameters=sets, stop_time=0.2, step=0.1)
    with pytest.raises(UsageError) as info, Master(system) as master:
        master.run()
    assert words in str(info.value)
