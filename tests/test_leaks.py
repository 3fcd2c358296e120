"""Instantiating and freeing our FMUs again and again, as Simulink and Dymola do at every run and a
sweep at every point, leaks nothing: neither the C libraries' memory (each instance's front and
slave records, its name, the escaped copy of a message with a '%', an FMU state and its
serialization) nor the Python slave behind it, nor a file left open; nor what an instantiation the slave
library refuses leaves.  Measured in a process of its own that imports FMPy
and nothing of this project, with every FMU of both standards alive in it: glibc's count of the
bytes in use (mallinfo2) and Python's of its allocated blocks, after a warm-up, over many more
cycles.  A leak of one small allocation per cycle is 32 bytes or more per cycle; of the slave,
dozens of Python blocks.  The toy slaves (no NumPy) run the very libraries the paper's FMUs run;
NumPy's own caches make those FMUs' memory in use wander by some 10-25 KB whatever the number of
cycles, which would hide a leak of a few bytes per cycle."""
import json
import platform
import subprocess
import sys
from pathlib import Path

import pytest

CYCLES = 300  # measured after as many again of warm-up

MEASURED = r"""
import ctypes, gc, json, os, sys

class MallInfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in
                ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL(None)
libc.mallinfo2.restype = MallInfo2

def in_use():
    gc.collect()
    info = libc.mallinfo2()
    return info.uordblks + info.hblkhd, sys.getallocatedblocks(), len(os.listdir("/proc/self/fd"))
"""
"""What a probe measures (glibc's bytes in use, Python's blocks, the open files), in the probe's process."""

PROBE = MEASURED + r"""
from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2FMUstate)
from fmpy.fmi3 import FMU3Slave, fmi3FMUState

def opened(path, i):
    md = read_model_description(path)
    three = md.fmiVersion.startswith("3")
    fmu = (FMU3Slave if three else FMU2Slave)(guid=md.guid, unzipDirectory=extract(path),
                                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"instance{i}")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    reals = [v.valueReference for v in md.modelVariables if v.type in ("Real", "Float64")]  # parameters among them: the slow path
    parameters = [v.valueReference for v in md.modelVariables if v.type in ("Real", "Float64") and v.causality == "parameter"]
    return fmu, three, vr, reals, parameters

warnings = [0]  # counted, not kept: a growing list would be memory in use
def log2(env, name, status, category, message):
    warnings[0] += status == 1
def log3(env, status, category, message):
    warnings[0] += status == 1
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(log2)
callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3LogMessageCallback
LOG3, NO_UPDATE = fmi3LogMessageCallback(log3), fmi3IntermediateUpdateCallback()

def refused(fmu, three):
    # an instantiation the slave library refuses (a resource folder without the model): all the
    # front allocated for it goes again
    from ctypes import byref
    if three:
        assert fmu.fmi3InstantiateCoSimulation(b"refused", fmu.guid.encode(), b"/nonexistent-cosim-probe/", False, False, False,
                                               False, None, 0, None, LOG3, NO_UPDATE) is None
    else:
        assert fmu.fmi2Instantiate(b"refused", 1, fmu.guid.encode(), b"file:///nonexistent-cosim-probe", byref(callbacks),
                                   False, False) is None

def cycle(fmu, three, vr, reals, parameters):
    from ctypes import byref
    refused(fmu, three)
    if three:
        fmu.instantiate(loggingOn=True, logMessage=log3)
        fmu.setDebugLogging(True, ["logAll", "logStatusWarning"])  # the categories chosen: copies the front keeps
        if "level" in vr:
            fmu.setInt32([vr["level"]], [1])  # warnings with a '%' at every step, and at set-up and the states
        fmu.enterInitializationMode(startTime=0.0)
        fmu.setFloat64(parameters, fmu.getFloat64(parameters))  # the slow path's writes
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 1e-3)
        fmu.getFloat64(reals)
        fmu.setBoolean([], [])  # the conversions' buffers, even for no value
        fmu.getBoolean([])
        state = fmi3FMUState()
        fmu.fmi3GetFMUState(fmu.component, byref(state))
        data = fmu.serializeFMUState(state)
        copy = fmu.deserializeFMUState(data)
        fmu.fmi3SetFMUState(fmu.component, copy)
        fmu.fmi3FreeFMUState(fmu.component, byref(copy))
        fmu.fmi3FreeFMUState(fmu.component, byref(state))
        fmu.terminate()
        fmu.fmi3FreeInstance(fmu.component)  # not freeInstance(): that also unloads the library
    else:
        fmu.instantiate(loggingOn=True, callbacks=callbacks)
        fmu.setDebugLogging(True, ["logAll", "logStatusWarning"])
        if "level" in vr:
            fmu.setInteger([vr["level"]], [1])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal(parameters, fmu.getReal(parameters))
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 1e-3)
        fmu.getReal(reals)
        if "level" in vr:
            fmu.getInteger([vr["level"]])
        state = fmi2FMUstate()
        fmu.fmi2GetFMUstate(fmu.component, byref(state))
        data = fmu.serializeFMUstate(state)
        small = (ctypes.c_char * 1)()  # a buffer too small: refused, nothing kept
        assert fmu.dll.fmi2SerializeFMUstate(fmu.component, state, small, ctypes.c_size_t(1)) == 3
        copy = fmu.deSerializeFMUstate(data)
        fmu.fmi2SetFMUstate(fmu.component, copy)
        fmu.fmi2FreeFMUstate(fmu.component, byref(copy))
        fmu.fmi2FreeFMUstate(fmu.component, byref(state))
        fmu.terminate()
        fmu.fmi2FreeInstance(fmu.component)

fmus = [opened(path, i) for i, path in enumerate(sys.argv[2:])]
cycles = int(sys.argv[1])
for _ in range(cycles):
    for f in fmus:
        cycle(*f)
before = in_use()
for _ in range(cycles):
    for f in fmus:
        cycle(*f)
after = in_use()
print(json.dumps({"bytes": after[0] - before[0], "blocks": after[1] - before[1], "files": after[2] - before[2],
                  "warnings": warnings[0]}))
"""


