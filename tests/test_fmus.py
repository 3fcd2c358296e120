"""The FMUs through fmpy only: the standard's rules, honest metadata (the parameters as
fmu_src/fields.py says them, the units of fmu_glue/units.py), equality with fmu_src (through the
controllers' glue, fmu_glue/controller.py), each FMU
carrying only the code its slave imports (cosim/toolchain/bundle.py)."""
import html
import math
import re
import resource
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from cosim.toolchain.catalog import CONTROLLER_FMUS, PLANT_FMU
from fmu_src.arm import Coefficients, gravity
from fmu_src.control import advance
from fmu_src.laws import LAWS, make_law
from fmu_src.plant import Plant, PlantParams
from fmu_src.trajectory import paper_reference

CONTROLLERS = list(CONTROLLER_FMUS.values())  # our FMUs by name (cosim/toolchain/catalog.py)
ALL = [PLANT_FMU, *CONTROLLERS]
LAW_OF = {law.fmu: law.key for law in LAWS.values()}
Q = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
TAU = ["tau[1]", "tau[2]"]


@pytest.mark.parametrize("name", ALL)
def test_fmpy_validate_finds_no_problem(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


PAPER_WORDS = {
    "TwoLinkArm": ["M(q)", "payload", "sin(200 pi t)", "tau_max"],
    "APIDSMController": ["asinh", "N(s, y)", "||s|| >= eps", "d_hat"],
    "ITSMController": ["beta = 2a / (a + 1)", "tau_eq", "(1 - d)"],
    "ANFTSMController": ["sig(edot, beta)", "xi", "a_hat'"],
}


@pytest.mark.parametrize("name", ALL)
def test_metadata_is_complete(fmus, name):
    md = read_model_description(str(fmus[name]))
    units = {u.name for u in md.unitDefinitions}
    assert units, "UnitDefinitions missing"
    for v in md.modelVariables:
        assert v.description, f"{v.name} has no description"
        if v.unit is not None:
            assert v.unit in units
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize)) == (0.0, 10.0, 1e-3)
    assert md.coSimulation.canGetAndSetFMUstate
    with zipfile.ZipFile(fmus[name]) as z:
        page = z.read("documentation/index.html").decode()
    for v in md.modelVariables:  # the page's row for each variable says what the model description says
        row = f"<tr><td>{html.escape(v.name)}</td><td>{v.causality}</td><td>{html.escape(v.unit or '')}</td>"
        assert row in page and f"<td>{html.escape(v.description)}</td></tr>" in page, v.name
    for words in PAPER_WORDS[name]:  # the equations, in the paper's notation (EQUATIONS.md)
        assert html.escape(words) in page, words


def test_plant_outputs_depend_on_no_input(fmus):
    md = read_model_description(str(fmus["TwoLinkArm"]))
    assert {u.variable.name for u in md.outputs} == set(Q)
    assert all(u.dependencies == [] for u in md.outputs)
    assert {v.unit for v in md.modelVariables if v.name in Q} == {"rad", "rad/s"}


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_torque_depends_on_its_inputs(fmus, name):
    md = read_model_description(str(fmus[name]))
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["tau[1]"] == deps["tau[2]"] == inputs
    assert {"q[1]", "qdot[2]", "q_ref[1]", "qddot_ref[2]"} <= inputs
    assert deps["e[1]"] == {"q[1]", "q_ref[1]"}
    for state in make_law(LAW_OF[name]).state_names:
        assert deps[state] == set()


