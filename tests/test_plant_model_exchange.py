"""The plant's model exchange interface (plant_fmu/TwoLinkArm.py through fmu_glue's protocol, the
slave library's python_slave_exchange.inc and both fronts): its description, and its numbers in
hosts that are not ours (FMPy's model exchange simulation, fmusim under ``env -i``) and in our
master, each against the arm's equations written independently (paper_truth: Lagrange, sympy)
and integrated by scipy at a tight tolerance, and the closed loop against the monolithic
reference."""
import csv
import math
import subprocess
import sys

import fmpy
import numpy as np
import paper_truth as pt
import pytest
from fmi_helpers import shared_tool
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from cosim.master import Master
from cosim.paper.reference import simulate
from cosim.paper.system import paper_system
from fmu_src.laws import make_law
from fmu_src.plant import PlantParams

FMUSIM = shared_tool("fmusim")
STOP = 3.0  # through the payload's pick-up at 2 s
SEGMENT = 0.125  # the torque table's: held over each eighth of a second (binary: its steps fall on the pick-up exactly)
STATES = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")


def table_torque(t: float) -> tuple[float, float]:
    """The torque table: held over each SEGMENT, beyond the 150 N m limit over [1.0, 1.25)."""
    k = math.floor(t / SEGMENT + 1e-9)
    if 8 <= k < 10:
        return (400.0, -300.0)
    return (20.0 + 3.0 * math.sin(2 * k * SEGMENT), 6.0 + 2.0 * math.cos(3 * k * SEGMENT))


