"""The FMI 3.0 front's FMU states (fmi3_front.c), through FMPy and raw calls on a toy FMU
(tests/slaves/Integrator.py: x' = u, y = x): a state holds the independent variable with the
slave's own state, in memory and serialized (the slave's bytes, then the time's eight); getting
into a state already handed out overwrites it; a buffer too small, bytes too few or foreign, a
pointer the FMU never handed out are each refused with fmi3Error and a message naming the call;
freeing takes the address of the variable (and, as fmusim 0.0.39 gives it, the state itself)."""
import ctypes
import struct

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3FMUState

from cosim.toolchain.fmi3 import TIME_VALUE_REFERENCE

OK, ERROR = 0, 3


class Toy:
    def __init__(self, fmu, name="toy", logging_on=True):
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log = []
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=logging_on, logMessage=lambda env, status, category, message: self.log.append((status, message.decode())))
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.setFloat64([self.vr["x0"]], [1.0])
        self.fmu.exitInitializationMode()

    def run(self, t, steps, u=2.0):
        for k in range(steps):
            self.fmu.setFloat64([self.vr["u"]], [u])
            self.fmu.doStep(t + k * 0.25, 0.25)
        return t + steps * 0.25

    def now(self):
        return self.fmu.getFloat64([TIME_VALUE_REFERENCE])[0], self.fmu.getFloat64([self.vr["y"]])[0]

    def raw(self, call, *args):
        """A call without FMPy's prototype or its checks: the status as returned, and the errors said."""
        before = len(self.log)
        status = self.fmu.dll._FuncPtr((call, self.fmu.dll))(ctypes.c_void_p(self.fmu.component), *args)
        return status, [m for s, m in self.log[before:] if s == ERROR]


@pytest.fixture
def toy(toy_fmus3):
    made = []

    def make(name="toy", logging_on=True):
        made.append(Toy(toy_fmus3["Integrator"], name, logging_on))
        return made[-1]

    yield make
    for t in made:
        t.fmu.freeInstance()


def test_a_state_brings_back_the_time_with_the_slaves_state(toy):
    a = toy()
    t = a.run(0.0, 2)
    assert a.now() == (0.5, 2.0)
    state = a.fmu.getFMUState()
    a.run(t, 3)
    assert a.now() == (1.25, 3.5)
    a.fmu.setFMUState(state)
    assert a.now() == (0.5, 2.0)
    a.run(0.5, 1)
    assert a.now() == (0.75, 2.5)
    before = state.value  # the same variable again: the state it names is overwritten, not a new one made
    assert a.raw("fmi3GetFMUState", ctypes.byref(state)) == (OK, []) and state.value == before
    a.run(0.75, 1)
    a.fmu.setFMUState(state)
    assert a.now() == (0.75, 2.5)
    a.fmu.freeFMUState(state)
    assert state.value is None


def test_a_serialized_state_is_the_slaves_bytes_then_the_time_and_restores_in_another_instance(toy):
    a, b = toy("a"), toy("b")
    a.run(0.0, 3)
    state = a.fmu.getFMUState()
    size = ctypes.c_size_t()
    assert a.raw("fmi3SerializedFMUStateSize", state, ctypes.byref(size)) == (OK, [])
    data = a.fmu.serializeFMUState(state)
    assert len(data) == size.value and struct.unpack("<d", data[-8:]) == (0.75,) and data.startswith(b'{"format":"apidsm-cosim FMU state"')
    exact = (ctypes.c_char * size.value)()
    assert a.raw("fmi3SerializeFMUState", state, exact, ctypes.c_size_t(size.value)) == (OK, [])
    assert bytes(exact) == data
    short = (ctypes.c_char * (size.value - 1))()
    status, said = a.raw("fmi3SerializeFMUState", state, short, ctypes.c_size_t(size.value - 1))
    assert status == ERROR and said == [f"fmi3SerializeFMUState: a buffer of {size.value - 1} bytes is smaller than the {size.value} "
                                        "fmi3SerializedFMUStateSize said"]
    restored = b.fmu.deserializeFMUState(data)
    b.fmu.setFMUState(restored)
    assert b.now() == (0.75, 2.5) and a.now() == (0.75, 2.5)
    moved = data[:-8] + struct.pack("<d", 0.5)  # the time is the last eight bytes
    again = b.fmu.deserializeFMUState(moved, restored)  # into the state already held: overwritten
    assert again.value == restored.value
    b.fmu.setFMUState(again)
    assert b.now() == (0.5, 2.5)
    b.fmu.freeFMUState(restored)
    a.fmu.freeFMUState(state)


