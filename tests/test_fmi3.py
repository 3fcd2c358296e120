"""Our four FMUs in FMI 3.0 (cosim build --fmi-version 3): the same model code as the FMI 2.0 ones,
so the same description in FMI 3.0's words and the same numbers to the bit, in FMPy alone, in a
hand-written FMPy loop, in our master (2.0 and 3.0 mixed too); states saved, serialized and
restored exactly; hostile input refused with fmi3Error and a message, never a crash."""
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from cosim.master import Master
from cosim.master.errors import FMUError
from cosim.master.system import Connection, System
from cosim.paper.system import paper_system
from cosim.toolchain.fmi3 import TIME_VALUE_REFERENCE

NAMES = ("TwoLinkArm", "APIDSMController", "ITSMController", "ANFTSMController")
LAWS = {"apidsm": "APIDSMController", "itsm": "ITSMController", "anftsm": "ANFTSMController"}
TYPE_IN_3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


class Instance3:
    """One FMI 3.0 instance through FMPy alone, with its log."""

    def __init__(self, fmu, name="instance"):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[tuple[int, str]] = []
        self.unzip = extract(str(fmu))
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzip, modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: self.log.append((status, message.decode())))

    def initialize(self, parameters=None):
        self.fmu.enterInitializationMode(startTime=0.0)
        for name, value in (parameters or {}).items():
            self.fmu.setFloat64([self.vr[name]], [value])
        self.fmu.exitInitializationMode()
        return self

    def get(self, names):
        return self.fmu.getFloat64([self.vr[n] for n in names])

    def set(self, names, values):
        self.fmu.setFloat64([self.vr[n] for n in names], list(values))

    def free(self):
        self.fmu.freeInstance()


@pytest.fixture
def instance3():
    made = []

    def make(fmu, name="instance"):
        made.append(Instance3(fmu, name))
        return made[-1]

    yield make
    for inst in made:
        inst.free()


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validates_each_fmi3_fmu_and_finds_nothing(fmus3, name):
    from cosim.master.validate import problems

    assert validate_fmu(str(fmus3[name])) == []
    assert problems(fmus3[name]) == ([], [])  # ours: instantiation, steps, a state restored and a serialized one


@pytest.mark.parametrize("name", NAMES)
def test_the_fmi3_description_says_what_the_fmi2_one_says(fmus, fmus3, name):
    two, three = read_model_description(str(fmus[name])), read_model_description(str(fmus3[name]))
    assert three.fmiVersion == "3.0" and two.fmiVersion == "2.0"
    by_name = {v.name: v for v in three.modelVariables}
    assert set(by_name) == {v.name for v in two.modelVariables} | {"time"}
    assert by_name["time"].causality == "independent" and by_name["time"].valueReference == TIME_VALUE_REFERENCE
    for v in two.modelVariables:
        w = by_name[v.name]
        assert w.type == TYPE_IN_3[v.type], v.name
        for field in ("valueReference", "causality", "variability", "initial", "unit", "description", "min", "max"):
            assert getattr(w, field) == getattr(v, field), (v.name, field)
        assert (w.start is None) == (v.start is None), v.name
        if v.start is not None:  # the same value, each in its standard's spelling
            parse = {"Real": float, "Integer": int, "Boolean": lambda s: s in ("true", "1"), "String": str}[v.type]
            assert parse(str(w.start)) == parse(str(v.start)), v.name
    assert shape(three.outputs) == shape(two.outputs)
    assert shape(three.initialUnknowns) == shape(two.initialUnknowns)
    assert (three.defaultExperiment.startTime, three.defaultExperiment.stopTime, three.defaultExperiment.stepSize) == \
        (two.defaultExperiment.startTime, two.defaultExperiment.stopTime, two.defaultExperiment.stepSize)
    cs = three.coSimulation
    assert cs.modelIdentifier == name and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate


