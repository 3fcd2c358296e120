"""A machine out of memory, and system calls that fail where a healthy machine never has them fail:
what our FMUs do then, in the hosts users have.  tests/native/faults.c, preloaded into the host,
makes the K-th allocation or dladdr of an FMU's own libraries fail (for every K until the run
needs no more), or realpath or one dlopen fail.  Each must end in an FMI error whose message says
why, or in the run going on with its numbers unchanged: never in a crash of the host, never in
another status, never in a misleading reason."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import machines
import pytest
from native_hosts import compile_host, native_run

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="preloading is Linux's (LD_PRELOAD)")]

MOST = 200  # allocations of one run's worth: far more than our libraries make (a dozen)
GAIN = ({"k": 2.0}, {"u": 1.5}, ["y"])


@pytest.fixture(scope="module")
def faults(tmp_path_factory) -> Path:
    if not shutil.which("cc"):
        pytest.skip("the fault library is C, and no C compiler (cc) is here")
    out = tmp_path_factory.mktemp("faults") / "faults.so"
    source = Path(__file__).parent / "native" / "faults.c"
    subprocess.run(["cc", "-O2", "-Wall", "-Werror", "-shared", "-fPIC", str(source), "-o", str(out), "-ldl"], check=True)
    return out


def preloaded(faults: Path, fault: str) -> dict[str, str]:
    """The environment of `env -i` with the fault library and its fault, nothing else."""
    return {"LD_PRELOAD": str(faults), "COSIM_FAULT": fault}


def swept(faults: Path, fault: str, run) -> tuple[list, object]:
    """``run(environment)`` with the K-th ``fault`` ("alloc", "dladdr") of an FMU's own libraries
    failing, for K = 1, 2, ... until a run no longer reaches it: (each run it reached, that last
    run); a failure if our libraries make more calls than any run should."""
    reached = []
    for k in range(1, MOST):
        done = run(preloaded(faults, f"{fault}:{k}"))
        if f"cosim-fault: {fault} {k} failed" not in done.stderr:
            return reached, done
        reached.append(done)
    pytest.fail(f"the FMU's libraries still make a {fault} call after {MOST}")


def fmu_messages(stderr: str) -> list[str]:
    """What the FMU logged at fmi2Error or fmi2Fatal through the native host's logger."""
    return [line for line in stderr.splitlines() if " status=3 " in line or " status=4 " in line]


@pytest.mark.parametrize("version", [2, 3])
def test_out_of_memory_at_any_allocation_in_a_native_host_is_an_error_that_says_so(faults, toy_fmus, toy_fmus3, tmp_path, version):
    host = compile_host(tmp_path, "fmi_host" if version == 2 else "fmi3_host")
    fmu = (toy_fmus if version == 2 else toy_fmus3)["Gain"]
    whole = native_run(host, fmu, *GAIN, {})
    assert whole.returncode == 0, whole.stderr
    reached, last = swept(faults, "alloc", lambda env: native_run(host, fmu, *GAIN, env))
    assert last.returncode == 0 and last.stdout == whole.stdout, last.stderr
    for k, done in enumerate(reached, start=1):
        assert done.returncode in (0, 2), f"allocation {k}: the host ended with {done.returncode}:\n{done.stderr[-3000:]}"
        if done.returncode == 0:  # a message's text that found no memory: the run goes on, its numbers the same
            assert done.stdout == whole.stdout, k
        else:
            said = fmu_messages(done.stderr)  # our libraries' own refusal is fatal; the slave's Python raising, an error
            assert any(("out of memory" in line and " status=4 logStatusFatal]" in line) or "MemoryError" in line for line in said), \
                (k, done.stderr[-3000:])
    assert len(reached) > 3, "the instantiation alone allocates more than this: the faults did not reach the libraries"


STATES = r"""
import ctypes, json, sys
from ctypes import byref
from pathlib import Path
from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2FMUstate)
from fmpy.fmi3 import FMU3Slave, fmi3FMUState, fmi3LogMessageCallback, fmi3IntermediateUpdateCallback

path = sys.argv[1]
md = read_model_description(path)
three = md.fmiVersion.startswith("3")
said, statuses = [], []
log2 = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: said.append((status, message.decode())))
log3 = fmi3LogMessageCallback(lambda env, status, category, message: said.append((status, message.decode())))
unzip = extract(path)
fmu = (FMU3Slave if three else FMU2Slave)(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                                          instanceName="faulty")
resources = Path(unzip, "resources")
api = "fmi3" if three else "fmi2"
State, word = (fmi3FMUState, "FMUState") if three else (fmi2FMUstate, "FMUstate")
def raw(name, *args):
    statuses.append(getattr(fmu.dll, api + name)(fmu.component, *args))
    return statuses[-1]
if three:
    fmu.component = fmu.fmi3InstantiateCoSimulation(b"faulty", md.guid.encode(), (str(resources) + "/").encode(), False, True, False, False,
                                                    None, 0, None, log3, fmi3IntermediateUpdateCallback())
else:
    callbacks = fmi2CallbackFunctions(logger=log2, allocateMemory=fmi2CallbackAllocateMemoryTYPE(calloc),
                                      freeMemory=fmi2CallbackFreeMemoryTYPE(free))
    fmu.component = fmu.fmi2Instantiate(b"faulty", 1, md.guid.encode(), resources.as_uri().encode(), byref(callbacks), False, True)
if fmu.component:
    categories = (ctypes.c_char_p * 2)(b"logAll", b"logStatusError")  # the front keeps copies: an allocation
    raw("SetDebugLogging", True, 2, categories)
    if three:
        raw("EnterInitializationMode", False, 0.0, 0.0, False, 0.0)
    else:
        raw("SetupExperiment", False, 0.0, 0.0, False, 0.0)
        raw("EnterInitializationMode")
    raw("ExitInitializationMode")
    states = [State() for _ in range(6)]  # the slave library's list of states grows at the first and the fifth
    for s in states:
        raw("Get" + word, byref(s))
    size = ctypes.c_size_t()
    if raw(("SerializedFMUStateSize" if three else "SerializedFMUstateSize"), states[0], byref(size)) == 0:
        data = ((ctypes.c_uint8 if three else ctypes.c_char) * size.value)()
        if raw("Serialize" + word, states[0], data, size) == 0:
            copy = State()
            if raw(("Deserialize" if three else "DeSerialize") + word, data, size, byref(copy)) == 0:
                raw("Set" + word, copy)
                raw("Free" + word, byref(copy))
    for s in states:
        if s:
            raw("Free" + word, byref(s))
    getattr(fmu.dll, api + "FreeInstance")(fmu.component)
print(json.dumps({"instantiated": bool(fmu.component), "statuses": statuses, "said": said}))
"""


