"""The front libraries' log filtering and honest statuses (status_shim.c for FMI 2.0, fmi3_shim.c
for FMI 3.0), through FMPy alone with a slave that says something at every step (tests/slaves/
Chatty.py): an OK message reaches the host only while it asked for logging (at instantiation, or
by fmi2SetDebugLogging/fmi3SetDebugLogging later), a warning or an error always; the call
returns the worst status said during it, and the next call starts from OK again; a '%' reaches
an FMI 2.0 host escaped, as the standard's printf format wants."""
import pytest
from fmi_helpers import Instance
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2OK, fmi2Warning
from fmpy.fmi3 import FMU3Slave

LEVELS = {0: fmi2OK, 1: fmi2Warning, 3: fmi2Error}


def step2(inst: Instance, t: float) -> int:
    """fmi2DoStep's status, whatever it is."""
    return inst.fmu.fmi2DoStep(inst.fmu.component, t, 1e-3, 1)


@pytest.mark.parametrize("logging_on", [True, False])
@pytest.mark.parametrize("level", LEVELS)
def test_fmi2_an_ok_message_only_when_asked_for_and_a_warning_or_error_always(toy_fmus, level, logging_on):
    inst = Instance(toy_fmus["Chatty"], "chatty", logging_on).initialize({"level": level})
    inst.log.clear()
    try:
        status = step2(inst, 0.0)
    except FMICallException as exc:
        status = exc.status
    assert status == LEVELS[level]
    said = [(s, m) for s, m in inst.log if "step 0" in m]
    assert said == ([(LEVELS[level], "step 0 at t = 0 s: 100%% said")] if level or logging_on else []) + \
        ([(fmi2OK, "step 0 done")] if logging_on else [])  # the call's status is the worst said, not the last
    inst.free()


def test_fmi2_debug_logging_turns_the_ok_messages_on_and_off_and_each_call_starts_from_ok(toy_fmus):
    inst = Instance(toy_fmus["Chatty"], "chatty", logging_on=False).initialize({"level": 0})
    inst.log.clear()
    assert step2(inst, 0.0) == fmi2OK and inst.log == []
    assert inst.fmu.fmi2SetDebugLogging(inst.fmu.component, 1, 0, None) == fmi2OK
    assert step2(inst, 1e-3) == fmi2OK and [m for _, m in inst.log] == ["step 1 at t = 0.001 s: 100%% said", "step 1 done"]
    assert inst.fmu.fmi2SetDebugLogging(inst.fmu.component, 0, 0, None) == fmi2OK
    inst.log.clear()
    assert step2(inst, 2e-3) == fmi2OK and inst.log == []
    inst.free()
    warns = Instance(toy_fmus["Chatty"], "warns", logging_on=False).initialize({"level": 1})
    assert step2(warns, 0.0) == fmi2Warning
    values = _reals(1)
    assert warns.fmu.fmi2GetReal(warns.fmu.component, _vr(warns, "y"), 1, values) == fmi2OK  # a call after a warning: OK again
    assert values[0] == 1.0
    assert step2(warns, 1e-3) == fmi2Warning
    warns.free()


def _vr(inst, name):
    from fmpy.fmi2 import fmi2ValueReference

    return (fmi2ValueReference * 1)(inst.vr[name])


def _reals(n):
    from fmpy.fmi2 import fmi2Real

    return (fmi2Real * n)()


class Instance3:
    def __init__(self, fmu, name, logging_on):
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log = []
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=logging_on, logMessage=lambda env, status, category, message: self.log.append((status, message.decode())))

    def initialize(self, level):
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.setInt32([self.vr["level"]], [level])
        self.fmu.exitInitializationMode()
        return self

    def step(self, t):
        from ctypes import byref

        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        flags = [fmi3Boolean(False) for _ in range(3)]
        last = fmi3Float64(0.0)
        return self.fmu.fmi3DoStep(self.fmu.component, t, 1e-3, fmi3Boolean(True), *(byref(f) for f in flags), byref(last))


@pytest.mark.parametrize("logging_on", [True, False])
@pytest.mark.parametrize("level", LEVELS)
def test_fmi3_an_ok_message_only_when_asked_for_and_a_warning_or_error_always(toy_fmus3, level, logging_on):
    inst = Instance3(toy_fmus3["Chatty"], "chatty", logging_on).initialize(level)
    inst.log.clear()
    try:
        status = inst.step(0.0)
    except FMICallException as exc:
        status = exc.status
    assert status == LEVELS[level]  # fmi3OK, fmi3Warning, fmi3Error are fmi2's numbers
    said = [(s, m) for s, m in inst.log if "step 0" in m]
    assert said == ([(LEVELS[level], "step 0 at t = 0 s: 100% said")] if level or logging_on else []) + \
        ([(fmi2OK, "step 0 done")] if logging_on else [])  # FMI 3.0: no format; the status the worst said
    inst.fmu.freeInstance()


def test_fmi3_debug_logging_turns_the_ok_messages_on_and_off_and_each_call_starts_from_ok(toy_fmus3):
    inst = Instance3(toy_fmus3["Chatty"], "chatty", logging_on=False).initialize(0)
    inst.log.clear()
    assert inst.step(0.0) == fmi2OK and inst.log == []
    assert inst.fmu.fmi3SetDebugLogging(inst.fmu.component, True, 0, None) == fmi2OK
    assert inst.step(1e-3) == fmi2OK and [m for _, m in inst.log] == ["step 1 at t = 0.001 s: 100% said", "step 1 done"]
    inst.fmu.fmi3SetDebugLogging(inst.fmu.component, False, 0, None)
    inst.log.clear()
    assert inst.step(2e-3) == fmi2OK and inst.log == []
    inst.fmu.freeInstance()
    warns = Instance3(toy_fmus3["Chatty"], "warns", logging_on=False).initialize(1)
    assert warns.step(0.0) == fmi2Warning
    assert warns.fmu.getFloat64([warns.vr["y"]]) == [1.0]
    assert warns.step(1e-3) == fmi2Warning and len([m for _, m in warns.log if "said" in m]) == 2
    warns.fmu.freeInstance()


def test_a_host_without_a_logger_gets_its_statuses_and_no_messages(toy_fmus):
    """The standard lets a host give no logger function: the front then says nothing and lives."""
    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions

    md = read_model_description(str(toy_fmus["Chatty"]))
    callbacks = fmi2CallbackFunctions()  # logger NULL
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(toy_fmus["Chatty"])), modelIdentifier="Chatty", instanceName="mute")
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setInteger([next(v.valueReference for v in md.modelVariables if v.name == "level")], [3])
    fmu.exitInitializationMode()
    import ctypes

    do_step = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)(("fmi2DoStep", fmu.dll))
    assert do_step(fmu.component, 0.0, 1e-3, 1) == fmi2Error  # said an error, to no one
    assert do_step(fmu.component, 1e-3, 1e-3, 1) == fmi2Error
    fmu.freeInstance()