def shape(unknowns):
    return {u.variable.name: None if u.dependencies is None else sorted(d.name for d in u.dependencies) for u in unknowns}


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_simulates_each_fmi3_fmu_alone_as_its_fmi2_twin_to_the_bit(fmus, fmus3, name):
    kwargs = {"stop_time": 2.2, "step_size": 1e-3, "output_interval": 1e-3}
    two, three = simulate_fmu(str(fmus[name]), **kwargs), simulate_fmu(str(fmus3[name]), **kwargs)
    assert two.dtype.names == three.dtype.names and len(two) == 2201
    for column in two.dtype.names:
        assert np.array_equal(two[column], three[column]), column


def closed_loop(fmus_of, law, algorithm="ordered-jacobi"):
    """Rows of the paper's loop whose plant and controller come from ``fmus_of`` = (plant's, controller's)."""
    plant, controller = fmus_of
    system = System(components={"plant": str(plant["TwoLinkArm"]), "controller": str(controller[LAWS[law]])},
                    connections=paper_system(law, "/nowhere").connections, stop_time=2.2, step=1e-3)
    with Master(system, algorithm=algorithm) as master:
        result = master.run()
    return result.columns, np.array(result.rows)


@pytest.mark.usefixtures("each_loop")
@pytest.mark.parametrize("algorithm", ["ordered-jacobi", "jacobi"])
@pytest.mark.parametrize("law", LAWS)
def test_the_closed_loop_of_fmi3_fmus_and_of_mixed_ones_equals_the_fmi2_loop_to_the_bit(fmus, fmus3, law, algorithm):
    columns, two = closed_loop((fmus, fmus), law, algorithm)
    for mix in ((fmus3, fmus3), (fmus3, fmus), (fmus, fmus3)):
        other_columns, rows = closed_loop(mix, law, algorithm)
        assert other_columns == columns
        assert np.array_equal(rows, two)


def test_a_hand_written_fmpy_loop_of_fmi3_fmus_equals_our_master(fmus, fmus3, instance3):
    """FMPy's FMU3Slave alone, the calls written out: outputs of the plant, the controller's
    inputs, its torque, the plant's, both steps."""
    columns, ours = closed_loop((fmus, fmus), "apidsm")
    plant, ctrl = instance3(fmus3["TwoLinkArm"], "plant").initialize(), instance3(fmus3["APIDSMController"], "controller").initialize()
    q, tau = ("q[1]", "q[2]", "qdot[1]", "qdot[2]"), ("tau[1]", "tau[2]")
    for k in range(2201):
        t = k * 1e-3
        ctrl.set(q, plant.get(q))
        plant.set(tau, ctrl.get(tau))
        assert plant.get(q) == [ours[k, columns.index(f"plant.{n}")] for n in q], t
        assert ctrl.get(tau) == [ours[k, columns.index(f"controller.{n}")] for n in tau], t
        if k < 2200:
            plant.fmu.doStep(t, 1e-3)
            ctrl.fmu.doStep(t, 1e-3)
    assert math.isclose(plant.fmu.getFloat64([TIME_VALUE_REFERENCE])[0], 2.2, abs_tol=1e-12)  # the independent variable


@pytest.mark.parametrize("name", ["TwoLinkArm", "APIDSMController"])
def test_a_serialized_state_restored_into_a_fresh_instance_continues_to_the_bit(fmus3, name, instance3):
    inputs = [v.name for v in read_model_description(str(fmus3[name])).modelVariables if v.causality == "input"]
    outputs = [v.name for v in read_model_description(str(fmus3[name])).modelVariables if v.causality == "output"]
    first = instance3(fmus3[name], "first").initialize()
    for k in range(300):
        first.set(inputs, [0.3 + 0.01 * i for i in range(len(inputs))])
        first.fmu.doStep(k * 1e-3, 1e-3)
    data = first.fmu.serializeFMUState(first.fmu.getFMUState())
    assert data.startswith(b'{"format":"apidsm-cosim FMU state"')
    second = instance3(fmus3[name], "second")
    second.fmu.enterInitializationMode(startTime=0.0)
    second.fmu.exitInitializationMode()
    second.fmu.setFMUState(second.fmu.deserializeFMUState(data))
    assert second.fmu.getFloat64([TIME_VALUE_REFERENCE]) == first.fmu.getFloat64([TIME_VALUE_REFERENCE])
    for k in range(300, 600):
        for inst in (first, second):
            inst.set(inputs, [0.2 - 0.01 * i for i in range(len(inputs))])
            inst.fmu.doStep(k * 1e-3, 1e-3)
        assert second.get(outputs) == first.get(outputs)


