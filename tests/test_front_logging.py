"""The front libraries' log filtering and honest statuses (fmi2_front.c for FMI 2.0, fmi3_front.c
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


def test_fmi2_a_warning_at_setup_or_with_a_state_is_the_calls_status(toy_fmus):
    """The front passes the slave library's status on: a warning said while setting up, saving or
    restoring a state, or computing the outputs comes back as the call's fmi2Warning, and the call
    has done its work."""
    inst = Instance(toy_fmus["Chatty"], "warns", logging_on=True)
    fmu = inst.fmu
    fmu.setInteger([inst.vr["level"]], [1])
    assert fmu.fmi2SetupExperiment(fmu.component, 0, 0.0, 0.0, 0, 0.0) == fmi2Warning
    assert fmu.fmi2EnterInitializationMode(fmu.component) == fmi2OK
    fmu.exitInitializationMode()
    assert step2(inst, 0.0) == fmi2Warning
    from ctypes import byref

    from fmpy.fmi2 import fmi2FMUstate

    state = fmi2FMUstate()
    assert fmu.fmi2GetFMUstate(fmu.component, byref(state)) == fmi2Warning and state
    assert step2(inst, 1e-3) == fmi2Warning
    assert fmu.fmi2SetFMUstate(fmu.component, state) == fmi2Warning
    fmu.setInteger([inst.vr["reading"]], [1])
    values = _reals(1)
    assert fmu.fmi2GetReal(fmu.component, _vr(inst, "y"), 1, values) == fmi2Warning and values[0] == 1.0
    assert [s for s, m in inst.log if m.startswith(("set up", "state saved", "state restored", "outputs"))] == [fmi2Warning] * 4
    inst.free()


def test_fmi3_a_warning_in_one_part_of_a_call_neither_ends_it_nor_is_lost(toy_fmus3):
    """An FMI 3.0 call the front makes of several slave-library calls (entering initialization is
    set-up then entering; reading time beside an output reads them one by one) goes on past a
    warning and returns it; a state saved or restored with a warning is saved or restored, its
    time with it."""
    from ctypes import byref

    from fmpy.fmi3 import fmi3FMUState

    inst = Instance3(toy_fmus3["Chatty"], "warns", logging_on=True)
    fmu, time = inst.fmu, inst.vr["time"]
    fmu.setInt32([inst.vr["level"]], [1])
    assert fmu.fmi3EnterInitializationMode(fmu.component, False, 0.0, 0.0, False, 0.0) == fmi2Warning
    assert [(s, m) for s, m in inst.log if m.startswith(("set up", "entered"))] == \
        [(fmi2Warning, "set up at t = 0 s"), (fmi2OK, "entered initialization")]
    fmu.exitInitializationMode()
    assert inst.step(0.0) == fmi2Warning
    state = fmi3FMUState()
    assert fmu.fmi3GetFMUState(fmu.component, byref(state)) == fmi2Warning and state
    assert inst.step(1e-3) == fmi2Warning and fmu.getFloat64([time]) == [2e-3]
    assert fmu.fmi3SetFMUState(fmu.component, state) == fmi2Warning
    assert fmu.getFloat64([time]) == [1e-3]  # the state's time came back with it
    fmu.setInt32([inst.vr["reading"]], [1])
    from fmpy.fmi3 import fmi3Float64, fmi3ValueReference

    vrs, values = (fmi3ValueReference * 2)(inst.vr["y"], time), (fmi3Float64 * 2)()
    assert fmu.fmi3GetFloat64(fmu.component, vrs, 2, values, 2) == fmi2Warning
    assert list(values) == [1.0, 1e-3]  # the output that warned, then time: both read
    fmu.setInt32([inst.vr["reading"]], [0])
    import ctypes

    size = ctypes.c_size_t()
    assert fmu.fmi3SerializedFMUStateSize(fmu.component, state, byref(size)) == fmi2Warning  # the slave said so, serializing
    data = fmu.serializeFMUState(state)
    assert size.value == len(data) and ctypes.c_double.from_buffer_copy(bytes(data[-8:])).value == 1e-3  # its time after the state
    read = fmi3FMUState()

    buffer = (ctypes.c_ubyte * len(data)).from_buffer_copy(data)
    assert fmu.fmi3DeserializeFMUState(fmu.component, buffer, len(data), byref(read)) == fmi2Warning and read  # kept despite it
    assert inst.step(1e-3) == fmi2Warning and fmu.fmi3SetFMUState(fmu.component, read) == fmi2Warning
    assert fmu.getFloat64([time]) == [1e-3] and fmu.getFloat64([inst.vr["y"]]) == [1.0]
    fmu.fmi3FreeFMUState(fmu.component, byref(read))
    fmu.fmi3FreeFMUState(fmu.component, byref(state))
    fmu.freeInstance()


@pytest.mark.parametrize("logging_on", [True, False])
def test_a_message_said_as_pending_is_no_status_of_the_call(toy_fmus, toy_fmus3, logging_on):
    """fmi2Pending is a status of asynchronous calls, which our FMUs never make: a slave that says
    something at it gets an fmi2OK call, its message passed on as said (FMI 2.0), or as fmi3OK,
    FMI 3.0 having no Pending, and so only while logging is on."""
    inst = Instance(toy_fmus["Chatty"], "pending", logging_on).initialize({"level": 5})
    inst.log.clear()
    assert step2(inst, 0.0) == fmi2OK
    assert [s for s, m in inst.log if "said" in m] == [5]
    inst.free()
    inst3 = Instance3(toy_fmus3["Chatty"], "pending", logging_on).initialize(5)
    inst3.log.clear()
    assert inst3.step(0.0) == fmi2OK
    assert [s for s, m in inst3.log if "said" in m] == ([fmi2OK] if logging_on else [])
    inst3.fmu.freeInstance()


def test_fmi3_every_message_comes_with_the_instance_environment_the_host_gave(toy_fmus3):
    """A host tells its instances apart by the instanceEnvironment it passed at instantiation:
    each logMessage call carries it back."""
    import ctypes
    import os

    from fmpy.fmi3 import fmi3InstanceEnvironment, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback, fmi3ValueReference

    path = toy_fmus3["Chatty"]
    md = read_model_description(str(path))
    unzipped = extract(str(path))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="Chatty", instanceName="mine")
    environments = []
    log = fmi3LogMessageCallback(lambda env, status, category, message: environments.append(env))
    ours = ctypes.c_int(7)  # any address the host likes
    fmu.component = fmu.fmi3InstantiateCoSimulation(b"mine", md.guid.encode(), (os.path.join(unzipped, "resources") + os.sep).encode(),
                                                    False, True, False, False, (fmi3ValueReference * 0)(), 0,
                                                    fmi3InstanceEnvironment(ctypes.addressof(ours)), log, fmi3IntermediateUpdateCallback())
    assert fmu.component
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setInt32([vr["level"]], [1])
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    Instance3.step(type("Host", (), {"fmu": fmu})(), 0.0)
    fmu.fmi3FreeInstance(fmu.component)
    assert len(environments) >= 3 and set(environments) == {ctypes.addressof(ours)}


@pytest.mark.parametrize("version", [2, 3])
def test_the_categories_a_host_chooses_are_the_debug_messages_it_gets_and_an_error_comes_whatever_its_category(
        toy_fmus, toy_fmus3, version):
    """fmi2SetDebugLogging / fmi3SetDebugLogging with categories: below the error status only
    messages of those categories reach the host (Chatty's step warning is pythonfmu's
    logStatusWarning, its "done" logAll); an error comes in any category; no category chosen,
    or logging switched off, ends the choice."""
    def run(level, on, categories):
        if version == 2:
            inst = Instance(toy_fmus["Chatty"], "chatty", logging_on=False).initialize({"level": level})
            inst.fmu.setDebugLogging(on, categories)
            step = step2
        else:
            inst = Instance3(toy_fmus3["Chatty"], "chatty", logging_on=False).initialize(level)
            inst.fmu.setDebugLogging(on, categories)
            step = Instance3.step
        inst.log.clear()
        try:
            step(inst, 0.0)
        except FMICallException:
            pass
        said = sorted(m.replace("%%", "%").split(" at t")[0].split(" done")[0] + (" done" if "done" in m else "")
                      for _, m in inst.log)
        (inst.free if version == 2 else inst.fmu.freeInstance)()
        return said

    assert run(1, True, ["logStatusWarning"]) == ["step 0"]
    assert run(1, True, ["logAll"]) == ["step 0 done"]
    assert run(1, True, ["logAll", "logStatusWarning"]) == ["step 0", "step 0 done"]
    assert run(1, True, ["logStatusError"]) == []
    assert run(1, True, []) == ["step 0", "step 0 done"]
    assert run(1, False, ["logAll"]) == ["step 0"]  # off: no choice, the warning as always
    assert run(3, True, ["logAll"]) == ["step 0", "step 0 done"]  # the error, though not of logAll
