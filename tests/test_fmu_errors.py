"""Bad input inside the FMUs: fmi2Error from the very call, a log message naming the variable,
the value and the rule, an instance that refuses to step until it is reset or restored, and a
host that survives (no exception ever reaches pythonfmu's binary; see fmu_glue/slave.py)."""
import ctypes
import math

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

CASES = [
    ("TwoLinkArm", {"m1": -1.0}, "m1", "-1.0", "> 0"),
    ("TwoLinkArm", {"l2": 0.0}, "l2", "0.0", "> 0"),
    ("TwoLinkArm", {"substeps": 0}, "substeps", "0", "integer in [1, 10000]"),
    ("TwoLinkArm", {"substeps": 10001}, "substeps", "10001", "integer in [1, 10000]"),
    ("TwoLinkArm", {"J1": math.inf}, "J1", "inf", "finite"),
    ("TwoLinkArm", {"q0[2]": math.nan}, "q0[2]", "nan", "finite"),
    ("APIDSMController", {"zeta": 0.0}, "zeta", "0.0", "> 0"),
    ("APIDSMController", {"zeta": -0.2}, "zeta", "-0.2", "> 0"),
    ("APIDSMController", {"nominal.m2": -1.2}, "nominal.m2", "-1.2", "> 0"),
    ("APIDSMController", {"k1[2]": math.nan}, "k1[2]", "nan", "finite"),
    ("ITSMController", {"d": 1.0}, "d", "1.0", "(0, 1)"),
    ("ANFTSMController", {"beta": 3.0}, "beta", "3.0", "(1, 2)"),
    ("ANFTSMController", {"tau_max": 0.0}, "tau_max", "0.0", "> 0"),
]
GOOD = {"m1": 0.5, "l2": 1.0, "substeps": 2, "J1": 5.0 / 12.0, "q0[2]": 1.5, "zeta": 0.2, "nominal.m2": 1.2,
        "k1[2]": 5.0, "d": 0.5, "beta": 1.5, "tau_max": 150.0}


@pytest.mark.parametrize("logging_on", [True, False])
@pytest.mark.parametrize("name, values, variable, shown, rule", CASES)
def test_parameter_out_of_domain_is_fmi2Error_with_a_message(fmus, name, values, variable, shown, rule, logging_on, new_instance):
    inst = new_instance(fmus[name], "bad", logging_on)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(values)
    with pytest.raises(FMICallException) as info:
        inst.fmu.exitInitializationMode()
    assert info.value.status == fmi2Error
    errors = [m for s, m in inst.log if s >= fmi2Error]
    assert len(errors) == 1, inst.log  # our message, without pythonfmu's contentless fatal echo
    assert f"parameter {variable} = {shown}" in errors[0] and rule in errors[0] and "bad" in errors[0], errors
    with pytest.raises(FMICallException) as info:
        inst.fmu.doStep(0.0, 1e-3)
    assert info.value.status == fmi2Error
    assert "step refused" in inst.log[-1][1] and f"parameter {variable} = {shown}" in inst.log[-1][1]
    inst.fmu.reset()  # back to a fresh instance, which initializes and steps
    inst.initialize()
    inst.fmu.doStep(0.0, 1e-3)
    inst.free()


@pytest.mark.parametrize("name, inputs", [("TwoLinkArm", ["tau[1]", "tau[2]"]), ("APIDSMController", ["q[1]", "q[2]", "qdot[1]", "qdot[2]"])])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_refused_by_the_set_call_and_a_saved_state_recovers(fmus, name, inputs, bad, new_instance):
    inst = new_instance(fmus[name], "host").initialize()
    good = [10.0, 5.0] if name == "TwoLinkArm" else [0.5, 1.5, 0.0, 0.0]
    inst.set_reals(inputs, good)
    inst.fmu.doStep(0.0, 1e-3)
    outputs = [v.name for v in inst.md.modelVariables if v.causality == "output"]
    before = inst.get(outputs)
    saved = inst.fmu.getFMUstate()
    with pytest.raises(FMICallException) as info:
        inst.set_reals(inputs[1:2], [bad])
    assert info.value.status == fmi2Error
    message = [m for s, m in inst.log if s == fmi2Error][-1]
    assert f"input {inputs[1]} = {bad!r}" in message and "finite" in message and "host" in message
    assert inst.get(outputs) == before  # the refused value changed nothing
    with pytest.raises(FMICallException):
        inst.fmu.doStep(1e-3, 1e-3)  # in error: refused
    inst.fmu.setFMUstate(saved)  # the standard's way back
    inst.fmu.doStep(1e-3, 1e-3)
    assert all(math.isfinite(v) for v in inst.get(outputs))
    inst.fmu.freeFMUstate(saved)
    inst.free()