def errors_of(inst):
    return [m for s, m in inst.log if s == 3]


def test_a_bad_parameter_is_refused_with_fmi3error_and_its_rule(fmus3, instance3):
    inst = instance3(fmus3["TwoLinkArm"], name="arm_7")
    inst.fmu.enterInitializationMode(startTime=0.0)
    inst.fmu.setFloat64([inst.vr["m1"]], [-1.0])
    with pytest.raises(FMICallException) as info:
        inst.fmu.exitInitializationMode()
    assert info.value.status == 3
    assert any("m1" in m and "-1.0" in m and "> 0" in m for m in errors_of(inst)), inst.log
    assert all(m.startswith("arm_7: ") for m in errors_of(inst)), inst.log  # the slave knows the instance's name


def test_hostile_calls_are_refused_with_fmi3error_and_a_message(fmus3, instance3):
    import ctypes

    from fmpy.fmi3 import fmi3Float32, fmi3Float64, fmi3ValueReference

    inst = instance3(fmus3["APIDSMController"]).initialize()
    cases = []

    def refused(call, *args):
        before = len(inst.log)
        raw = inst.fmu.dll._FuncPtr((call, inst.fmu.dll))  # without FMPy's prototype: any argument goes
        status = raw(ctypes.c_void_p(inst.fmu.component), *args)
        cases.append((call, status, [m for s, m in inst.log[before:] if s == 3]))

    vr = (fmi3ValueReference * 1)(inst.vr["q[1]"])
    refused("fmi3SetFloat64", vr, ctypes.c_size_t(1), (fmi3Float64 * 1)(math.nan), ctypes.c_size_t(1))
    refused("fmi3SetFloat64", vr, ctypes.c_size_t(1), (fmi3Float64 * 2)(1.0, 2.0), ctypes.c_size_t(2))
    refused("fmi3GetFloat32", vr, ctypes.c_size_t(1), (fmi3Float32 * 1)(), ctypes.c_size_t(1))
    time_vr = (fmi3ValueReference * 1)(TIME_VALUE_REFERENCE)
    refused("fmi3SetFloat64", time_vr, ctypes.c_size_t(1), (fmi3Float64 * 1)(1.0), ctypes.c_size_t(1))
    garbage = ctypes.create_string_buffer(b"not a state at all" + bytes(8))
    state = ctypes.c_void_p()
    refused("fmi3DeserializeFMUState", garbage, ctypes.c_size_t(26), ctypes.byref(state))
    stranger = ctypes.c_void_p(ctypes.addressof(garbage))
    refused("fmi3SetFMUState", stranger)
    refused("fmi3EnterEventMode")
    refused("fmi3EnterConfigurationMode")
    expected = ["q[1] = nan", "every variable of this FMU is a scalar", "is not a Float32 variable", "is the independent variable",
                "not a serialized state of this FMU", "not one this FMU handed out",
                "made by fmi3InstantiateCoSimulation; model exchange calls need one made by fmi3InstantiateModelExchange",
                "is not supported by this FMU"]
    for (call, status, messages), words in zip(cases, expected):
        assert status == 3 and any(words in m for m in messages), (call, status, messages, words)
    with pytest.raises(FMICallException):  # refused input leaves the instance in error (as in FMI 2.0) ...
        inst.fmu.doStep(0.0, 1e-3)
    assert any("step refused, the instance is in error since: input q[1] = nan" in m for m in errors_of(inst))
    inst.fmu.reset()  # ... until fmi3Reset: the instance lives on
    inst.initialize()
    inst.fmu.doStep(0.0, 1e-3)
    assert all(math.isfinite(v) for v in inst.get(["tau[1]", "tau[2]"]))