@pytest.mark.parametrize("name", ALL)
def test_initial_unknowns_declare_their_true_dependencies(fmus, name):
    """Without the attribute FMI 2.0 reads "depends on every input": an initialization loop for
    any tool (OMSimulator reported one).  The plant starts from its q0, qdot0 parameters alone; a
    controller's outputs depend at initialization on what they depend on while running, and on
    parameters (the standard's knowns: inputs and variables with initial exact)."""
    md = read_model_description(str(fmus[name]))
    running = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    derivatives = {u.variable.name: {d.name for d in u.dependencies if d.causality == "input"} for u in md.derivatives}
    assert {u.variable.name for u in md.initialUnknowns} == set(running) | set(derivatives)  # the plant's derivatives too
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    for u in md.initialUnknowns:
        if u.variable.name in derivatives:  # the inputs it depends on while running, and every parameter (the states' starts)
            assert {d.name for d in u.dependencies} == derivatives[u.variable.name] | parameters, u.variable.name
            continue
        assert u.dependencies is not None, f"{u.variable.name}: no dependencies attribute"
        deps = {d.name for d in u.dependencies}
        inputs = {d.name for d in u.dependencies if d.causality == "input"}
        assert all(d.causality in ("input", "parameter") for d in u.dependencies), u.variable.name
        assert inputs == running[u.variable.name], u.variable.name
        if name == "TwoLinkArm":
            assert deps == {u.variable.name.replace("[", "0[")}  # q[1] <- q0[1], qdot[2] <- qdot0[2]


def held_torque(t):
    """Gravity compensation at the start pose plus small sines, in N m."""
    g = gravity(Coefficients.of(PlantParams().arm), (0.5, 1.5))
    return (g[0] + 3.0 * math.sin(2.0 * t), g[1] + 2.0 * math.cos(3.0 * t))


