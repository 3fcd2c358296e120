"""The front libraries' log filtering and statuses (fmi2_front.c for FMI 2.0, fmi3_front.c for FMI
3.0, over python_slave.c), through FMPy alone with a slave that says something at every step
(tests/slaves/Chatty.py).  PythonFMU's rule: a call's status is what the slave answered, never the
status a message was said with, which only tags it; every message reaches the host while it asked
for logging (at instantiation, or by fmi2SetDebugLogging/fmi3SetDebugLogging later), and with
logging off only the warnings and errors of a call that does not return OK (they explain it); a '%'
reaches an FMI 2.0 host escaped, as the standard's printf format wants."""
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


def expected(level: int, answer: int, logging_on: bool, escaped: str) -> list:
    """What a step of Chatty that says its words at ``level`` and answers ``answer`` hands the host."""
    said, done = (LEVELS[level], f"step 0 at t = 0 s: 100{escaped} said"), (fmi2OK, "step 0 done")
    if logging_on:
        return [said, done]
    return [said] if answer and level else []  # off: a failing call's warnings and errors explain it


@pytest.mark.parametrize("logging_on", [True, False])
@pytest.mark.parametrize("answer", LEVELS)
@pytest.mark.parametrize("level", LEVELS)
def test_fmi2_the_status_is_the_answer_and_a_message_goes_with_logging_on_or_to_explain_a_failing_call(toy_fmus, level, answer,
                                                                                                       logging_on):
    inst = Instance(toy_fmus["Chatty"], "chatty", logging_on).initialize({"level": level, "answer": answer})
    inst.log.clear()
    try:
        status = step2(inst, 0.0)
    except FMICallException as exc:
        status = exc.status
    assert status == LEVELS[answer]  # an error said in a step answered True is no error of the step (pythonfmu's rule)
    assert [(s, m) for s, m in inst.log if "step 0" in m] == expected(level, answer, logging_on, "%%")
    inst.free()


def test_fmi2_debug_logging_turns_the_messages_on_and_off_and_each_call_answers_for_itself(toy_fmus):
    inst = Instance(toy_fmus["Chatty"], "chatty", logging_on=False).initialize({"level": 3})
    inst.log.clear()
    assert step2(inst, 0.0) == fmi2OK and inst.log == []  # an error said, OK answered, logging off: nothing
    assert inst.fmu.fmi2SetDebugLogging(inst.fmu.component, 1, 0, None) == fmi2OK
    assert step2(inst, 1e-3) == fmi2OK and [m for _, m in inst.log] == ["step 1 at t = 0.001 s: 100%% said", "step 1 done"]
    assert inst.fmu.fmi2SetDebugLogging(inst.fmu.component, 0, 0, None) == fmi2OK
    inst.log.clear()
    assert step2(inst, 2e-3) == fmi2OK and inst.log == []
    inst.free()
    warns = Instance(toy_fmus["Chatty"], "warns", logging_on=False).initialize({"level": 1, "answer": 1})
    assert step2(warns, 0.0) == fmi2Warning
    warns.fmu.setInteger([warns.vr["answer"]], [0])
    values = _reals(1)
    assert warns.fmu.fmi2GetReal(warns.fmu.component, _vr(warns, "y"), 1, values) == fmi2OK  # a call after a warning: OK again
    assert values[0] == 1.0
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

    def initialize(self, level, answer=0):
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.setInt32([self.vr["level"], self.vr["answer"]], [level, answer])
        self.fmu.exitInitializationMode()
        return self

    def step(self, t):
        from ctypes import byref

        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        flags = [fmi3Boolean(False) for _ in range(3)]
        last = fmi3Float64(0.0)
        return self.fmu.fmi3DoStep(self.fmu.component, t, 1e-3, fmi3Boolean(True), *(byref(f) for f in flags), byref(last))


@pytest.mark.parametrize("logging_on", [True, False])
@pytest.mark.parametrize("answer", LEVELS)
@pytest.mark.parametrize("level", LEVELS)
def test_fmi3_the_status_is_the_answer_and_a_message_goes_with_logging_on_or_to_explain_a_failing_call(toy_fmus3, level, answer,
                                                                                                       logging_on):
    inst = Instance3(toy_fmus3["Chatty"], "chatty", logging_on).initialize(level, answer)
    inst.log.clear()
    try:
        status = inst.step(0.0)
    except FMICallException as exc:
        status = exc.status
    assert status == LEVELS[answer]  # fmi3OK, fmi3Warning, fmi3Error are fmi2's numbers
    assert [(s, m) for s, m in inst.log if "step 0" in m] == expected(level, answer, logging_on, "%")  # FMI 3.0: no format
    inst.fmu.freeInstance()


