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
    within 1e-6 of the truth (scipy, 1e-12) at every point; its explicit Euler at 1 ms equal to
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
    plant takes 32 RK4 steps a millisecond, through the pick-up (measured: 3e-9 rad)."""
    system = paper_system("apidsm", str((fmus if version == 2 else fmus3)["TwoLinkArm"].parent), fmi_version=version)
    system = system.copy(stop_time=STOP, interfaces={"plant": "me"}, solvers={"plant": "cvode:rtol=1e-10:max_step=0.001"})
    result = Master(system, record=["plant.q[1]", "plant.q[2]"]).run()
    reference = simulate(make_law("apidsm"), PlantParams(substeps=32), stop_time=STOP)
    q = np.array([row[1:] for row in result.rows])
    assert len(q) == len(reference.q)
    gap = np.abs(q - reference.q).max()
    assert gap < 1e-6, gap