def test_plant_alone_in_simulate_fmu_equals_fmu_src(fmus):
    h, n = 1e-3, 2000
    times = np.arange(n + 1) * h
    signal = np.array([(t, *held_torque(t)) for t in times], dtype=[("time", float), ("tau[1]", float), ("tau[2]", float)])
    res = simulate_fmu(str(fmus["TwoLinkArm"]), stop_time=n * h, step_size=h, output_interval=h, input=signal, output=Q)
    plant = Plant(PlantParams())
    x = PlantParams().initial_state
    expected = [x]
    for k in range(n):
        x = plant.step(x, k * h, h, held_torque(k * h))
        expected.append(x)
    got = np.column_stack([res[name] for name in Q])
    np.testing.assert_allclose(res["time"], times, atol=1e-12)
    np.testing.assert_allclose(got, np.array(expected), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_alone_equals_fmu_src(fmus, name, new_instance):
    """Feed a measured signal, read tau at once (direct feedthrough), step, repeat."""
    law = make_law(LAW_OF[name])
    inst = new_instance(fmus[name]).initialize()
    z = law.initial_state()
    h = 1e-3
    for k in range(500):
        t = k * h
        ref = paper_reference(t)
        q = (ref.q[0] + 0.3 * math.exp(-5 * t), ref.q[1] - 0.2 * math.cos(7 * t))
        qdot = (ref.qdot[0] + 0.1 * math.sin(9 * t), ref.qdot[1])
        inst.set_reals(Q, q + qdot)
        out = law.evaluate(z, q, qdot, ref)
        got = inst.get(TAU + ["s[1]", "s[2]", "e[1]", "e[2]"] + list(law.state_names))
        assert got == pytest.approx(list(out.tau + out.s + out.e + z), rel=1e-12, abs=1e-12)
        inst.fmu.doStep(t, h)
        z = advance(z, out.rate, h)
    inst.free()


def test_controller_tracks_an_external_reference(fmus, new_instance):
    law = make_law("apidsm")
    inst = new_instance(fmus["APIDSMController"]).initialize({"external_reference": True})
    from fmu_src.trajectory import Reference
    ref = Reference(q=(0.3, -0.4), qdot=(0.1, 0.0), qddot=(0.0, 0.2))
    inst.set_reals(["q_ref[1]", "q_ref[2]", "qdot_ref[1]", "qdot_ref[2]", "qddot_ref[1]", "qddot_ref[2]"], ref.q + ref.qdot + ref.qddot)
    inst.set_reals(Q, (0.35, -0.38, 0.0, 0.05))
    out = law.evaluate(law.initial_state(), (0.35, -0.38), (0.0, 0.05), ref)
    assert inst.get(TAU) == pytest.approx(list(out.tau), rel=1e-12)
    inst.free()


def closed_loop(plant, ctrl, k0, n, h=1e-3):
    """n communication steps from t = k0 h; per step the plant outputs, torque and law states."""
    states = [v.name for v in ctrl.md.modelVariables if v.causality == "output" and v.name.startswith(("a_hat", "integral"))]
    rows = []
    for k in range(k0, k0 + n):
        y = plant.get(Q)
        ctrl.set_reals(Q, y)
        tau = ctrl.get(TAU)
        plant.set_reals(TAU, tau)
        rows.append(y + tau + ctrl.get(states))
        ctrl.fmu.doStep(k * h, h)
        plant.fmu.doStep(k * h, h)
    return rows + [plant.get(Q) + ctrl.get(states)]


@pytest.mark.parametrize("name", CONTROLLERS)
def test_state_restore_gives_bit_identical_steps(fmus, name, new_instance):
    plant = new_instance(fmus["TwoLinkArm"], "plant").initialize()
    ctrl = new_instance(fmus[name], "ctrl").initialize()
    closed_loop(plant, ctrl, 0, 1990)  # to just before the payload pick-up at 2 s
    saved = (plant.fmu.getFMUstate(), ctrl.fmu.getFMUstate())
    first = closed_loop(plant, ctrl, 1990, 30)
    plant.fmu.setFMUstate(saved[0])
    ctrl.fmu.setFMUstate(saved[1])
    second = closed_loop(plant, ctrl, 1990, 30)
    assert first == second
    assert first[0] != first[-1]
    plant.free()
    ctrl.free()


@pytest.mark.parametrize("name", ALL)
def test_the_saved_state_holds_every_variable_value(fmus, name, new_instance):
    """An input set after fmi2GetFMUstate is undone by fmi2SetFMUstate: every Real variable reads
    back as it was saved, outputs included (they depend on the inputs)."""
    inst = new_instance(fmus[name], "x").initialize()
    try:
        md = inst.md
        reals = [v.name for v in md.modelVariables if v.type == "Real"]
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        inst.set_reals(inputs, [0.25 + 0.01 * i for i in range(len(inputs))])
        inst.fmu.doStep(0.0, 1e-3)
        saved_values = inst.get(reals)
        state = inst.fmu.getFMUstate()
        inst.set_reals(inputs, [-0.5 - 0.02 * i for i in range(len(inputs))])
        assert inst.get(reals) != saved_values
        inst.fmu.setFMUstate(state)
        assert inst.get(reals) == saved_values
        inst.fmu.freeFMUstate(state)
    finally:
        inst.free()


@pytest.mark.parametrize("name", ALL)
def test_a_state_restored_into_an_instance_never_initialized_behaves_as_the_saved_one(fmus, name, new_instance):
    """Both slaves alike: the restored instance is out of initialization mode, as the saved one
    was (the plant used to show its q0 start values after such a restore)."""
    saved_from = new_instance(fmus[name], "a").initialize()
    fresh = new_instance(fmus[name], "b")
    try:
        reals = [v.name for v in saved_from.md.modelVariables if v.type == "Real"]
        inputs = [v.name for v in saved_from.md.modelVariables if v.causality == "input"]
        saved_from.set_reals(inputs, [0.3 + 0.01 * i for i in range(len(inputs))])
        for k in range(5):
            saved_from.fmu.doStep(k * 1e-3, 1e-3)
        state = saved_from.fmu.getFMUstate()
        fresh.fmu.setFMUstate(state)
        assert fresh.get(reals) == saved_from.get(reals)
        saved_from.fmu.doStep(5e-3, 1e-3)
        fresh.fmu.doStep(5e-3, 1e-3)
        assert fresh.get(reals) == saved_from.get(reals)
        saved_from.fmu.freeFMUstate(state)
    finally:
        saved_from.free()
        fresh.free()


@pytest.mark.parametrize("name", ["APIDSMController", "TwoLinkArm"])
def test_reset_returns_to_fresh_behaviour(fmus, name, new_instance):
    plant = new_instance(fmus["TwoLinkArm"], "plant").initialize()
    ctrl = new_instance(fmus["APIDSMController"], "ctrl").initialize({"k3[1]": 20.0})
    fresh = closed_loop(plant, ctrl, 0, 50)
    target = plant if name == "TwoLinkArm" else ctrl
    other = ctrl if target is plant else plant
    target.fmu.reset()
    target.fmu.setupExperiment(startTime=0.0)
    target.fmu.enterInitializationMode()
    if target is ctrl:
        target.set({"k3[1]": 20.0})
    target.fmu.exitInitializationMode()
    other.fmu.reset()
    other.initialize({"k3[1]": 20.0} if other is ctrl else {})
    assert closed_loop(plant, ctrl, 0, 50) == fresh
    plant.free()
    ctrl.free()


def test_two_instances_of_one_fmu_stay_independent(fmus, new_instance):
    a = new_instance(fmus["APIDSMController"], "a").initialize()
    b = new_instance(fmus["APIDSMController"], "b").initialize({"k1[1]": 20.0})
    solo = new_instance(fmus["APIDSMController"], "solo").initialize()
    for k in range(100):
        q = (0.2 + 1e-4 * k, 2.0, 0.0, 0.01)
        for inst in (a, b, solo):
            inst.set_reals(Q, q if inst is not b else (0.25, 1.95, 0.1, 0.0))
        assert a.get(TAU + ["a_hat[0]"]) == solo.get(TAU + ["a_hat[0]"])
        assert a.get(TAU) != b.get(TAU)
        for inst in (a, b, solo):
            inst.fmu.doStep(k * 1e-3, 1e-3)
    for inst in (a, b, solo):
        inst.free()


def _rss_mib():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def test_instantiate_and_free_fifty_times_keeps_memory_bounded(fmus, new_instance):
    def cycle(count):
        for _ in range(count):
            inst = new_instance(fmus["APIDSMController"]).initialize()
            inst.set_reals(Q, (0.5, 1.5, 0.0, 0.0))
            inst.get(TAU)
            inst.fmu.doStep(0.0, 1e-3)
            inst.fmu.terminate()
            inst.free()

    cycle(10)
    before = _rss_mib()
    cycle(50)
    growth = _rss_mib() - before
    assert growth < 20.0, f"RSS grew by {growth:.1f} MiB over 50 instantiate/free cycles"


def test_plant_matches_scipy_with_held_torque(fmus, new_instance):
    """DOP853 at rtol 1e-10, restarted every step with the same held torque (split at t_p)."""
    h, n = 1e-3, 5000
    plant = new_instance(fmus["TwoLinkArm"]).initialize()
    truth = Plant(PlantParams())
    x = np.array(PlantParams().initial_state)
    worst = 0.0
    for k in range(n):
        t = k * h
        tau = held_torque(t)
        plant.set_reals(TAU, tau)
        plant.fmu.doStep(t, h)
        x = solve_ivp(lambda s, y: truth.derivative(s, tuple(y), tau), (t, t + h), x, method="DOP853", rtol=1e-10, atol=1e-12).y[:, -1]
        worst = max(worst, np.abs(np.array(plant.get(["q[1]", "q[2]"])) - x[:2]).max())
    plant.free()
    assert worst < 1e-7


@pytest.mark.parametrize("name", ["TwoLinkArm", "APIDSMController", "ITSMController", "ANFTSMController"])
def test_start_values_in_the_model_description_are_exactly_the_fmus_defaults(fmus, name, new_instance):
    """A tool that applies the XML's start values (most do) must get the FMU's own defaults to
    the bit: pythonfmu alone writes 16 digits, so 5/3 came out as 1.666666666666667."""
    inst = new_instance(fmus[name], "starts")
    reals = [v for v in inst.md.modelVariables if v.type == "Real" and v.start is not None]
    values = inst.get([v.name for v in reals])
    assert [float(v.start) for v in reals] == values
    inst.free()


def test_outputs_can_be_read_in_initialization_mode_and_follow_the_parameters(fmus, new_instance):
    """libcosim reads outputs between fmi2EnterInitializationMode and fmi2ExitInitializationMode
    (the standard allows it for calculated outputs); they must reflect the parameters set so far."""
    import dataclasses

    from fmu_src.apidsm import APIDSM, APIDSMParams

    plant = new_instance(fmus["TwoLinkArm"], "p")
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.enterInitializationMode()
    plant.set({"q0[1]": 0.3, "qdot0[2]": -0.2})
    assert plant.get(["q[1]", "q[2]", "qdot[1]", "qdot[2]"]) == [0.3, 1.5, 0.0, -0.2]
    plant.free()
    ctl = new_instance(fmus["APIDSMController"], "c")
    ctl.fmu.setupExperiment(startTime=0.0)
    ctl.fmu.enterInitializationMode()
    ctl.set({"zeta": 0.35, "q[1]": 0.4})
    law = APIDSM(dataclasses.replace(APIDSMParams(), zeta=0.35))
    expected = law.evaluate(law.initial_state(), (0.4, 1.5), (0.0, 0.0), paper_reference(0.0))
    assert ctl.get(["tau[1]", "tau[2]", "s[1]", "a_hat[0]"]) == [*expected.tau, expected.s[0], law.initial_state()[2]]
    ctl.fmu.exitInitializationMode()
    ctl.free()


def _imported_names(source: bytes) -> set[str]:
    import ast

    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            found.add(node.module.split(".")[0])
    return found


def _carried_modules(fmu) -> dict[str, bytes]:
    """{module name within the FMU's bundle, e.g. "fmu_src.plant": source} of fmu_src and fmu_glue."""
    with zipfile.ZipFile(fmu) as z:
        entries = {n: z.read(n) for n in z.namelist() if n.endswith(".py") and "_lib/fmu_" in n}
    return {n.split("_lib/", 1)[1][:-3].replace("/", ".").removesuffix(".__init__"): data for n, data in entries.items()}


@pytest.mark.parametrize("name", ALL)
def test_each_fmu_carries_only_the_code_its_slave_imports(fmus, name, tmp_path):
    """No other law, no analysis module, nothing that imports NumPy; and exactly the modules of
    fmu_src and fmu_glue that the slave has imported once it was instantiated, initialized and
    stepped (in the bare interpreter, from the FMU's own resources)."""
    import subprocess
    import sys

    carried = _carried_modules(fmus[name])
    laws = {law.module for law in LAWS.values()}
    own = {law.module for law in LAWS.values() if law.fmu == name}
    assert not (laws - own) & set(carried), f"{name} carries another law"
    assert "fmu_src.laws" not in carried  # the record of every law: a controller needs its own only
    assert not [m for m, source in carried.items() if "numpy" in _imported_names(source)], "a carried module imports NumPy"
    with zipfile.ZipFile(fmus[name]) as z:
        z.extractall(tmp_path)
    module = (tmp_path / "resources" / "slavemodule.txt").read_text().strip()
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import importlib; m = importlib.import_module(sys.argv[2]); "
            "s = getattr(m, sys.argv[3])(instance_name='x'); s.setup_experiment(0.0, None, None); s.enter_initialization_mode(); "
            "s.exit_initialization_mode(); s.do_step(0.0, 1e-3); p = sys.argv[2] + '_lib.'; "
            "print(sorted(n[len(p):] for n in sys.modules if n.startswith(p)))")
    done = subprocess.run([sys.executable, "-I", "-S", "-c", code, str(tmp_path / "resources"), module, name], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    imported = {n for n in eval(done.stdout) if n.startswith(("fmu_src", "fmu_glue"))}
    assert imported == set(carried)


@pytest.mark.parametrize("form", ["file:///", "file:/", "file://localhost/"])
@pytest.mark.parametrize("case", [str.upper, str.lower])
def test_the_resource_uri_is_read_in_each_form_and_every_escape_a_host_writes(toy_fmus, tmp_path, form, case):
    """fmuResourceLocation as hosts write it: file:///, file:/ or file://localhost/, and a path
    whose characters are %-escaped (pathlib's as_uri, in upper case; some hosts write lower case):
    each of the sixteen hex digits in an escape, in a folder whose name holds them."""
    from ctypes import byref

    from fmi_helpers import callbacks_saying
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave, fmi2CoSimulation

    folder = tmp_path / "a ()?^;:<>{}|\"'`\u00e9~[]+,=@&$!*#"  # ( %28, ) %29, ? %3F, ^ %5E, ; %3B ... é %C3%A9, [ %5B, { %7B
    extract(str(toy_fmus["Gain"]), str(folder))
    md = read_model_description(str(toy_fmus["Gain"]))
    uri = (folder / "resources").as_uri()
    assert set("0123456789ABCDEF") <= set("".join(uri[i + 1:i + 3] for i, c in enumerate(uri) if c == "%"))
    escaped = form + re.sub("%[0-9A-F]{2}", lambda m: case(m.group()), uri)[len("file:///"):]
    said = []
    callbacks = callbacks_saying(said)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="Gain", instanceName="g")
    fmu.component = fmu.fmi2Instantiate(b"g", fmi2CoSimulation, md.guid.encode(), escaped.encode(), byref(callbacks), False, True)
    assert fmu.component is not None, (escaped, said)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.1)
    fmu.terminate()
    fmu.freeInstance()
    fmu.freeLibrary()