def test_an_exception_that_escapes_the_slave_is_fmi2Error_with_its_traceback_and_the_instance_stays_in_error(toy_fmus, new_instance):
    """A slave that raises past our guard (as anyone's pythonfmu slave may) gets fmi2Error, not
    pythonfmu's fmi2Fatal: the log names the call and the exception and holds its traceback as
    Python prints it.  The instance is then in error (the standard's state machine): a call that
    would go on simulating is refused, naming the first error, while the values can be read;
    restoring a state saved before the error, or fmi2Reset, takes it out of error."""
    from fmpy.fmi2 import fmi2FMUstate

    inst = new_instance(toy_fmus["Faulty"], "bug").initialize({"mode": 1, "fault_time": 0.2})
    inst.fmu.doStep(0.0, 0.1)
    inst.fmu.doStep(0.1, 0.1)
    before = fmi2FMUstate()
    assert inst.fmu.fmi2GetFMUstate(inst.fmu.component, ctypes.byref(before)) == 0
    with pytest.raises(FMICallException) as info:
        inst.fmu.doStep(0.2, 0.1)
    assert info.value.status == fmi2Error
    errors = [m for s, m in inst.log if s == fmi2Error]
    first = "fmi2DoStep: the slave raised RuntimeError: unannounced"
    assert len(errors) == 1 and errors[0].startswith(first + "\nTraceback (most recent call last):\n"), errors
    assert 'in do_step\n    raise RuntimeError("unannounced")\nRuntimeError: unannounced' in errors[0], errors[0]
    refusal = (f"refused: the instance is in error since {first} (call fmi2Reset, or fmi2SetFMUstate with a state saved "
               "before the error)")
    for call, name in [(lambda: inst.fmu.doStep(0.2, 0.1), "fmi2DoStep"), (lambda: inst.set({"u": 1.0}), "fmi2SetReal"),
                       (lambda: inst.set({"mode": 0}), "fmi2SetInteger"), (inst.fmu.terminate, "fmi2Terminate"),
                       (lambda: inst.fmu.getFMUstate(), "fmi2GetFMUstate")]:
        with pytest.raises(FMICallException) as info:
            call()
        assert info.value.status == fmi2Error and inst.log[-1] == (fmi2Error, f"{name} {refusal}"), inst.log[-1]
    assert inst.get(["y"]) == [pytest.approx(0.2)]  # the values can still be read
    assert inst.fmu.fmi2SetFMUstate(inst.fmu.component, before) == 0  # back before the error: out of it
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.2, 0.1)  # the same fault again, raised anew, not refused
    assert inst.log[-1][1].startswith(first)
    inst.fmu.fmi2FreeFMUstate(inst.fmu.component, ctypes.byref(before))
    inst.fmu.reset()
    inst.initialize({"mode": 0})
    inst.fmu.doStep(0.0, 0.5)
    assert inst.get(["y"]) == [pytest.approx(0.5)]
    inst.fmu.terminate()


@pytest.mark.parametrize("call", ["unknown value reference", "Real getter on an Integer"])
def test_a_bad_call_by_the_host_is_fmi2Error_not_a_crash(fmus, call, new_instance):
    """pythonfmu raises inside its own get_real for these; our guard reports them instead."""
    inst = new_instance(fmus["TwoLinkArm"], "arm").initialize()
    vr = 10_000 if call == "unknown value reference" else inst.vr["substeps"]
    with pytest.raises(FMICallException) as info:
        inst.fmu.getReal([vr])
    assert info.value.status == fmi2Error
    assert any("internal error in fmi2GetReal" in m for s, m in inst.log if s == fmi2Error), inst.log
    inst.free()


def test_an_announced_error_in_do_step_is_fmi2Error(toy_fmus, new_instance):
    inst = new_instance(toy_fmus["Faulty"], "toy").initialize({"mode": 5, "fault_time": 1e-3})
    inst.fmu.doStep(0.0, 1e-3)  # before the fault time: fine
    with pytest.raises(FMICallException) as info:
        inst.fmu.doStep(1e-3, 1e-3)
    assert info.value.status == fmi2Error
    assert [m for s, m in inst.log if s >= fmi2Error] == ["toy: at t = 0.001 s: announced error"]
    inst.free()


