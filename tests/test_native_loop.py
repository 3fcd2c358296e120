"""The master's C loop (cosim/master/native) against its Python loop: the same FMI calls in the
same order with the same arguments, the same rows to the bit, and a clear word when it cannot
serve.  (Every test of test_execution.py, test_master*.py and test_reference_fmus.py also runs with each loop.)"""
import ctypes
from pathlib import Path

import pytest
from fmi_helpers import REFERENCE_FMUS

from cosim.master import native
from cosim.master.errors import UsageError
from cosim.master.execution import Master
from cosim.master.loops import BLOCK
from cosim.master.system import Connection, System
from cosim.paper.system import paper_system


def recorded_calls(master, log):
    """Every raw FMI call of the loop, logged as (instance, function, first value or time)."""
    for comp in master.components.values():
        own = comp.raw_function

        def spy(function, comp=comp, own=own):
            real = own(function)

            def call(c, *args):
                status = real(c, *args)
                if function == "fmi2DoStep":
                    log.append((comp.instance, function, args[0].value))
                else:
                    vrs, n, values = args
                    log.append((comp.instance, function, tuple(vrs[i] for i in range(n.value)), tuple(values[i] for i in range(n.value))))
                return status

            return call

        comp.raw_function = spy


@pytest.mark.parametrize("controller", ["apidsm", "anftsm"])
def test_the_c_loop_makes_the_python_loops_calls_and_gives_its_rows_to_the_bit(fmu_dir, controller):
    system = paper_system(controller, fmu_dir)
    system.stop_time = 2.5 * BLOCK * 0.001  # three blocks, the last one partial
    runs = {}
    for loop in (True, False):
        log = []
        with Master(system, native=loop) as master:
            recorded_calls(master, log)
            result = master.run()
        runs[loop] = (result.rows, log, result.count)
    assert runs[True] == runs[False]
    rows, log, count = runs[True]
    assert count == len(rows) == round(2.5 * BLOCK) + 1 and len(log) == 6 * (count - 1) + 4  # six calls a step, four at the end


def test_native_true_without_a_compiler_is_refused_with_the_reason(toy_fmus, monkeypatch):
    monkeypatch.setattr(native, "library", lambda: (None, "no C compiler 'cc' found (set CC)"))
    system = System(components={"g": str(toy_fmus["Gain"])}, connections=[], stop_time=0.2, step=0.1)
    with Master(system, native=True) as master, pytest.raises(UsageError, match=r"^native=True, but no C compiler 'cc' found \(set CC\)$"):
        master.run()
    with Master(system) as master:  # the default runs the Python loop instead
        assert master.run().count == 3