@pytest.mark.parametrize("version", [2, 3])
def test_out_of_memory_for_fmu_states_in_a_python_host_is_an_fmi_error_that_says_so(faults, toy_fmus, toy_fmus3, tmp_path, version):
    """Logging categories chosen, states saved, serialized, restored and freed in a process with
    only FMPy: every call answers OK or, where memory ran out, fmi2Error (fmi3Error) with the
    reason logged."""
    fmu = (toy_fmus if version == 2 else toy_fmus3)["Gain"]
    reached, last = swept(faults, "alloc", lambda env: subprocess.run([sys.executable, "-I", "-c", STATES, str(fmu)], env=env, cwd=tmp_path,
                                                                       capture_output=True, text=True, timeout=120))
    for k, done in enumerate([*reached, last], start=1):
        assert done.returncode == 0, f"allocation {k}: the host ended with {done.returncode}:\n{done.stderr[-3000:]}"
        run = json.loads(done.stdout.splitlines()[-1])
        errors = [message for status, message in run["said"] if status >= 3]
        assert set(run["statuses"]) <= {0, 3}, (k, run)
        if done is last:  # no fault: every call OK
            assert run["instantiated"] and set(run["statuses"]) == {0} and not errors, run
        elif not run["instantiated"] or 3 in run["statuses"]:
            assert any("out of memory" in m or "MemoryError" in m for m in errors), (k, run)
    assert len(reached) > 3


LOCATING = ("cannot locate the FMU's own library", "cannot tell the model identifier from this library's file name")


def test_a_self_contained_fmu_that_cannot_locate_its_own_library_says_so(faults, host, tmp_path):
    """Each dladdr our libraries make failing in turn (the one way they learn where the FMU lies):
    the run goes on where the answer only served a message or a default, else it ends in an
    fmi2Fatal saying the FMU's own library cannot be located; never with a Python looked for in
    a folder that was never found."""
    from cosim.toolchain.build import build_script, targets

    fmu = build_script(Path(__file__).parent / "slaves" / "Gain.py", tmp_path, targets(2, self_contained=True))
    whole = native_run(host, fmu, *GAIN, {})
    assert whole.returncode == 0, whole.stderr
    reached, _ = swept(faults, "dladdr", lambda env: native_run(host, fmu, *GAIN, env))
    for k, done in enumerate(reached, start=1):
        assert done.returncode in (0, 2), f"dladdr {k}: the host ended with {done.returncode}:\n{done.stderr[-3000:]}"
        if done.returncode == 0:
            assert done.stdout == whole.stdout, k
        else:
            [fatal] = [line for line in fmu_messages(done.stderr) if "status=4" in line]
            assert any(reason in fatal for reason in LOCATING), (k, fatal)
    assert len(reached) > 2


def test_a_libpython_whose_path_does_not_resolve_is_refused_for_that_reason(faults, host, toy_fmus):
    """realpath failing on every libpython: each candidate is refused with that reason, not with a
    standard library said to be missing (nor started without its home)."""
    done = native_run(host, toy_fmus["Gain"], *GAIN, preloaded(faults, "realpath:libpython3"))
    assert done.returncode == 2, done.stderr
    [fatal] = [line for line in fmu_messages(done.stderr) if "status=4" in line]
    assert "but its own path does not resolve, so its standard library" in fatal, fatal
    assert "but no lib/python3" not in fatal, fatal


@pytest.fixture(scope="module")
def private_host(tmp_path_factory):
    return compile_host(tmp_path_factory.mktemp("native"), "private_python_host")


def test_a_private_python_that_cannot_be_made_visible_is_refused_and_left_unharmed(faults, private_host, toy_fmus):
    """As MATLAB holds its Python (RTLD_LOCAL): if making it visible to the slave library fails,
    the FMU says so, and does not start a second interpreter beside the host's."""
    minor = "3.12"
    library = machines.require(minor)[minor] / "lib" / f"libpython{minor}.so.1.0"
    done = native_run([private_host, library], toy_fmus["Gain"], *GAIN, preloaded(faults, "dlopen-global"))
    assert done.returncode == 2, done.stdout[-1000:] + done.stderr[-2000:]
    assert "cannot make the process's" in done.stderr and f"libpython{minor}.so.1.0 visible to this FMU" in done.stderr, done.stderr
    assert done.stdout.splitlines()[-1] == "finalized 0"  # the host's Python goes on and ends as it should