@pytest.mark.parametrize("start, fault_time, steps", [(2.5, 2.5, 0), (2.5, 2.6, 1), (0.0, 0.3, 3)])
def test_after_a_discarded_step_the_last_successful_time_is_the_end_of_the_last_accepted_one(toy_fmus, new_instance, start,
                                                                                               fault_time, steps):
    """fmi2GetRealStatus(fmi2LastSuccessfulTime) and fmi2GetBooleanStatus(fmi2Terminated) after a
    step the slave refused: the end of the last step it accepted, or the start time when it
    accepted none; the other status kinds are fmi2Discard, as the standard allows."""
    from fmpy.fmi2 import fmi2Discard, fmi2LastSuccessfulTime, fmi2Terminated

    inst = new_instance(toy_fmus["Faulty"], "toy")
    inst.fmu.setupExperiment(startTime=start)
    inst.fmu.enterInitializationMode()
    inst.set({"mode": 3, "fault_time": fault_time})
    inst.fmu.exitInitializationMode()
    for k in range(steps):
        inst.fmu.doStep(start + k * 0.1, 0.1)
    assert not inst.fmu.getBooleanStatus(fmi2Terminated)
    with pytest.raises(FMICallException) as info:
        inst.fmu.doStep(start + steps * 0.1, 0.1)
    assert info.value.status == fmi2Discard
    assert inst.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(start + steps * 0.1, abs=1e-12)
    assert inst.fmu.getBooleanStatus(fmi2Terminated)
    inst.free()


def test_a_percent_sign_in_a_message_reaches_the_host_escaped_as_a_printf_format(fmus, new_instance):
    """The standard's logger message is a printf format; the shim escapes '%' so a formatting
    host prints it as written (FMPy shows the format as it is, hence '%%' here)."""
    inst = new_instance(fmus["TwoLinkArm"], "100%")
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set({"m1": -1.0})
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    assert any(m.startswith("100%%: parameter m1") for s, m in inst.log if s == fmi2Error), inst.log


def test_on_pythonfmus_library_the_error_is_logged_and_the_next_step_is_refused(fmus, tmp_path, new_instance):
    """On pythonfmu's own library (a plain pythonfmu build), the failing call is reported as
    fmi2OK; the error is still logged and the instance refuses to step."""
    from fmi_helpers import on_pythonfmus_library
    from fmpy.fmi2 import fmi2Discard

    inst = new_instance(on_pythonfmus_library(fmus["TwoLinkArm"], tmp_path), "bare")
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set({"m2": -2.0})
    inst.fmu.exitInitializationMode()  # no exception: fmi2OK
    assert any("parameter m2 = -2.0" in m for s, m in inst.log if s == fmi2Error), inst.log
    with pytest.raises(FMICallException) as info:
        inst.fmu.doStep(0.0, 1e-3)
    assert info.value.status == fmi2Discard
    inst.free()


def test_an_installation_without_its_prebuilt_library_builds_no_fmu_and_names_the_file(tmp_path, monkeypatch):
    """No silent fallback to pythonfmu's library: the build refuses, naming what is missing."""
    from cosim.master.errors import UsageError
    from cosim.toolchain import shim
    from cosim.toolchain.build import build_all

    monkeypatch.setattr(shim, "PREBUILT", tmp_path / "lib")
    with pytest.raises(UsageError, match=r"this installation lacks its prebuilt library .*/lib/x86_64-linux/front2.so: reinstall"):
        build_all(tmp_path / "out", names=("TwoLinkArm",), arch="x86_64")
    assert not list((tmp_path / "out").glob("*.fmu"))



def test_what_our_fmus_do_not_offer_is_fmi2error_with_its_name(fmus, new_instance):
    """Directional derivatives and input derivatives are not offered (the description says so):
    a host that calls them anyway gets fmi2Error and a message naming the function."""
    import ctypes

    inst = new_instance(fmus["TwoLinkArm"], "asks").initialize()
    try:
        inst.log.clear()
        vr, order, value = (ctypes.c_uint * 1)(0), (ctypes.c_int * 1)(1), (ctypes.c_double * 1)()
        assert inst.fmu.dll.fmi2SetRealInputDerivatives(inst.fmu.component, vr, 1, order, value) == 3
        assert inst.fmu.dll.fmi2GetRealOutputDerivatives(inst.fmu.component, vr, 1, order, value) == 3
        said = [m for s, m in inst.log if s == 3]
        assert said == ["fmi2SetRealInputDerivatives is not supported by this FMU", "fmi2GetRealOutputDerivatives is not supported by this FMU"]
    finally:
        inst.free()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("damage", ["not a library", "without the functions"])