def test_a_state_serialized_after_the_instance_moved_on_carries_the_time_it_was_saved_at(toy):
    """Saved at 0.75 s, serialized at 1.5 s: the bytes hold 0.75 and the slave's state of then,
    and restore both, in the instance itself and in another."""
    a, b = toy("a"), toy("b")
    t = a.run(0.0, 3)
    state = a.fmu.getFMUState()
    a.run(t, 3)
    assert a.now() == (1.5, 4.0)
    data = a.fmu.serializeFMUState(state)
    assert struct.unpack("<d", data[-8:]) == (0.75,)
    for into in (a, b):
        restored = into.fmu.deserializeFMUState(data)
        into.fmu.setFMUState(restored)
        assert into.now() == (0.75, 2.5)
        into.run(0.75, 1)
        assert into.now() == (1.0, 3.0)
        into.fmu.freeFMUState(restored)
    a.fmu.freeFMUState(state)


def test_bytes_that_are_no_state_and_pointers_never_handed_out_are_refused_by_name(toy):
    a = toy()
    a.run(0.0, 1)
    status, said = a.raw("fmi3DeserializeFMUState", ctypes.create_string_buffer(7), ctypes.c_size_t(7), ctypes.byref(fmi3FMUState()))
    assert status == ERROR and said == ["fmi3DeserializeFMUState: 7 bytes are not a serialized state of this FMU"]
    fresh = fmi3FMUState()
    status, said = a.raw("fmi3DeserializeFMUState", ctypes.create_string_buffer(b"{}" + bytes(8)), ctypes.c_size_t(10), ctypes.byref(fresh))
    assert status == ERROR and said and fresh.value is None  # the slave refused them: no state made
    stranger = ctypes.create_string_buffer(64)
    foreign = ctypes.c_void_p(ctypes.addressof(stranger))
    for call, args in (("fmi3SetFMUState", (foreign,)), ("fmi3SerializedFMUStateSize", (foreign, ctypes.byref(ctypes.c_size_t()))),
                       ("fmi3SerializeFMUState", (foreign, stranger, ctypes.c_size_t(64))),
                       ("fmi3FreeFMUState", (ctypes.byref(foreign),)), ("fmi3GetFMUState", (ctypes.byref(foreign),)),
                       ("fmi3DeserializeFMUState", (stranger, ctypes.c_size_t(64), ctypes.byref(foreign)))):
        status, said = a.raw(call, *args)
        assert status == ERROR and said == [f"{call}: the FMU state given is not one this FMU handed out (or it was freed)"], call
    for call, args in (("fmi3GetFMUState", (None,)), ("fmi3DeserializeFMUState", (stranger, ctypes.c_size_t(64), None))):
        status, said = a.raw(call, *args)
        assert status == ERROR and said == [f"{call}: no place for the state given"], call


def test_freeing_takes_the_variables_address_or_the_state_itself_and_a_freed_state_is_gone(toy):
    a = toy()
    a.run(0.0, 1)
    assert a.raw("fmi3FreeFMUState", None) == (OK, [])
    empty = fmi3FMUState()
    assert a.raw("fmi3FreeFMUState", ctypes.byref(empty)) == (OK, [])
    state = a.fmu.getFMUState()
    kept = ctypes.c_void_p(state.value)
    before = len(a.log)
    assert a.raw("fmi3FreeFMUState", kept) == (OK, [])  # the state itself, as fmusim 0.0.39 gives it
    assert a.log[before:] == [(OK, "fmi3FreeFMUState was given the FMU state itself, not the address of the variable holding it; the "
                                   "state is freed, the variable still points to it")]  # a note: fmusim stops at a warning
    status, said = a.raw("fmi3SetFMUState", kept)
    assert status == ERROR and said == ["fmi3SetFMUState: the FMU state given is not one this FMU handed out (or it was freed)"]
    quiet = toy("quiet", logging_on=False)
    other = quiet.fmu.getFMUState()
    before = len(quiet.log)
    assert quiet.raw("fmi3FreeFMUState", ctypes.c_void_p(other.value)) == (OK, []) and quiet.log[before:] == []