@pytest.mark.skipif(not (REFERENCE_FMUS / "Feedthrough.fmu").is_file(), reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
def test_a_system_with_other_types_than_real_runs_the_python_loop_and_native_true_says_why():
    system = System(components={"a": str(REFERENCE_FMUS / "Feedthrough.fmu"), "b": str(REFERENCE_FMUS / "Feedthrough.fmu")},
                    connections=[Connection("a.Boolean_output", "b.Boolean_input")], stop_time=0.2, step=0.1)
    with Master(system) as master:
        assert master.run().count == 3
    with Master(system, native=True) as master, pytest.raises(UsageError, match="only systems whose connections and recorded variables are all Real"):
        master.run()


def test_rows_handed_over_while_a_step_runs_are_handed_over_once(toy_fmus):
    """A watchdog may deliver() the rows so far while an fmi2DoStep runs (here: from inside the
    step); the run still hands every row to the observers exactly once, in order."""
    from cosim.master.execution import Observer

    class Seen(Observer):
        def __init__(self):
            self.times = []

        def rows(self, block):
            self.times.extend(row[0] for row in block)

    system = System(components={"src": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
                    connections=[Connection("src.y", "g.u")], stop_time=(BLOCK + 300) * 0.001, step=0.001)
    for loop in (True, False):
        seen = Seen()
        with Master(system, native=loop) as master:
            comp = master.components["g"]
            own = comp.raw_function
            real = own("fmi2DoStep")
            calls = []

            def step(c, t, h, flag):
                calls.append(t.value)
                if len(calls) in (10, BLOCK + 50, BLOCK + 51):
                    master.deliver()
                return real(c, t, h, flag)

            comp.raw_function = lambda name: step if name == "fmi2DoStep" else own(name)
            result = master.run([seen], keep_rows=False)
        n = BLOCK + 300
        assert seen.times == [k * 0.001 for k in range(n + 1)] and result.count == n + 1, loop


def test_the_packaged_library_is_loaded_with_no_compiler_at_all(tmp_path, monkeypatch):
    """The C loop is the package's prebuilt library for this machine: no CC, no cache."""
    monkeypatch.setenv("CC", "no-such-compiler-here")
    monkeypatch.setenv("PATH", str(tmp_path))  # no cc on PATH either
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    run, why = native.library()
    assert run is not None and why == "", why
    assert isinstance(run, ctypes._CFuncPtr)
    assert Path(run._library_path) == native.LIBRARY_FOLDER / native._machine() / "loop.so"
    assert not (tmp_path / "cache").exists()


def test_a_machine_the_package_has_no_loop_for_runs_the_python_loop_and_says_why(toy_fmus, tmp_path, monkeypatch):
    monkeypatch.setattr(native, "LIBRARY_FOLDER", tmp_path)
    run, why = native.library()
    assert run is None and why.startswith("the package has no C loop for this machine (linux ")
    system = System(components={"src": str(toy_fmus["Integrator"])}, connections=[], stop_time=0.01, step=0.001)
    with Master(system) as master:
        assert master.run().count == 11
    with Master(system, native=True) as master, pytest.raises(UsageError, match="native=True, but the package has no C loop"):
        master.run()


def test_the_reloaded_library_runs_a_whole_system_as_the_python_loop_does(toy_fmus):
    system = System(components={"src": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
                    connections=[Connection("src.y", "g.u")], parameters={"g.k": 3.0}, stop_time=(2 * BLOCK + 7) * 0.01, step=0.01)
    with Master(system, native=True) as master:
        c_rows = master.run().rows
    with Master(system, native=False) as master:
        assert master.run().rows == c_rows and len(c_rows) == 2 * BLOCK + 8


def test_the_windows_library_is_the_one_a_windows_machine_loads(monkeypatch):
    """On Windows the loop is lib/x86_64-windows/loop.dll (here, on Linux, it then does not load,
    and the reason names that file)."""
    monkeypatch.setattr(native, "_machine", lambda: "x86_64-windows")
    assert (native.LIBRARY_FOLDER / "x86_64-windows" / "loop.dll").is_file()
    run, why = native._load()
    assert run is None and why.startswith("the C loop does not load: ") and "loop.dll" in why, why


def _c_functions(*sources: Path) -> dict[str, tuple[str, list[str]]]:
    """{name: (return type, [parameter types])} of the cosim_* functions the sources define."""
    import re

    found = {}
    for source in sources:
        for kind, name, parameters in re.findall(r"^(long|int|void) (cosim_\w+)\(([^)]*)\)\s*\{", source.read_text(), re.M):
            found[name] = (kind, [" ".join(p.replace("*", " * ").split()[:-1]) for p in parameters.split(",")])
    return found


def _ctypes_of(c_type: str):
    """The ctypes type a C parameter is declared with: a pointer to a mirrored struct as a pointer
    to its mirror, a double written through (an out-parameter) as a pointer to c_double, any other
    pointer or function as an address."""
    words = c_type.replace("const", "").split()
    if words[-1] == "*":
        if words[0] in ("Loop", "Control"):
            return ctypes.POINTER(getattr(native, words[0]))
        return ctypes.POINTER(ctypes.c_double) if words[0] == "double" and "const" not in c_type else ctypes.c_void_p
    if words[0].endswith("_fn"):
        return ctypes.c_void_p
    return {"int": ctypes.c_int, "long": ctypes.c_long, "long long": ctypes.c_longlong, "double": ctypes.c_double}[" ".join(words)]


def test_each_function_of_the_c_loop_is_declared_as_the_c_sources_define_it():
    """The return and parameter types ctypes is given for every exported function, as loaded
    anew, against loop.c's and csv_rows.c's definitions (a wrong one is a wrong value, or a crash)."""
    defined = _c_functions(native.SOURCE, native.SOURCE.with_name("csv_rows.c"))
    assert set(defined) == {"cosim_run_block", "cosim_rows_done", "cosim_running", "cosim_stop", "cosim_csv_rows"}
    run, why = native._load()
    assert run is not None, why
    loaded = {"cosim_run_block": run, "cosim_rows_done": native._threads["rows_done"], "cosim_running": native._threads["running"],
              "cosim_stop": native._threads["stop"], "cosim_csv_rows": native.declared_csv_rows(run._library_path)}
    for name, (kind, parameters) in defined.items():
        function = loaded[name]
        assert function.restype == {"long": ctypes.c_long, "int": ctypes.c_int, "void": None}[kind], name
        assert list(function.argtypes) == [_ctypes_of(p) for p in parameters], name


def test_the_step_under_way_and_a_stop_go_through_the_functions_loaded_anew():
    control = native.Control()
    assert native.library()[0] is not None
    control.running, control.running_t, control.running_since = 2, 0.25, 7.5
    assert native.running(control) == (2, 0.25, 7.5)
    control.rows_done = 5
    assert native.rows_done(control) == 5
    native.request_stop(control)
    assert control.stop == 1


C_TYPES = {"int": ctypes.c_int, "long": ctypes.c_long, "double": ctypes.c_double, "size_t": ctypes.c_size_t, "unsigned": ctypes.c_uint}
TYPE_WORDS = {"unsigned", "int", "long", "double", "size_t", "void", "bool", "transfer_fn", "step_fn", "Op", "Stepper", "Control",
              "Loop"}


def _c_structs(source: str) -> dict[str, list[tuple[str, object]]]:
    """{struct name: [(field, ctypes type)]} of loop.c's typedef structs; a pointer of any kind
    is c_void_p (the mirror passes addresses), _Atomic, volatile and const are dropped."""
    import re

    structs = {}
    for body, name in re.findall(r"typedef struct \{(.*?)\} (\w+);", source, re.S):
        fields = []
        for declaration in re.sub(r"/\*.*?\*/", "", body, flags=re.S).split(";"):
            words = declaration.replace("_Atomic", "").replace("volatile", "").replace("const", "").replace("*", " * ").split()
            if not words:
                continue
            kind = []
            while words and words[0] in TYPE_WORDS:
                kind.append(words.pop(0))
            for item in " ".join(words).split(","):
                pointer = "*" in item or kind[-1].endswith("_fn")
                fields.append((item.replace("*", "").strip(), ctypes.c_void_p if pointer else C_TYPES[" ".join(kind)]))
        structs[name] = fields
    return structs


def test_loop_c_and_its_ctypes_mirror_agree_field_by_field_and_on_the_enum():
    import re

    from cosim.master import native

    source = native.SOURCE.read_text()
    structs = _c_structs(source)
    assert set(structs) == {"Op", "Stepper", "Control", "Loop"}
    for name, fields in structs.items():
        mirror = getattr(native, name)
        assert [(f, t) for f, t in mirror._fields_] == fields, name
    (enum,) = re.findall(r"enum \{([^}]*)\};", source)
    values = dict((k.strip(), int(v)) for k, v in (item.split("=") for item in enum.split(",")))
    assert values == {k: getattr(native, k) for k in values} and len(values) == 6
    (early,) = re.findall(r"#define RETURNED_EARLY \((-?\d+)\)", source)
    assert int(early) == native.RETURNED_EARLY
    (asked,) = re.findall(r"#define TERMINATE_ASKED \((-?\d+)\)", source)
    assert int(asked) == native.TERMINATE_ASKED
    assert re.search(r"long cosim_run_block\(const Loop \*loop\)", source)


def test_the_c_loop_runs_a_whole_block_of_rows_a_call(toy_fmus, monkeypatch):
    """2.5 blocks of rows in three calls of the C loop: two full blocks, then the rest to the end
    (a loop that came back for every row would give the same rows, a call each)."""
    from cosim.master import loops

    entry, why = native.library()
    if entry is None:
        pytest.skip(f"no C loop here: {why}")
    calls = []
    monkeypatch.setattr(loops, "native_entry", lambda run: lambda loop: calls.append(1) or entry(loop))
    n = 2 * BLOCK + BLOCK // 2
    system = System(components={"src": str(toy_fmus["Integrator"]), "g": str(toy_fmus["Gain"])},
                    connections=[Connection("src.y", "g.u")], stop_time=n * 0.001, step=0.001)
    with Master(system, native=True) as master:
        result = master.run(keep_rows=False)
    assert result.count == n + 1 and len(calls) == 3
