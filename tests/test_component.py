"""One FMU instance as the master sees it, in-process: what it learns from the model description,
how every kind of failure is named (instance, FMI function, time, status, the FMU's own words),
and what the standard still allows after each failure when the instance is freed."""
import pytest
from fmi_helpers import REFERENCE_FMUS, edited_fmu
from fmpy import read_model_description

from cosim.master.component import Component, Status
from cosim.master.errors import ConfigurationError, FMUError
from cosim.master.system import Connection


def test_variables_are_what_the_model_description_says(toy_fmus):
    comp = Component("g", toy_fmus["Gain"])
    try:
        md = read_model_description(str(toy_fmus["Gain"]))
        for v in md.modelVariables:
            got = comp.variable(v.name)
            assert (got.value_reference, got.type, got.causality, got.variability, got.unit, got.start) == \
                   (v.valueReference, v.type, v.causality, v.variability, v.unit, v.start)
        assert comp.variable("y").dependencies == ("u",) and comp.variable("k").dependencies is None
        assert [v.name for v in comp.inputs] == ["u"] and [v.name for v in comp.outputs] == ["y"]
    finally:
        comp.free()


def test_an_output_without_the_dependencies_attribute_depends_on_every_input(toy_fmus, tmp_path):
    fmu = edited_fmu(toy_fmus["Gain"], tmp_path / "Gain.fmu", lambda xml: xml.replace(b' dependencies="1"', b"").replace(b' dependencies="2"', b""))
    comp = Component("g", fmu)
    try:
        assert comp.variable("y").dependencies is None
    finally:
        comp.free()


@pytest.mark.parametrize("make, words", [
    (lambda fmu, tmp: tmp / "missing.fmu", "instance 'x': FMU '{path}' does not exist"),
    (lambda fmu, tmp: edited_fmu(fmu, tmp / "me.fmu", lambda xml: xml[:xml.index(b"<CoSimulation")] + xml[xml.index(b"/>", xml.index(b"<CoSimulation")) + 2:]
                              if b"<CoSimulation" in xml else xml), "has no co-simulation or model exchange interface (its interfaces: none)"),
    (lambda fmu, tmp: edited_fmu(fmu, tmp / "bad.fmu", lambda xml: xml.replace(b'fmiVersion="2.0"', b'fmiVersion="7.0"')),
     "instance 'x': cannot read FMU '{path}': "),
])
def test_an_fmu_that_cannot_be_used_is_named_with_why(toy_fmus, tmp_path, make, words):
    path = make(toy_fmus["Gain"], tmp_path)
    with pytest.raises(ConfigurationError) as info:
        Component("x", path)
    assert words.format(path=path) in str(info.value)


def test_a_misspelled_variable_gets_the_nearest_names(toy_fmus):
    comp = Component("g", toy_fmus["Gain"])
    try:
        with pytest.raises(ConfigurationError) as info:
            comp.variable("kk")
        assert str(info.value) == "instance 'g' has no variable 'kk'; did you mean 'k'?"
        with pytest.raises(ConfigurationError) as info:
            comp.variable("zzzz")
        assert str(info.value) == "instance 'g' has no variable 'zzzz'"
    finally:
        comp.free()


@pytest.mark.parametrize("model, name, hint", [
    ("TwoLinkArm", "M2", "; did you mean 'm2'?"),  # case alone
    ("APIDSMController", "ALPHA", "; did you mean 'alpha'?"),
    ("APIDSMController", "k3", "; did you mean its elements 'k3[1]', 'k3[2]' (each a variable of its own)?"),  # an FMI 2.0 array's base name
    ("APIDSMController", "K1", "; did you mean its elements 'k1[1]', 'k1[2]' (each a variable of its own)?"),  # both
    ("TwoLinkArm", "m22", "; did you mean 'm2'?"),
    ("TwoLinkArm", "nothing_like_it", ""),
])
def test_a_name_off_by_case_or_an_arrays_base_name_gets_the_right_names(fmus, model, name, hint):
    comp = Component("c", fmus[model])
    try:
        with pytest.raises(ConfigurationError) as info:
            comp.variable(name)
        assert str(info.value) == f"instance 'c' has no variable {name!r}{hint}"
    finally:
        comp.free()