def test_event_mode_is_refused_at_instantiation_with_a_message(fmus3):
    md = read_model_description(str(fmus3["TwoLinkArm"]))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus3["TwoLinkArm"])), modelIdentifier="TwoLinkArm", instanceName="x")
    said = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(eventModeUsed=True, logMessage=lambda env, status, category, message: said.append((status, message.decode())))
    assert said and said[0][0] == 4 and "no event mode" in said[0][1]


@pytest.mark.parametrize("folder", ["with space", "per%cent", "a%20b", "%41 and %"])
def test_an_fmu_unzipped_where_the_path_holds_spaces_and_percents_finds_its_resources(fmus3, tmp_path, folder):
    """fmi3InstantiateCoSimulation takes a native path; the front makes the file URI the slave
    library reads, escaping '%' and spaces, so that a folder named "a%20b" is not read as "a b"."""
    import zipfile

    where = tmp_path / folder / "TwoLinkArm"
    with zipfile.ZipFile(fmus3["TwoLinkArm"]) as archive:
        archive.extractall(where)
    md = read_model_description(str(fmus3["TwoLinkArm"]))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(where), modelIdentifier="TwoLinkArm", instanceName="x")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-3)
    assert all(math.isfinite(v) for v in fmu.getFloat64([v.valueReference for v in md.modelVariables if v.causality == "output"]))
    fmu.freeInstance()


@pytest.mark.parametrize("interface", ["ScheduledExecution"])
def test_scheduled_execution_is_refused_as_fatal_with_a_message(fmus3, interface):
    """Our FMUs offer no scheduled execution: instantiating them for it gives NULL and a fmi3Fatal
    message saying so (a host that tries is told why; model exchange: test_plant_model_exchange.py)."""
    import ctypes

    from fmpy.fmi3 import fmi3LogMessageCallback

    md = read_model_description(str(fmus3["TwoLinkArm"]))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus3["TwoLinkArm"])), modelIdentifier="TwoLinkArm", instanceName="x")
    said = []
    log = fmi3LogMessageCallback(lambda env, status, category, message: said.append((status, message.decode())))
    function = fmu.dll._FuncPtr((f"fmi3Instantiate{interface}", fmu.dll))  # without FMPy's prototype
    function.restype = ctypes.c_void_p
    tail = (None, None, None) if interface == "ScheduledExecution" else ()
    assert function(b"x", md.guid.encode(), b"/", False, True, None, log, *tail) is None
    assert said == [(4, "fmi3InstantiateScheduledExecution: this FMU offers no scheduled execution (co-simulation, and model exchange "
                         "where its model offers it)")]
    fmu.freeLibrary()


def test_an_instantiation_without_a_resource_path_is_refused_as_fatal_with_a_message(fmus3):
    import ctypes

    from fmpy.fmi3 import fmi3LogMessageCallback

    md = read_model_description(str(fmus3["TwoLinkArm"]))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus3["TwoLinkArm"])), modelIdentifier="TwoLinkArm", instanceName="x")
    said = []
    log = fmi3LogMessageCallback(lambda env, status, category, message: said.append((status, category.decode(), message.decode())))
    function = fmu.dll._FuncPtr(("fmi3InstantiateCoSimulation", fmu.dll))  # without FMPy's prototype
    function.restype = ctypes.c_void_p
    assert function(b"x", md.guid.encode(), None, False, True, False, False, None, 0, None, log, None) is None
    assert said == [(4, "logStatusFatal", "fmi3InstantiateCoSimulation: no resourcePath given; this FMU runs the Python model in "
                                          "its resources folder")]
    fmu.freeLibrary()