@pytest.fixture(scope="module")
def truth():
    """The arm under the torque table, from the Lagrangian (paper_truth), by scipy's DOP853 at
    1e-12 over each segment (the payload on from 2 s, the torque clipped at 150 N m): a dense
    solution of t."""
    qdd = pt.lagrangian_dynamics()
    x, pieces = [0.5, 1.5, 0.0, 0.0], []
    for k in range(round(STOP / SEGMENT)):
        tau = [max(-pt.TAU_MAX, min(pt.TAU_MAX, u)) for u in table_torque(k * SEGMENT)]
        m2 = pt.TRUE_ARM["m2"] + (pt.PAYLOAD if k * SEGMENT >= pt.PAYLOAD_TIME - 1e-12 else 0.0)

        def f(t, x, tau=tau, m2=m2):
            d = pt.disturbance(t)
            a = qdd(x[0], x[1], x[2], x[3], tau[0] + d[0], tau[1] + d[1], m2)
            return [x[2], x[3], a[0], a[1]]

        solution = solve_ivp(f, (k * SEGMENT, (k + 1) * SEGMENT), x, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
        pieces.append(solution.sol)
        x = list(solution.y[:, -1])
    return lambda t: pieces[min(len(pieces) - 1, math.floor(t / SEGMENT + 1e-9))](t)


def table_input():
    """The torque table as FMPy's input signal: a step at each segment's start (two rows at one time)."""
    rows = []
    for k in range(round(STOP / SEGMENT)):
        tau = table_torque(k * SEGMENT)
        rows += [(k * SEGMENT, *tau), ((k + 1) * SEGMENT, *tau)]
    return np.array(rows, dtype=[("time", float), ("tau[1]", float), ("tau[2]", float)])


@pytest.mark.parametrize("version", [2, 3])
def test_the_plant_offers_model_exchange_beside_co_simulation_and_the_controllers_do_not(fmus, fmus3, version):
    built = fmus if version == 2 else fmus3
    plant = str(built["TwoLinkArm"])
    assert validate_fmu(plant) == []
    md = fmpy.read_model_description(plant)
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "TwoLinkArm"
    assert (md.numberOfContinuousStates, md.numberOfEventIndicators) == (4, 0)
    assert [(d.variable.name, d.variable.derivative.name) for d in md.derivatives] == [(f"der({s})", s) for s in STATES]
    assert [v.name for v in md.modelVariables if v.name.startswith("der(")] == [f"der({s})" for s in STATES]
    for law in ("APIDSMController", "ITSMController", "ANFTSMController"):
        assert fmpy.read_model_description(str(built[law])).modelExchange is None


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_integrates_the_model_exchange_plant_as_scipy_integrates_the_lagrangian(fmus, fmus3, truth, version):
    """FMPy's CVODE under the torque table (its steps are input events, its pick-up a time event)
    converges on the truth as its tolerance shrinks: the largest gap over the output points at
    rtol 1e-10, 1e-11, 1e-12 measured 6.0e-6, 8.1e-7, 3.9e-8 (the arm swings fast after the
    pick-up: the global error is many times the tolerance); at 1e-12 within 1e-6."""
    plant = str((fmus if version == 2 else fmus3)["TwoLinkArm"])
    gaps = []
    for rtol in (1e-10, 1e-12):
        result = fmpy.simulate_fmu(plant, fmi_type="ModelExchange", stop_time=STOP, output_interval=1e-2, relative_tolerance=rtol,
                                   input=table_input(), output=list(STATES))
        gaps.append(max(abs(row[name] - truth(row["time"])[j]) for row in result for j, name in enumerate(STATES)))
    assert gaps[1] < 1e-6 and gaps[1] < gaps[0] / 20, gaps


def fmusim_run(plant, work, solver: str, interval: float):
    argv = ["env", "-i", str(FMUSIM), "--interface-type", "me", "--solver", solver, "--tolerance", "1e-10", "--stop-time", str(STOP),
            "--output-interval", repr(interval), "--start-value", "tau[1]", "20", "--start-value", "tau[2]", "6",
            "--output-file", "out.csv", str(plant)]
    done = subprocess.run(argv, cwd=work, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert sorted(p.name for p in work.iterdir()) == ["out.csv"]
    with open(work / "out.csv", newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.slow
@pytest.mark.skipif(not FMUSIM.exists() or not sys.platform.startswith("linux"), reason=f"fmusim is not here ({FMUSIM})")
@pytest.mark.parametrize("version", [2, 3])
def test_fmusim_with_nothing_set_integrates_the_plant_by_cvode_and_by_euler(fmus, fmus3, tmp_path, version):
    """fmusim, a native host, under ``env -i`` (constant torques 20 and 6 N m): its CVODE at 1e-10
    within 1e-6 of the truth (scipy, 1e-12) at every point (measured: 3.8e-8); its explicit Euler at 1 ms equal to
    Euler written out here on the Lagrangian (the payload on from the step at 2 s) to 1e-9
    (measured: 1.3e-13)."""
    plant = (fmus if version == 2 else fmus3)["TwoLinkArm"]
    qdd = pt.lagrangian_dynamics()

    def f(t, x, m2):
        d = pt.disturbance(t)
        a = qdd(x[0], x[1], x[2], x[3], 20.0 + d[0], 6.0 + d[1], m2)
        return [x[2], x[3], a[0], a[1]]

    heavy = pt.TRUE_ARM["m2"] + pt.PAYLOAD
    before = solve_ivp(f, (0, 2), [0.5, 1.5, 0, 0], args=(pt.TRUE_ARM["m2"],), method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    after = solve_ivp(f, (2, STOP), before.y[:, -1], args=(heavy,), method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    (tmp_path / "cvode").mkdir()
    header, values = fmusim_run(plant, tmp_path / "cvode", "cvode", 1e-2)
    columns = [header.index(name) for name in STATES]
    gap = max(abs(row[c] - (before.sol(row[0]) if row[0] <= 2 else after.sol(row[0]))[j]) for row in values for j, c in enumerate(columns))
    assert gap < 1e-6, gap
    (tmp_path / "euler").mkdir()
    header, values = fmusim_run(plant, tmp_path / "euler", "euler", 1e-3)
    x, h = [0.5, 1.5, 0.0, 0.0], 1e-3
    for k in range(round(STOP / h)):  # its CSV has two rows at the pick-up's event: before and after it
        dx = f(k * h, x, heavy if k * h >= 2.0 - 1e-12 else pt.TRUE_ARM["m2"])
        x = [xi + h * di for xi, di in zip(x, dx)]
    assert [values[-1][header.index(name)] for name in STATES] == pytest.approx(x, abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_the_closed_loop_with_the_model_exchange_plant_is_the_monolithic_loop(fmus, fmus3, version):
    """Our master runs the plant's model exchange interface (CVODE at 1e-10) with the APIDSM
    controller's co-simulation one at 1 ms: within 1e-6 rad of the monolithic reference whose
    plant takes 32 RK4 steps a millisecond, through the pick-up (measured: 3.5e-8 rad)."""
    system = paper_system("apidsm", str((fmus if version == 2 else fmus3)["TwoLinkArm"].parent), fmi_version=version)
    system = system.copy(stop_time=STOP, interfaces={"plant": "me"}, solvers={"plant": "cvode:rtol=1e-10:max_step=0.001"})
    result = Master(system, record=["plant.q[1]", "plant.q[2]"]).run()
    reference = simulate(make_law("apidsm"), PlantParams(substeps=32), stop_time=STOP)
    q = np.array([row[1:] for row in result.rows])
    assert len(q) == len(reference.q)
    gap = np.abs(q - reference.q).max()
    assert gap < 1e-6, gap


# -- the model exchange calls of our libraries, one by one ------------------------------------------
def model(path, version: int, name: str = "arm"):
    """(FMPy's model exchange instance of ``path``, instantiated with logging on, the messages it logs)."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    md = fmpy.read_model_description(str(path))
    messages = []
    unzipped = extract(str(path))
    if version == 2:
        fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
        fmu.instantiate(loggingOn=True, callbacks=None)
        fmu.setupExperiment(startTime=0.0)
    else:
        fmu = FMU3Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
        fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: messages.append(message.decode()))
    return fmu, messages


def initialized(fmu, version: int):
    if version == 2:
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        info = fmu.newDiscreteStates()
    else:
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        info = fmu.updateDiscreteStates()
    fmu.enterContinuousTimeMode()
    return info


def vector(n=4):
    import ctypes

    return (ctypes.c_double * n)()


@pytest.mark.parametrize("version", [2, 3])
def test_each_model_exchange_call_answers_as_the_standard_says(fmus, fmus3, version):
    """Initialization's event iteration names the pick-up as the next time event; the states are
    the start angles; time, states and inputs set give the arm's own derivatives (fmu_src's
    Plant.derivative, the torque clipped); the nominals are 1; there is no event indicator; a
    state saved and restored gives the same derivatives again; the event at the pick-up switches
    the payload on (the derivatives change, the states not)."""
    from fmpy.fmi1 import FMICallException

    from fmu_src.plant import Plant

    fmu, _ = model((fmus if version == 2 else fmus3)["TwoLinkArm"], version)
    try:
        info = initialized(fmu, version)
        assert (bool(info[4]), info[5]) == (True, 2.0) and not info[0] and not info[1]  # nextEventTimeDefined, nextEventTime
        x = vector()
        fmu.getContinuousStates(x, 4)
        assert list(x) == [0.5, 1.5, 0.0, 0.0]
        derivatives = fmu.getContinuousStateDerivatives if version == 3 else fmu.getDerivatives
        tau = fmu.setReal if version == 2 else fmu.setFloat64
        vr = {v.name: v.valueReference for v in fmpy.read_model_description(str((fmus if version == 2 else fmus3)["TwoLinkArm"])).modelVariables}
        state = [0.3, 1.1, 0.4, -0.2]
        fmu.setTime(1.25)
        x[:] = state
        fmu.setContinuousStates(x, 4)
        tau([vr["tau[1]"], vr["tau[2]"]], [400.0, -7.0])
        dx = vector()
        derivatives(dx, 4)
        expected = Plant(PlantParams()).derivative(1.25, tuple(state), (400.0, -7.0), payload=False)
        assert list(dx) == list(expected)
        nominals = vector()
        fmu.getNominalsOfContinuousStates(nominals, 4)
        assert list(nominals) == [1.0] * 4
        saved = fmu.getFMUState()
        fmu.setTime(2.0)
        fmu.enterEventMode()
        info = fmu.newDiscreteStates() if version == 2 else fmu.updateDiscreteStates()
        assert not info[4] and info[3]  # no next time event; the states "changed": hosts restart their integrators
        fmu.enterContinuousTimeMode()
        after = vector()
        derivatives(after, 4)
        assert list(after) == list(Plant(PlantParams()).derivative(2.0, tuple(state), (400.0, -7.0), payload=True)) != list(dx)
        fmu.setFMUState(saved)
        again = vector()
        derivatives(again, 4)
        assert list(again) == list(dx)
        fmu.freeFMUState(saved)
        if version == 3:
            assert fmu.getNumberOfContinuousStates() == 4 and fmu.getNumberOfEventIndicators() == 0
        x[:] = [math.nan, 0.0, 0.0, 0.0]
        with pytest.raises(FMICallException):
            fmu.setContinuousStates(x, 4)
    finally:
        fmu.terminate()
        fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_a_call_of_the_other_interface_is_refused_by_name_and_a_controller_offers_no_model_exchange(fmus, fmus3, version):
    """A model exchange call on a co-simulation instance, fmi2DoStep/fmi3DoStep on a model
    exchange one: fmiXError with a message naming the call and the instance's interface; a
    controller (its laws are sampled: co-simulation only) instantiated for model exchange: no
    instance, and the message says why."""
    import ctypes

    from fmpy import extract
    from fmpy.fmi2 import FMU2Model, FMU2Slave
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    built = fmus if version == 2 else fmus3
    md = fmpy.read_model_description(str(built["TwoLinkArm"]))
    said = []

    def logger(*args):
        said.append(args[-1].decode() if isinstance(args[-1], bytes) else str(args[-1]))

    def made(kind, path, identifier):
        fmu = kind(guid=fmpy.read_model_description(str(path)).guid, unzipDirectory=extract(str(path)), modelIdentifier=identifier,
                   instanceName="x")
        if version == 2:
            from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: said.append(message.decode()))
            fmu._keep = callbacks
            fmu.instantiate(callbacks=callbacks, loggingOn=True)
        else:
            fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: said.append(message.decode()))
        return fmu

    slave = made(FMU2Slave if version == 2 else FMU3Slave, built["TwoLinkArm"], md.coSimulation.modelIdentifier)
    try:
        set_time = getattr(slave.dll, f"fmi{version}SetTime")
        assert set_time(ctypes.c_void_p(slave.component), ctypes.c_double(0.5)) == 3
        assert said[-1].startswith(f"fmi{version}SetTime: this instance was ") and "model exchange calls need" in said[-1]
    finally:
        slave.freeInstance()
    exchange = made(FMU2Model if version == 2 else FMU3Model, built["TwoLinkArm"], md.modelExchange.modelIdentifier)
    try:
        step = getattr(exchange.dll, f"fmi{version}DoStep")
        args = [ctypes.c_void_p(exchange.component), ctypes.c_double(0.0), ctypes.c_double(1e-3), ctypes.c_int(1)]
        if version == 3:
            args += [ctypes.byref(ctypes.c_bool()) for _ in range(3)] + [ctypes.byref(ctypes.c_double())]
        assert step(*args) == 3
        assert said[-1].startswith(f"fmi{version}DoStep: this instance was") and "ModelExchange" in said[-1]
    finally:
        exchange.freeInstance()
    controller = built["APIDSMController"]
    with pytest.raises(Exception, match=r"[Ff]ailed to instantiate"):  # FMPy's words for a NULL instance
        made(FMU2Model if version == 2 else FMU3Model, controller, "APIDSMController")
    assert any("offers no model exchange interface" in line for line in said), said[-3:]


def test_the_glue_answers_by_the_names_the_slave_library_reads():
    """fmu_glue.exchange's Events carries exactly the fields python_slave_exchange.inc reads of an
    update's result (PythonFMU3's names), and ModelExchange defines every method the library calls
    that the standard does not make optional."""
    import re
    from pathlib import Path

    from cosim.runtime import SHIM
    from fmu_glue.exchange import Events, ModelExchange

    source = (Path(SHIM) / "python_slave_exchange.inc").read_text()
    fields = re.search(r"const char \*fields\[\] = \{(.*?)\};", source, re.S).group(1)
    read = re.findall(r'"(\w+)"', fields) + ["nextEventTime"]
    assert sorted(read) == sorted(Events.__slots__)
    methods = re.findall(r'"(get_\w+|set_\w+)"', re.search(r"VECTOR_METHODS\[\] = \{(.*?)\};", source, re.S).group(1))
    assert {"get_continuous_states", "set_continuous_states", "get_continuous_state_derivatives"} <= set(methods)
    for method in (*methods[:3], "set_time", "update_discrete_states"):
        assert callable(getattr(ModelExchange, method)), method


@pytest.mark.slow
@pytest.mark.skipif(not FMUSIM.exists() or not sys.platform.startswith("linux"), reason=f"fmusim is not here ({FMUSIM})")
@pytest.mark.parametrize("version", [2, 3])
def test_the_self_contained_plants_model_exchange_runs_on_a_machine_without_python(request, fmus, fmus3, tmp_path, version):
    """The self-contained plant's model exchange interface, in fmusim on a machine with no CPython
    at all (tests/machines.py), by Euler: the default FMU's numbers in the same host, to 1e-14 (its
    CSV's 16 digits)."""
    import machines

    machines.require()
    contained = request.getfixturevalue("self_contained_fmus" if version == 2 else "self_contained_fmus3")["TwoLinkArm"]
    argv = [str(FMUSIM), "--interface-type", "me", "--solver", "euler", "--stop-time", "0.5", "--output-interval", "1e-3",
            "--start-value", "tau[1]", "20", "--start-value", "tau[2]", "6", "--output-file", "out.csv"]
    (tmp_path / "alone").mkdir()
    done = machines.run([*argv, str(contained)], keep=None, cwd=tmp_path / "alone")
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    (tmp_path / "here").mkdir()
    default = subprocess.run(["env", "-i", *argv, str((fmus if version == 2 else fmus3)["TwoLinkArm"])], cwd=tmp_path / "here",
                             capture_output=True, text=True, timeout=300)
    assert default.returncode == 0, default.stderr[-3000:]
    rows = [list(csv.reader(open(tmp_path / where / "out.csv", newline=""))) for where in ("alone", "here")]
    assert rows[0][0] == rows[1][0] and len(rows[0]) == len(rows[1]) == 502
    assert np.allclose(np.array(rows[0][1:], dtype=float), np.array(rows[1][1:], dtype=float), rtol=1e-14, atol=1e-14)


@pytest.mark.slow
def test_table_3_with_the_model_exchange_plant_is_table_3(cosim, fmu_dir, tmp_path):
    """`cosim run --interface plant=me` (CVODE at 1e-10, steps of at most 1 ms) prints the paper's
    Table 3 lines that the co-simulation run prints, every digit."""
    exchange = cosim("run", "--fmu-dir", fmu_dir, "--interface", "plant=me", "--solver", "plant=cvode:rtol=1e-10:max_step=0.001",
                     "--quiet", cwd=tmp_path)
    assert exchange.returncode == 0, exchange.stderr[-3000:]
    co_simulation = cosim("run", "--fmu-dir", fmu_dir, "--quiet", cwd=tmp_path)
    assert co_simulation.returncode == 0, co_simulation.stderr[-3000:]
    table = [line for line in co_simulation.stdout.splitlines() if line.startswith("APIDSM")]
    assert len(table) == 2 and [line for line in exchange.stdout.splitlines() if line.startswith("APIDSM")] == table