def test_log_messages_are_kept_decoded_and_errors_counted(toy_fmus):
    comp = Component("g", toy_fmus["Gain"])
    try:
        for status, text in ((1, b"careful"), (3, b"first \xff error"), (0, b"fine"), (3, b"second\n  error"), (1, b"later warning")):
            comp._on_log(None, b"g", status, b"logStatusError", text)
        assert comp.log.errors == 2
        assert [(m.status, m.text) for m in comp.log.messages(0)][:3] == [(1, "careful"), (3, "first \ufffd error"), (0, "fine")]
        assert comp.log.last_problem() == "second\n  error"  # the last error, before any later warning
        comp._on_log3(None, 4, b"logStatusFatal", None)  # FMI 3.0's logger, a NULL message
        comp._on_log3(None, 0, None, b"fine")
        assert [(m.status, m.text, m.count) for m in comp.log.messages(0)] == [
            (1, "careful", 1), (3, "first \ufffd error", 1), (0, "fine", 2), (3, "second\n  error", 1), (1, "later warning", 1), (4, "", 1)]
        assert comp.log.errors == 3
    finally:
        comp.free()


def test_a_bad_status_is_named_and_the_worst_failure_is_remembered(toy_fmus):
    comp = Component("g", toy_fmus["Gain"])
    try:
        comp.time = 0.25
        comp._on_log(None, b"g", 3, b"", b"the reason")
        exc = comp.status_error("fmi2DoStep", 3)
        assert (exc.instance, exc.function, exc.time, exc.status, exc.detail) == ("g", "fmi2DoStep", 0.25, "fmi2Error", "the reason")
        assert comp.failed == Status.ERROR
        assert comp.status_error("fmi2GetReal", 4).status == "fmi2Fatal" and comp.failed == Status.FATAL
        comp.status_error("fmi2GetReal", 3)
        assert comp.failed == Status.FATAL  # an error after a fatal one changes nothing
        assert comp.status_error("fmi2DoStep", 2).status == "fmi2Discard" and comp.failed == Status.FATAL
        comp.failed = None
        comp.status_error("fmi2DoStep", 2)
        assert comp.failed is None  # a discard is no failure of the instance
    finally:
        comp.failed = None
        comp.free()


def test_each_fmi_call_failure_names_its_standard_function(toy_fmus):
    comp = Component("bad", toy_fmus["Faulty"])
    try:
        comp.instantiate(0.0, 1.0)
        comp.set_value("mode", 5)
        comp.call("exitInitializationMode")
        comp.time = 0.5
        with pytest.raises(FMUError) as info:
            comp.call("doStep", 0.5, 0.1, True)
        assert (info.value.function, info.value.status, info.value.time) == ("fmi2DoStep", "fmi2Error", 0.5)
        assert "announced error" in info.value.detail
    finally:
        comp.free()


def test_a_crash_in_a_call_is_fatal_and_nothing_more_is_called(toy_fmus, monkeypatch):
    comp = Component("g", toy_fmus["Gain"])
    comp.instantiate(0.0, 1.0)
    comp.time = 0.75
    monkeypatch.setattr(comp.fmu, "doStep", lambda *a: (_ for _ in ()).throw(OSError("exception: access violation")))
    with pytest.raises(FMUError) as info:
        comp.call("doStep", 0.0, 0.1, True)
    assert (info.value.instance, info.value.function, info.value.time, info.value.status, info.value.detail) == \
           ("g", "doStep", 0.75, "a crash", "exception: access violation")
    assert comp.failed == Status.FATAL
    called = []
    monkeypatch.setattr(comp.fmu, "terminate", lambda: called.append("terminate"))
    monkeypatch.setattr(comp.fmu, "freeInstance", lambda: called.append("free"))
    comp.free()
    assert called == []  # after fmi2Fatal the instance is gone: not even fmi2FreeInstance


def test_an_instance_that_is_not_created_is_named_with_the_reason(toy_fmus, monkeypatch):
    comp = Component("g", toy_fmus["Gain"])
    monkeypatch.setattr(comp.fmu, "instantiate", lambda **kw: (_ for _ in ()).throw(Exception("Failed to instantiate model")))
    try:
        with pytest.raises(FMUError) as info:
            comp.instantiate(2.0, 3.0)
        assert (info.value.instance, info.value.function, info.value.time, info.value.status, info.value.detail) == \
               ("g", "fmi2Instantiate", 2.0, "NULL", "Failed to instantiate model")
    finally:
        comp.free()