def faulty_system(toy_fmus3, mode):
    return System(components={"clock": str(toy_fmus3["Integrator"]), "bad": str(toy_fmus3["Faulty"])},
                  connections=[Connection("clock.y", "bad.u")], parameters={"bad.mode": mode, "bad.fault_time": 0.3},
                  stop_time=1.0, step=0.1)


@pytest.mark.usefixtures("each_loop")
@pytest.mark.parametrize("mode, function, status, words", [
    (1, "fmi3DoStep", "fmi3Error", "the slave raised RuntimeError: unannounced"),
    (2, "fmi3GetFloat64", "fmi3OK", "y = nan is not finite"),
    (5, "fmi3DoStep", "fmi3Error", "announced error"),
])
def test_a_fault_of_an_fmi3_fmu_is_named_as_for_fmi2_and_the_rows_are_kept(toy_fmus3, mode, function, status, words):
    with Master(faulty_system(toy_fmus3, mode)) as master:
        with pytest.raises(FMUError) as info:
            master.run()
    exc = info.value
    assert (exc.instance, exc.function, exc.status) == ("bad", function, status) and words in str(exc)
    assert math.isclose(exc.time, 0.3, abs_tol=1e-12)
    assert len(master.result.rows) == (3 if mode == 2 else 4)


@pytest.mark.usefixtures("each_loop")
def test_an_fmi3_step_refused_asking_to_terminate_ends_the_run_normally(toy_fmus3):
    with Master(faulty_system(toy_fmus3, 3)) as master:
        result = master.run()
    assert result.terminated and "'bad' asked to terminate at t = 0.3" in result.stopped
    assert [round(r[0], 12) for r in result.rows] == [0.0, 0.1, 0.2, 0.3]


@pytest.mark.parametrize("start, fault_time, steps", [(2.5, 2.5, 0), (2.5, 2.6, 1)])
def test_a_refused_fmi3_step_says_the_last_successful_time_and_asks_to_terminate(toy_fmus3, start, fault_time, steps):
    """fmi3DoStep refused by the slave: fmi3Discard, terminateSimulation, and lastSuccessfulTime
    the end of the last step accepted, or the start time (fmi3EnterInitializationMode's) when
    none was; the independent variable reads the same."""
    from ctypes import byref

    from fmpy.fmi3 import fmi3Boolean, fmi3Float64

    md = read_model_description(str(toy_fmus3["Faulty"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(toy_fmus3["Faulty"])), modelIdentifier="Faulty", instanceName="f")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=start)
    fmu.setInt32([vr["mode"]], [3])
    fmu.setFloat64([vr["fault_time"]], [fault_time])
    fmu.exitInitializationMode()
    time = [v.valueReference for v in md.modelVariables if v.causality == "independent"]
    assert fmu.getFloat64(time) == [start]  # the independent variable: the start time until a step ends
    flags, last = [fmi3Boolean(False) for _ in range(3)], fmi3Float64(-1.0)
    from fmpy.fmi1 import FMICallException

    for k in range(steps):
        fmu.fmi3DoStep(fmu.component, start + 0.1 * k, 0.1, fmi3Boolean(True), *(byref(f) for f in flags), byref(last))
    with pytest.raises(FMICallException) as info:  # FMPy raises after the call: its outputs are written
        fmu.fmi3DoStep(fmu.component, start + 0.1 * steps, 0.1, fmi3Boolean(True), *(byref(f) for f in flags), byref(last))
    assert info.value.status == 2 and flags[1].value  # fmi3Discard, terminateSimulation
    assert last.value == pytest.approx(start + 0.1 * steps, abs=1e-12)
    assert fmu.getFloat64(time) == [last.value]
    fmu.freeInstance()