def test_fmi3_debug_logging_turns_the_messages_on_and_off_and_each_call_answers_for_itself(toy_fmus3):
    inst = Instance3(toy_fmus3["Chatty"], "chatty", logging_on=False).initialize(3)
    inst.log.clear()
    assert inst.step(0.0) == fmi2OK and inst.log == []
    assert inst.fmu.fmi3SetDebugLogging(inst.fmu.component, True, 0, None) == fmi2OK
    assert inst.step(1e-3) == fmi2OK and [m for _, m in inst.log] == ["step 1 at t = 0.001 s: 100% said", "step 1 done"]
    inst.fmu.fmi3SetDebugLogging(inst.fmu.component, False, 0, None)
    inst.log.clear()
    assert inst.step(2e-3) == fmi2OK and inst.log == []
    inst.fmu.freeInstance()
    warns = Instance3(toy_fmus3["Chatty"], "warns", logging_on=False).initialize(1, 1)
    assert warns.step(0.0) == fmi2Warning
    warns.fmu.setInt32([warns.vr["answer"]], [0])
    assert warns.fmu.getFloat64([warns.vr["y"]]) == [1.0]
    assert warns.step(1e-3) == fmi2OK and len([m for _, m in warns.log if "said" in m]) == 1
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
    fmu.setInteger([next(v.valueReference for v in md.modelVariables if v.name == "answer")], [3])
    fmu.exitInitializationMode()
    import ctypes

    do_step = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)(("fmi2DoStep", fmu.dll))
    assert do_step(fmu.component, 0.0, 1e-3, 1) == fmi2Error  # answered an error, said to no one
    assert do_step(fmu.component, 1e-3, 1e-3, 1) == fmi2Error
    fmu.freeInstance()


def test_fmi2_a_warning_answered_at_setup_a_restore_or_a_read_is_the_calls_status_and_one_said_is_not(toy_fmus):
    """The front passes the slave library's status on: a warning answered while setting up,
    restoring a state or computing the outputs comes back as the call's fmi2Warning, and the call
    has done its work; a warning said while saving a state (which answers the state) is the
    message's tag only."""
    inst = Instance(toy_fmus["Chatty"], "warns", logging_on=True)
    fmu = inst.fmu
    fmu.setInteger([inst.vr["level"], inst.vr["answer"]], [1, 1])
    assert fmu.fmi2SetupExperiment(fmu.component, 0, 0.0, 0.0, 0, 0.0) == fmi2Warning
    assert fmu.fmi2EnterInitializationMode(fmu.component) == fmi2OK
    fmu.exitInitializationMode()
    assert step2(inst, 0.0) == fmi2Warning
    from ctypes import byref

    from fmpy.fmi2 import fmi2FMUstate

    state = fmi2FMUstate()
    assert fmu.fmi2GetFMUstate(fmu.component, byref(state)) == fmi2OK and state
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
    warning answered and returns it; a state restored with a warning is restored, its time with
    it; a state saved, serialized or read from bytes answers the state, so a warning said then is
    a tag only."""
    from ctypes import byref

    from fmpy.fmi3 import fmi3FMUState

    inst = Instance3(toy_fmus3["Chatty"], "warns", logging_on=True)
    fmu, time = inst.fmu, inst.vr["time"]
    fmu.setInt32([inst.vr["level"], inst.vr["answer"]], [1, 1])
    assert fmu.fmi3EnterInitializationMode(fmu.component, False, 0.0, 0.0, False, 0.0) == fmi2Warning
    assert [(s, m) for s, m in inst.log if m.startswith(("set up", "entered"))] == \
        [(fmi2Warning, "set up at t = 0 s"), (fmi2OK, "entered initialization")]
    fmu.exitInitializationMode()
    assert inst.step(0.0) == fmi2Warning
    state = fmi3FMUState()
    assert fmu.fmi3GetFMUState(fmu.component, byref(state)) == fmi2OK and state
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
    assert fmu.fmi3SerializedFMUStateSize(fmu.component, state, byref(size)) == fmi2OK  # said a warning, serializing: a tag
    assert (fmi2Warning, "state serialized") in inst.log
    data = fmu.serializeFMUState(state)
    assert size.value == len(data) and ctypes.c_double.from_buffer_copy(bytes(data[-8:])).value == 1e-3  # its time after the state
    read = fmi3FMUState()

    buffer = (ctypes.c_ubyte * len(data)).from_buffer_copy(data)
    assert fmu.fmi3DeserializeFMUState(fmu.component, buffer, len(data), byref(read)) == fmi2OK and read
    assert inst.step(1e-3) == fmi2Warning and fmu.fmi3SetFMUState(fmu.component, read) == fmi2Warning
    assert fmu.getFloat64([time]) == [1e-3] and fmu.getFloat64([inst.vr["y"]]) == [1.0]
    fmu.fmi3FreeFMUState(fmu.component, byref(read))
    fmu.fmi3FreeFMUState(fmu.component, byref(state))
    fmu.freeInstance()


@pytest.mark.parametrize("logging_on", [True, False])
def test_a_message_said_as_pending_is_no_status_of_the_call(toy_fmus, toy_fmus3, logging_on):
    """fmi2Pending is a status of asynchronous calls, which our FMUs never make: a slave that says
    something at it gets an fmi2OK call, its message passed on while logging is on, as said (FMI
    2.0), or as fmi3OK, FMI 3.0 having no Pending."""
    inst = Instance(toy_fmus["Chatty"], "pending", logging_on).initialize({"level": 5})
    inst.log.clear()
    assert step2(inst, 0.0) == fmi2OK
    assert [s for s, m in inst.log if "said" in m] == ([5] if logging_on else [])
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
    def run(level, on, categories, answer=0):
        if version == 2:
            inst = Instance(toy_fmus["Chatty"], "chatty", logging_on=False).initialize({"level": level, "answer": answer})
            inst.fmu.setDebugLogging(on, categories)
            step = step2
        else:
            inst = Instance3(toy_fmus3["Chatty"], "chatty", logging_on=False).initialize(level, answer)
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
    assert run(1, False, ["logAll"]) == []  # off: no choice, and a call answered OK says nothing
    assert run(1, False, ["logAll"], answer=1) == ["step 0"]  # off: the warning that explains a warning answered
    assert run(3, True, ["logAll"]) == ["step 0", "step 0 done"]  # the error, though not of logAll