@pytest.mark.parametrize("failed, expected", [(None, ["terminate", "free"]), (Status.ERROR, ["free"]), (Status.FATAL, [])])
def test_free_does_what_the_standard_still_allows_once(toy_fmus, monkeypatch, failed, expected):
    comp = Component("g", toy_fmus["Gain"])
    told = []
    real = comp.fmu.setupExperiment
    monkeypatch.setattr(comp.fmu, "setupExperiment", lambda *a, **k: told.append(a) or real(*a, **k))
    comp.instantiate(0.5, 2.5)
    assert told == [(None, 0.5, 2.5)]  # tolerance not given, start and stop time
    if failed is not None:  # else as it comes: a fresh instance has not failed
        comp.failed = failed
    called = []
    real_terminate, real_free = comp.fmu.terminate, comp.fmu.freeInstance
    monkeypatch.setattr(comp.fmu, "terminate", lambda: called.append("terminate") or real_terminate())
    monkeypatch.setattr(comp.fmu, "freeInstance", lambda: called.append("free") or real_free())
    comp.free()
    comp.free()
    assert called == expected
    if failed == Status.FATAL:
        real_free()  # our toy is alive in fact: release it


def test_a_string_variable_is_set_as_a_string(tmp_path):
    if not REFERENCE_FMUS.is_dir():
        pytest.skip(f"the Reference FMUs are not at {REFERENCE_FMUS}")
    comp = Component("ft", REFERENCE_FMUS / "Feedthrough.fmu")
    try:
        comp.instantiate(0.0, 1.0)
        comp.set_value("String_input", "set by the test")
        vr = comp.variable("String_input").value_reference
        assert [s.decode() for s in comp.call("getString", [vr])] == ["set by the test"]
    finally:
        comp.free()


def test_discard_details_report_the_terminate_request_and_the_last_time(toy_fmus):
    comp = Component("bad", toy_fmus["Faulty"])
    try:
        comp.instantiate(0.0, 1.0)
        comp.set_value("mode", 3)
        comp.set_value("fault_time", 0.2)
        comp.call("exitInitializationMode")
        for k in range(2):
            comp.call("doStep", 0.1 * k, 0.1, True)
        with pytest.raises(FMUError):
            comp.call("doStep", 0.2, 0.1, True)
        terminate, last = comp.discard_details()
        assert terminate is True and last == pytest.approx(0.2)
    finally:
        comp.free()


@pytest.mark.parametrize("ref, parts", [("a.b", ("a", "b")), ("plant.q[1]", ("plant", "q[1]")), ("c.nominal.m1", ("c", "nominal.m1"))])
def test_a_reference_splits_at_its_first_dot(ref, parts):
    assert Connection.split(ref) == parts


@pytest.mark.parametrize("ref", ["ab", ".b", "a.", "."])
def test_a_reference_without_both_halves_is_refused(ref):
    with pytest.raises(Exception) as info:
        Connection.split(ref)
    assert str(info.value) == f"{ref!r} is not of the form instance.variable"


def test_the_nearest_names_are_at_most_three_closest_first():
    if not REFERENCE_FMUS.is_dir():
        pytest.skip(f"the Reference FMUs are not at {REFERENCE_FMUS}")
    comp = Component("ft", REFERENCE_FMUS / "Feedthrough.fmu")
    try:
        with pytest.raises(ConfigurationError) as info:
            comp.variable("Int32_outpt")
        assert str(info.value) == "instance 'ft' has no variable 'Int32_outpt'; did you mean 'Int32_output' or 'Int32_input'?"
        with pytest.raises(ConfigurationError) as info:
            comp.variable("Float64_output")  # six Float64_ names are near: three are offered
        assert str(info.value).count(" or ") == 2 and str(info.value).endswith("?")
    finally:
        comp.free()


def test_a_discard_without_a_terminate_request_is_reported_as_such(toy_fmus, monkeypatch):
    comp = Component("bad", toy_fmus["Faulty"])
    try:
        comp.instantiate(0.0, 1.0)
        comp.call("exitInitializationMode")
        monkeypatch.setattr(comp.fmu, "getBooleanStatus", lambda kind: False)
        monkeypatch.setattr(comp.fmu, "getRealStatus", lambda kind: 0.7)
        assert comp.discard_details() == (False, 0.7)
    finally:
        comp.free()