def test_a_state_fmpy_cannot_restore_raises_and_the_instance_goes_on(toy):
    a = toy()
    a.run(0.0, 2)
    with pytest.raises(FMICallException):
        a.fmu.deserializeFMUState(b"not json" + bytes(8))
    a.run(0.5, 1)
    assert a.now() == (0.75, 2.5)


def test_a_step_that_goes_on_after_a_refused_one_is_restored_does_not_ask_to_end(toy_fmus3):
    """terminateSimulation tells of the step just made: Faulty refuses its step at t = 0.2
    (fmi3Discard, the end asked for); restored to t = 0.1, the step before the fault is fmi3OK
    and asks for no end."""
    path = toy_fmus3["Faulty"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Faulty", instanceName="f")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setInt32([vr["mode"]], [3])
    fmu.setFloat64([vr["fault_time"]], [0.2])
    fmu.exitInitializationMode()
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()

    def step(t, h):
        status = fmu.fmi3DoStep(fmu.component, t, h, True, *map(ctypes.byref, flags), ctypes.byref(last))
        return status, flags[1].value, last.value

    assert step(0.0, 0.1) == (OK, False, 0.1)
    state = fmu.getFMUState()
    assert step(0.1, 0.1) == (OK, False, pytest.approx(0.2))
    try:
        refused = step(0.2, 0.1)
    except FMICallException as exc:
        refused = (exc.status, flags[1].value, last.value)
    assert refused == (2, True, pytest.approx(0.2))
    fmu.setFMUState(state)
    assert step(0.1, 0.05) == (OK, False, pytest.approx(0.15))
    fmu.freeFMUState(state)
    fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_refused_after_a_restore_says_the_restored_time_as_the_last_successful_one(toy_fmus, toy_fmus3, version):
    """A master that retries: Faulty (mode 8) takes steps of 0.05 s and refuses longer ones. Saved
    at 0.05, stepped on to 0.1, restored to 0.05, a step of 0.1 is refused: the last successful time
    is 0.05, where the restored state stands (fmi2LastSuccessfulTime; FMI 3.0's lastSuccessfulTime
    and its time), not the 0.1 of the step taken before the restore."""
    from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime

    path = (toy_fmus if version == 2 else toy_fmus3)["Faulty"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = (FMU2Slave if version == 2 else FMU3Slave)(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Faulty",
                                                      instanceName="f")
    fmu.instantiate()
    if version == 2:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setInteger([vr["mode"]], [8])
    else:
        fmu.enterInitializationMode(startTime=0.0)
        fmu.setInt32([vr["mode"]], [8])
    fmu.setReal([vr["fault_time"]], [0.05]) if version == 2 else fmu.setFloat64([vr["fault_time"]], [0.05])
    fmu.exitInitializationMode()
    flags, last = [ctypes.c_bool() for _ in range(3)], ctypes.c_double()

    def step(t, h):
        if version == 2:
            return fmu.fmi2DoStep(fmu.component, t, h, True)
        return fmu.fmi3DoStep(fmu.component, t, h, True, *map(ctypes.byref, flags), ctypes.byref(last))

    assert step(0.0, 0.05) == OK
    state = fmu.getFMUstate() if version == 2 else fmu.getFMUState()
    assert step(0.05, 0.05) == OK
    fmu.setFMUstate(state) if version == 2 else fmu.setFMUState(state)
    try:
        refused = step(0.05, 0.1)
    except FMICallException as exc:
        refused = exc.status
    assert refused == 2
    if version == 2:
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.05)
        fmu.freeFMUstate(state)
    else:
        assert flags[1].value and last.value == pytest.approx(0.05)
        assert fmu.getFloat64([TIME_VALUE_REFERENCE])[0] == pytest.approx(0.05)
        fmu.freeFMUState(state)
    fmu.freeInstance()