def test_a_damaged_slave_library_is_a_null_instance_and_a_fatal_message_naming_the_file(toy_fmus, toy_fmus3, tmp_path, damage,
                                                                                         version):
    """The front loads the slave library beside it at the first instantiation: a file that is no
    library, or one without a function the front binds, gives NULL and a fmi2Fatal / fmi3Fatal
    message that names the file or the function; the host goes on (a second attempt says the same)."""
    import ctypes
    import platform
    import subprocess
    from pathlib import Path

    from fmi_helpers import callbacks_saying
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    if platform.system() != "Linux":
        pytest.skip("the damaged library is made for Linux")
    fmu_path = (toy_fmus if version == 2 else toy_fmus3)["Gain"]
    folder = Path(extract(str(fmu_path), str(tmp_path / "Gain")))
    inner = next(folder.glob(f"binaries/{'linux64' if version == 2 else 'x86_64-linux'}/Gain.python.so"))
    if damage == "not a library":
        inner.write_bytes(b"\x7fELF but not really")
        expected = f"cannot load {inner}: "
    else:
        source = tmp_path / "empty.c"
        source.write_text("int slave_get_real(void) { return 0; }\n")
        from cosim.toolchain.prebuilt import zig  # the pinned compiler the libraries are built with

        subprocess.run([*zig(), "cc", "-target", "x86_64-linux-gnu", "-shared", "-o", str(inner), str(source)], check=True,
                       capture_output=True)
        expected = "the slave library lacks slave_instantiate"  # the first the front binds
    md = read_model_description(str(fmu_path))
    for _attempt in range(2):
        said = []
        if version == 2:
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="Gain", instanceName="g")
            fmu.component = fmu.fmi2Instantiate(b"g", 1, md.guid.encode(), (folder / "resources").as_uri().encode(),
                                                ctypes.byref(callbacks_saying(said)), False, True)
            assert fmu.component is None
        else:
            fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="Gain", instanceName="g")
            with pytest.raises(Exception, match="Failed to instantiate"):
                fmu.instantiate(logMessage=lambda env, status, category, message: said.append((status, message.decode())))
        assert [s for s, m in said if expected in m] == [4], said  # fmi2Fatal, fmi3Fatal


def test_a_state_given_to_fmi2freefmustate_itself_is_freed_with_a_note_and_then_refused(toy_fmus, new_instance):
    """fmusim 0.0.39 gives fmi2FreeFMUstate the state, not the variable's address: it is freed with
    an fmi2OK note (fmusim stops at a warning), and a restore of it is then refused by name (the
    slave library's registry of the states it handed out, python_slave_states.inc)."""
    from fmpy.fmi2 import fmi2FMUstate

    inst = new_instance(toy_fmus["Integrator"], "i").initialize()
    state = fmi2FMUstate()
    assert inst.fmu.fmi2GetFMUstate(inst.fmu.component, ctypes.byref(state)) == 0
    before = len(inst.log)
    free = inst.fmu.dll._FuncPtr(("fmi2FreeFMUstate", inst.fmu.dll))  # without FMPy's prototype
    assert free(ctypes.c_void_p(inst.fmu.component), ctypes.c_void_p(state.value)) == 0
    assert inst.log[before:] == [(0, "fmi2FreeFMUstate was given the FMU state itself, not the address of the variable holding it; "
                                     "the state is freed, the variable still points to it")]
    assert free(ctypes.c_void_p(inst.fmu.component), None) == 0  # no variable at all: nothing to free, fmi2OK
    restore = inst.fmu.dll._FuncPtr(("fmi2SetFMUstate", inst.fmu.dll))
    assert restore(ctypes.c_void_p(inst.fmu.component), ctypes.c_void_p(state.value)) == fmi2Error
    assert inst.log[-1] == (fmi2Error, "fmi2SetFMUstate: the FMU state given is not one this FMU handed out (or it was freed)")