@pytest.mark.skipif(platform.system() != "Linux", reason="glibc's mallinfo2 counts the bytes in use")
def test_instantiating_and_freeing_again_and_again_leaks_nothing(toy_fmus, toy_fmus3, tmp_path):
    paths = [fmus[name] for fmus in (toy_fmus, toy_fmus3) for name in ("Chatty", "Gain", "Integrator")]
    done = subprocess.run([sys.executable, "-I", "-c", PROBE, str(CYCLES), *map(str, paths)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    grown = json.loads(done.stdout.strip().splitlines()[-1])
    assert grown["warnings"] >= 2 * CYCLES * 2 * 3  # Chatty's '%' warnings went through the fronts, both standards
    assert grown["bytes"] < 16 * CYCLES, f"{grown['bytes']} bytes more in use after {CYCLES} more cycles of {len(paths)} FMUs"
    assert grown["blocks"] < CYCLES, f"{grown['blocks']} more Python blocks after {CYCLES} more cycles of {len(paths)} FMUs"
    assert grown["files"] == 0, f"{grown['files']} more open files after {CYCLES} more cycles of {len(paths)} FMUs"


@pytest.mark.skipif(platform.system() != "Linux", reason="reads /proc/self/maps")
@pytest.mark.parametrize("version", [2, 3])
def test_the_slave_library_goes_with_the_last_instance_and_comes_back_with_the_next(fmus, fmus3, version):
    """The front loads the slave library for its first instance and unloads it when its last
    is freed (so that nothing of the FMU stays mapped, and a host on Windows can remove the
    folder it unzipped), while the front itself stays loaded: this process's own maps say so;
    and no file of the folder is held open meanwhile."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    path = str((fmus if version == 2 else fmus3)["APIDSMController"])
    md, folder = read_model_description(path), str(extract(path))

    def mapped() -> set[str]:
        with open("/proc/self/maps") as maps:
            return {line.split()[-1].rsplit("/", 1)[-1] for line in maps if folder in line}

    def held_open() -> list[str]:  # a file of the folder still open would keep Windows from removing it
        import os

        return [target for fd in os.listdir("/proc/self/fd") if folder in (target := os.path.realpath(f"/proc/self/fd/{fd}"))]

    fmu_class = FMU2Slave if version == 2 else FMU3Slave
    fmus_ = [fmu_class(guid=md.guid, unzipDirectory=folder, modelIdentifier="APIDSMController", instanceName=f"i{i}") for i in (1, 2)]
    both = {"APIDSMController.so", "APIDSMController.python.so"}
    if version == 2:  # an instantiation refused for want of callbacks leaves nothing loaded either
        resources = Path(folder, "resources").as_uri().encode()
        assert fmus_[0].fmi2Instantiate(b"none", 1, md.guid.encode(), resources, None, False, False) is None
        assert mapped() == {"APIDSMController.so"}
    for round_ in range(2):
        for fmu in fmus_:
            fmu.instantiate()
        assert mapped() == both
        assert held_open() == [], "the FMU's files it read (its build record, its slave's sources) are closed"
        free = [getattr(fmu, f"fmi{version}FreeInstance") for fmu in fmus_]
        free[0](fmus_[0].component)
        assert mapped() == both, "the second instance still runs in the slave library"
        free[1](fmus_[1].component)
        assert mapped() == {"APIDSMController.so"}, round_
        assert held_open() == []


def test_what_a_slaves_methods_return_goes_when_the_call_ends(tmp_path):
    """A slave's method that the FMI call needs nothing from may still return an object (a user's
    ``return self.result``); the slave library drops it at once, on every Python (None and True
    stay alive whatever is done to them since 3.12: a counted object of the slave's own shows it)."""
    import gc

    from fmi_helpers import Instance

    from cosim.toolchain.build import build_script

    fmu = build_script(Path(__file__).parent / "slaves" / "Returning.py", tmp_path)
    inst = Instance(fmu, "returning")
    try:
        returned = next(o for o in gc.get_objects() if isinstance(o, type) and o.__name__ == "Returned")  # the slave's, in this process
        for cycle in range(1, 21):
            inst.fmu.reset()
            inst.initialize({"k": 2.0})  # setup_experiment, enter_initialization_mode, set_real, exit_initialization_mode
            inst.fmu.doStep(0.0, 1e-3)
            inst.fmu.terminate()
            gc.collect()
            assert (returned.made, returned.alive) == (5 * cycle, 0)
    finally:
        inst.free()


EXCHANGE_PROBE = MEASURED + r"""
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, fmi2EventInfo

path, calls = sys.argv[1], int(sys.argv[2])
md = read_model_description(path)
fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.modelExchange.modelIdentifier, instanceName="ball")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.newDiscreteStates()
fmu.enterContinuousTimeMode()
n, m = md.numberOfContinuousStates, md.numberOfEventIndicators
x, dx, z, nominal = ((ctypes.c_double * n)(), (ctypes.c_double * n)(), (ctypes.c_double * max(1, m))(), (ctypes.c_double * n)())
c, two, one = ctypes.c_void_p(fmu.component), ctypes.c_size_t(n), ctypes.c_size_t(m)
info = fmi2EventInfo()
enter, terminate = ctypes.c_int(), ctypes.c_int()
d = fmu.dll

def calls_once(k):
    d.fmi2SetTime(c, ctypes.c_double(k * 1e-4))
    d.fmi2GetContinuousStates(c, x, two)
    d.fmi2SetContinuousStates(c, x, two)
    d.fmi2GetDerivatives(c, dx, two)
    d.fmi2GetEventIndicators(c, z, one)
    d.fmi2GetNominalsOfContinuousStates(c, nominal, two)
    d.fmi2CompletedIntegratorStep(c, 1, ctypes.byref(enter), ctypes.byref(terminate))
    d.fmi2EnterEventMode(c)
    d.fmi2NewDiscreteStates(c, ctypes.byref(info))
    d.fmi2EnterContinuousTimeMode(c)

for k in range(calls):
    calls_once(k)
before = in_use()
for k in range(calls):
    calls_once(k)
after = in_use()
fmu.terminate()
fmu.freeInstance()
print(json.dumps({"bytes": after[0] - before[0], "blocks": after[1] - before[1], "files": after[2] - before[2]}))
"""


@pytest.mark.parametrize("model", ["plant", "ball"])
def test_the_model_exchange_calls_leak_nothing(fmus, tmp_path, model):
    """Every model exchange call of the FMI 2.0 front, 20 000 times: on the plant (whose set_time
    the slave library calls) and on gina's ball (a user's model, tests/users/gina, without one: its
    attribute ``time`` is set): glibc's bytes in use and Python's blocks as before, after as many
    calls of warm-up (a float kept per call would be 24 bytes a call, 480 KB)."""
    from cosim.toolchain.user import build_user_fmu

    fmu = fmus["TwoLinkArm"] if model == "plant" else build_user_fmu(Path(__file__).parent / "users" / "gina" / "Ball.py", out_dir=tmp_path)
    done = subprocess.run([sys.executable, "-c", EXCHANGE_PROBE, str(fmu), "20000"], capture_output=True, text=True, timeout=600,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    measured = json.loads(done.stdout.splitlines()[-1])
    assert measured["blocks"] <= 50 and measured["bytes"] <= 16_384 and measured["files"] == 0, measured