def test_the_status_queries_answer_as_the_standard_says_and_healthy_calls_answer_ok(toy_fmus):
    """fmi2GetStatus, fmi2GetIntegerStatus and fmi2GetStringStatus know nothing (no step is ever
    pending): fmi2Discard, the standard's answer then; the last successful time and whether the
    slave wants to terminate are known; and the fast path's reads and writes answer fmi2OK, not
    a warning (a host that checks the status exactly would tell)."""
    import ctypes

    from fmi_helpers import Instance
    from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2String

    inst = Instance(toy_fmus["Gain"], "status").initialize({"k": 2.0})
    fmu, c = inst.fmu, inst.fmu.component
    try:
        assert fmu.dll.fmi2GetStatus(c, 0, ctypes.byref(ctypes.c_int())) == 2
        assert fmu.dll.fmi2GetIntegerStatus(c, 0, ctypes.byref(fmi2Integer())) == 2
        assert fmu.dll.fmi2GetStringStatus(c, 0, ctypes.byref(fmi2String())) == 2
        assert fmu.dll.fmi2GetRealStatus(c, 0, ctypes.byref(fmi2Real())) == 2  # fmi2DoStepStatus: nothing to tell
        assert fmu.dll.fmi2DoStep(c, 0.0, 0.25, 1) == 0
        last, terminated = fmi2Real(), fmi2Boolean(1)
        assert fmu.dll.fmi2GetRealStatus(c, 2, ctypes.byref(last)) == 0 and last.value == 0.25  # fmi2LastSuccessfulTime
        assert fmu.dll.fmi2GetBooleanStatus(c, 3, ctypes.byref(terminated)) == 0 and not terminated.value  # fmi2Terminated
        u, y = (ctypes.c_uint * 1)(inst.vr["u"]), (ctypes.c_uint * 1)(inst.vr["y"])
        assert fmu.dll.fmi2SetReal(c, u, 1, (fmi2Real * 1)(1.5)) == 0
        out = (fmi2Real * 1)()
        assert fmu.dll.fmi2GetReal(c, y, 1, out) == 0 and out[0] == 3.0
    finally:
        inst.free()
