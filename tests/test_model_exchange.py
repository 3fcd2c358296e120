"""The master runs model exchange FMUs (cosim/master/integration.py, cosim/master/solvers/): the
Modelica Reference FMUs' model exchange interfaces, built from their sources for FMI 2.0 and 3.0
(tests/reference_build.py) and the prebuilt ones of shared/tools, against FMPy's own model
exchange simulation with the same solver and output interval, against physics (a ball's bounce
times), in both loops, beside co-simulation FMUs, and failing as a run fails."""
import itertools
import math

import fmpy
import pytest
import reference_build
from fmi_helpers import copied_fmu, reference_fmu

from cosim.master.errors import ConfigurationError, FMUError, UsageError
from cosim.master.execution import Master
from cosim.master.system import Connection, System


def ours(path, stop, step, solver=None, interface=None, native=None, parameters=None, instance="m", events=False):
    """(the Master, its result) of the FMU at ``path`` alone; ``events``: its integration keeps the events it handles."""
    system = System({instance: str(path)}, [], parameters=parameters or {}, start_time=0.0, stop_time=stop, step=step,
                    interfaces={instance: interface} if interface else {}, solvers={instance: solver} if solver else {})
    master = Master(system, native=native)
    if events:
        master.components[instance].integration.events = []
    return master, master.run()


def on_grid(result, step):
    """FMPy's rows at the communication points, the last at each (after the events there)."""
    rows = {}
    for row in result:
        k = round(row["time"] / step)
        if abs(k * step - row["time"]) <= 1e-9 * max(1.0, abs(row["time"])):
            rows[k] = row
    return rows


def worst_difference(result, fmpy_result, step, skip_last=False):
    """The largest difference over every value FMPy records (it records no String), relative to
    max(|FMPy's|, 1e-3)."""
    grid = on_grid(fmpy_result, step)
    worst, compared = 0.0, 0
    rows = result.rows[:-1] if skip_last else result.rows
    for row in rows:
        reference = grid[round(row[0] / step)]
        for name, value in zip(result.columns[1:], row[1:]):
            if name.split(".", 1)[1] not in fmpy_result.dtype.names:
                continue
            expected = float(reference[name.split(".", 1)[1]])
            worst = max(worst, abs(float(value) - expected) / max(abs(expected), 1e-3))
            compared += 1
    assert compared >= len(rows), "nothing was compared"
    return worst


def experiment(path):
    md = fmpy.read_model_description(str(path))
    stop = float(md.defaultExperiment.stopTime) if md.defaultExperiment and md.defaultExperiment.stopTime else 1.0
    return stop, stop / 100


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", ["BouncingBall", "VanDerPol", "Dahlquist", "Stair"])
@pytest.mark.parametrize("solver", ["euler", "cvode"])
def test_a_reference_fmu_alone_equals_fmpy(version, model, solver):
    """Every Reference FMU's model exchange interface (an FMU offering nothing else: it runs as
    model exchange with nothing asked) equals fmpy.simulate_fmu(fmi_type="ModelExchange") with the
    same solver and output interval.  Measured: 1e-12 relative or closer for both solvers (the
    same CVODE, set up as FMPy sets it up); asserted to 1e-9."""
    path = reference_build.built(model, version, "me")
    stop, step = experiment(path)
    _, result = ours(path, stop, step, solver=solver)
    theirs = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", solver={"euler": "Euler", "cvode": "CVode"}[solver],
                               output_interval=step, stop_time=stop)
    # Stair asks to terminate at 9 s: FMPy keeps the row before that event, we the one after it, as a co-simulation run does
    assert worst_difference(result, theirs, step, skip_last=model == "Stair") < 1e-9
    assert len(result.rows) == len(on_grid(theirs, step))


@pytest.mark.parametrize("name", ["Dahlquist", "Stair", "Feedthrough"])
def test_the_prebuilt_reference_fmus_model_exchange_interface_equals_fmpy(name):
    """shared/tools' Reference FMUs carry both interfaces: asked for model exchange, each equals FMPy's."""
    path = reference_fmu(name)
    stop, step = 10.0 if name == "Stair" else 1.0, 0.05
    _, result = ours(path, stop, step, interface="me")
    theirs = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", output_interval=step, stop_time=stop)
    assert worst_difference(result, theirs, step, skip_last=name == "Stair") < 1e-9


def test_an_fmu_with_both_interfaces_runs_co_simulation_unless_model_exchange_is_asked():
    """Dahlquist's co-simulation wrapper integrates by Euler at 0.1 s (x(1) = 0.9^10); its model
    exchange interface under CVODE follows exp(-t) to its tolerance (measured at rtol 1e-9: 2.5e-8 relative)."""
    path = reference_build.built("Dahlquist", 2)
    _, cs = ours(path, 1.0, 0.1)
    _, me = ours(path, 1.0, 0.1, interface="me", solver="cvode:rtol=1e-9")
    assert cs.rows[-1][1] == pytest.approx(0.9**10, rel=1e-12)
    assert me.rows[-1][1] == pytest.approx(math.exp(-1.0), rel=1e-7)
    assert abs(me.rows[-1][1] - cs.rows[-1][1]) > 1e-2


def test_a_stair_terminating_ends_the_run_where_its_co_simulation_interface_ends_it():
    path = reference_build.built("Stair", 3)
    _, cs = ours(path, 10.0, 0.5)
    _, me = ours(path, 10.0, 0.5, interface="me")
    assert me.rows == cs.rows and me.rows[-1] == (9.0, 10)
    assert me.terminated and "asked to terminate at t = 9 s" in me.stopped


@pytest.mark.parametrize("version", [2, 3])
def test_the_ball_bounces_when_physics_and_fmpy_say(version):
    """BouncingBall (h0 = 1 m, g = -9.81 m/s², e = 0.7): CVODE locates each bounce as its root
    finding locates it in FMPy (the same times to 1e-9), and the first at sqrt(2 h0 / 9.81) s and
    the next ones 2 e^k v1 / 9.81 apart, to CVODE's tolerance."""
    path = reference_build.built("BouncingBall", version, "me")
    master, _ = ours(path, 3.0, 0.01, solver="cvode:rtol=1e-8", events=True)
    bounces = [t for t, kind in master.components["m"].integration.events if kind == "state"]
    theirs = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", output_interval=0.01, stop_time=3.0, relative_tolerance=1e-8)
    times = [a["time"] for a, b in itertools.pairwise(theirs) if a["time"] == b["time"] and a["v"] != b["v"]]
    assert len(bounces) >= 4 and len(bounces) == len(times)
    assert bounces == pytest.approx(times, rel=1e-9, abs=1e-12)
    first, speed = math.sqrt(2 / 9.81), math.sqrt(2 * 9.81)
    expected = [first + sum(2 * speed * 0.7**k / 9.81 for k in range(1, n + 1)) for n in range(4)]
    assert bounces[:4] == pytest.approx(expected, abs=1e-5)


@pytest.mark.parametrize("solver", ["cvode", "euler", "rk4:step=0.001"])
def test_the_c_loop_and_the_python_loop_give_the_same_rows(solver):
    path = reference_build.built("BouncingBall", 2, "me")
    _, in_c = ours(path, 3.0, 0.01, solver=solver, native=True)
    _, in_python = ours(path, 3.0, 0.01, solver=solver, native=False)
    assert in_c.rows == in_python.rows and len(in_c.rows) == 301


def test_rk4_converges_at_fourth_order():
    """VanDerPol under rk4: halving the solver's step divides the error at t = 2 s by about 16
    (the reference: CVODE at rtol 1e-12)."""
    path = reference_build.built("VanDerPol", 2, "me")
    _, fine = ours(path, 2.0, 0.1, solver="cvode:rtol=1e-12:max_step=0.001:max_steps=100000")
    errors = [abs(ours(path, 2.0, 0.1, solver=f"rk4:step={h}")[1].rows[-1][1] - fine.rows[-1][1]) for h in (0.02, 0.01, 0.005)]
    assert 12 < errors[0] / errors[1] < 20 and 12 < errors[1] / errors[2] < 20


def test_discrete_inputs_reach_a_model_exchange_fmu_at_every_communication_point():
    """A co-simulation Feedthrough feeds a model exchange Feedthrough every type: the discrete
    inputs (Int32, Boolean) may be set in event mode alone, where the integration leaves an FMU
    whose inputs the master sets; the chain equals the same chain of two co-simulation ones."""
    path = reference_build.built("Feedthrough", 2)
    pairs = [("Float64_continuous_output", "Float64_continuous_input"), ("Float64_discrete_output", "Float64_discrete_input"),
             ("Int32_output", "Int32_input"), ("Boolean_output", "Boolean_input")]
    runs = []
    for interface in ("cs", "me"):
        system = System({"a": str(path), "b": str(path)}, [Connection(f"a.{o}", f"b.{i}") for o, i in pairs],
                        parameters={"a.Float64_continuous_input": 2.5, "a.Float64_discrete_input": -1.5, "a.Int32_input": 7,
                                    "a.Boolean_input": True}, stop_time=1.0, step=0.1, interfaces={"b": interface})
        master = Master(system, record=[f"b.{o}" for o, _ in pairs])
        runs.append(master.run().rows)
    assert runs[0] == runs[1] and runs[1][-1][1:] == (2.5, -1.5, 7, True)


def test_a_model_exchange_fmu_in_a_loop_with_a_co_simulation_one():
    """VanDerPol's x0 (model exchange, CVODE) through a co-simulation Feedthrough, read back: the
    values go both ways at each point (the Feedthrough's output is x0 of the same point)."""
    vdp, ft = reference_build.built("VanDerPol", 3, "me"), reference_build.built("Feedthrough", 3)
    system = System({"v": str(vdp), "f": str(ft)}, [Connection("v.x0", "f.Float64_continuous_input")], stop_time=2.0, step=0.01)
    rows = Master(system, record=["v.x0", "f.Float64_continuous_output"]).run().rows
    assert all(row[1] == row[2] for row in rows) and rows[0][1] == 2.0 and rows[-1][1] != 2.0


# -- choosing the interface and the solver -------------------------------------------------------
def test_asking_an_interface_an_fmu_does_not_offer_says_which_it_offers():
    with pytest.raises(ConfigurationError, match=r"instance 'm': .* has no co-simulation interface \(its interfaces: model exchange\)"):
        ours(reference_build.built("Dahlquist", 2, "me"), 1.0, 0.1, interface="cs")


@pytest.mark.parametrize("interfaces, solvers, message", [
    ({"n": "me"}, {}, r"interface 'me' for 'n': no component named 'n' \(have m\)"),
    ({"m": "mx"}, {}, r"interface 'mx' for 'm' is not one of cs, me"),
    ({}, {"m": "cvode"}, r"solver 'cvode' for instance 'm': it runs its co-simulation interface"),
    ({}, {"*": "cvode"}, r"solver 'cvode': no component runs as model exchange"),
    ({"m": "me"}, {"m": "cvode:rtol=0"}, r"solver cvode: rtol='0' must be a finite number > 0"),
    ({"m": "me"}, {"m": "heun"}, r"solver 'heun' is not one of cvode, euler, rk4"),
])
def test_a_choice_that_does_not_fit_is_refused_before_anything_runs(interfaces, solvers, message):
    system = System({"m": str(reference_build.built("Dahlquist", 2))}, [], stop_time=1.0, step=0.1,
                    interfaces=interfaces, solvers=solvers)
    with pytest.raises(UsageError, match=message):
        Master(system)


def test_the_ssp_says_which_interface_each_component_runs(tmp_path):
    """ssd:Component's implementation attribute, written and read back (a round trip)."""
    from cosim.master.ssp import open_system, write_ssp

    system = System({"d": str(reference_build.built("Dahlquist", 2)), "s": str(reference_build.built("Stair", 2))}, [],
                    stop_time=1.0, step=0.1, interfaces={"d": "me"})
    with open_system(write_ssp(system, tmp_path / "both.ssp")) as opened:
        assert opened.interfaces == {"d": "me"}
        assert Master(opened).run().rows == Master(system).run().rows != Master(system.copy(interfaces={})).run().rows


# -- faults ---------------------------------------------------------------------------------------
def lying_ball(tmp_path):
    """BouncingBall whose description declares two event indicators where its code has one: its
    fmi2GetEventIndicators refuses the count (fmi2Error, "Expected nz = 1 but was 2.")."""
    return copied_fmu(reference_build.built("BouncingBall", 2, "me"), tmp_path / "lying.fmu",
                      {"modelDescription.xml": lambda text: text.replace(b'numberOfEventIndicators="1"', b'numberOfEventIndicators="2"')})


@pytest.mark.parametrize("native", [True, False])
def test_an_fmu_call_failing_inside_the_integration_ends_the_run_naming_it(tmp_path, native):
    with pytest.raises(FMUError) as failed:
        ours(lying_ball(tmp_path), 1.0, 0.1, solver="euler", native=native)
    assert str(failed.value).startswith("instance 'm': fmi2GetEventIndicators returned fmi2Error at t = 0 s: ")
    assert "Expected nz = 1 but was 2." in str(failed.value) and "\n" not in str(failed.value)


@pytest.mark.parametrize("native", [True, False])
def test_a_derivative_that_is_not_finite_ends_the_run_with_every_row_before_it(native):
    """Dahlquist with k = 1e308 under Euler at 0.1 s: x grows by 1e307 a step until its derivative overflows."""
    system = System({"m": str(reference_build.built("Dahlquist", 3, "me"))}, [], parameters={"m.k": 1e308}, stop_time=1.0, step=0.1,
                    solvers={"m": "euler"})
    master = Master(system, native=native)
    with pytest.raises(FMUError, match=r"instance 'm': fmi3GetContinuousStateDerivatives returned fmi3OK at t = 0.1 s: "
                                       r"but der\(x\) = inf is not finite"):
        master.run()
    assert [row[0] for row in master.result.rows] == [0.0, 0.1]


def test_a_solver_that_cannot_proceed_says_why_and_when():
    with pytest.raises(FMUError, match=r"instance 'm': CVode returned CV_TOO_MUCH_WORK at t = 0(\.\d+)? s: .*mxstep"):
        ours(reference_build.built("VanDerPol", 2, "me"), 1.0, 0.5, solver="cvode:max_steps=2")


# -- the solvers on their own ---------------------------------------------------------------------
class Decay:
    """x' = -x, x(0) = 1, one indicator x - 0.5: a Continuous (cosim.master.integration) without an FMU."""

    instance, nx, nz = "decay", 1, 1

    def __init__(self):
        self.t, self.x = 0.0, [1.0]

    def set_time(self, t):
        self.t = t

    def states(self, x):
        x[0] = self.x[0]

    def set_states(self, x):
        self.x = [x[0]]

    def nominals(self, x):
        x[0] = 1.0

    def derivatives(self, t, x, dx):
        self.t, self.x = t, [x[0]]
        dx[0] = -x[0]

    def indicators(self):
        return [self.x[0] - 0.5]

    def indicators_into(self, z):
        z[0] = self.x[0] - 0.5


def test_the_solvers_registry_offers_each_module_s_solver():
    from cosim.master import solvers
    from cosim.master.solvers.cvode import CVode
    from cosim.master.solvers.euler import Euler
    from cosim.master.solvers.fixed import FixedStep
    from cosim.master.solvers.rk4 import RungeKutta4

    assert solvers.registry() == {"cvode": CVode, "euler": Euler, "rk4": RungeKutta4} and solvers.DEFAULT == "cvode"
    assert issubclass(Euler, FixedStep) and issubclass(RungeKutta4, FixedStep) and Euler().step is None
    made = solvers.make("rk4:step=0.25")
    assert isinstance(made, RungeKutta4) and made.step == 0.25


@pytest.mark.parametrize("spec, x1, tolerance", [
    ("euler:step=0.1", 0.9**10, 1e-15),  # (1 - h)^n exactly as floats go
    ("rk4:step=0.1", math.exp(-1.0), 1e-6),  # the method's error at h = 0.1: (h^4 / 120) per unit time, 3e-7 measured
    ("cvode:rtol=1e-10", math.exp(-1.0), 1e-8),
])
def test_each_solver_integrates_a_decay_to_its_accuracy_and_stops_at_its_event(spec, x1, tolerance):
    """x' = -x from 1: x(1) as each method's theory says; the indicator x - 0.5 changes sign at
    ln 2, where cvode locates it and a fixed-step solver reports it at the end of its step."""
    from cosim.master import solvers

    solver, model = solvers.make(spec), Decay()
    solver.start(model, 0.0, 1.0)
    t, event = solver.advance(0.0, 1.0)
    while not event and t < 1.0 - 1e-12:
        t, event = solver.advance(t, 1.0)
    assert event
    if spec.startswith("cvode"):
        assert t == pytest.approx(math.log(2.0), abs=1e-8)
    else:
        assert math.log(2.0) <= t < math.log(2.0) + 0.1 + 1e-12
    solver.reset(t)
    while t < 1.0 - 1e-12:
        t, event = solver.advance(t, 1.0)
    assert t == pytest.approx(1.0) and model.x[0] == pytest.approx(x1, rel=tolerance)
    getattr(solver, "close", lambda: None)()


def test_a_status_has_both_standards_names():
    from cosim.master.status import Status

    assert Status.DISCARD.label == "fmi2Discard" and Status.OK.label_in(3) == "fmi3OK" and Status(4).label_in(3) == "fmi3Fatal"


# -- the command line -----------------------------------------------------------------------------
def test_cosim_run_runs_an_fmu_that_offers_model_exchange_alone(cosim, tmp_path):
    """The issue's first words: `cosim run VdP_me.fmu` said it was not a co-simulation FMU."""
    import csv
    import shutil

    fmu = shutil.copy(reference_build.built("VanDerPol", 2, "me"), tmp_path / "VdP_me.fmu")
    done = cosim("run", "VdP_me.fmu", "--output", "vdp.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = list(csv.reader(open(tmp_path / "vdp.csv")))
    theirs = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", output_interval=0.01)
    assert rows[0] == ["time", "VanDerPol.x0", "VanDerPol.x1"] and len(rows) - 1 == len(theirs) == 2001
    assert [float(v) for v in rows[-1][1:]] == pytest.approx([theirs["x0"][-1], theirs["x1"][-1]], rel=1e-9)
    refused = cosim("run", "VdP_me.fmu", "--interface", "cs", cwd=tmp_path)
    assert refused.returncode != 0 and "has no co-simulation interface (its interfaces: model exchange)" in refused.stderr


def test_cosim_validate_checks_the_model_exchange_interface_by_running_it(cosim, tmp_path):
    import shutil

    shutil.copy(reference_build.built("BouncingBall", 3), tmp_path / "ball.fmu")
    lying_ball(tmp_path)
    good = cosim("validate", "ball.fmu", cwd=tmp_path)
    assert good.returncode == 0 and good.stdout.strip() == "ball.fmu: ok", good.stdout + good.stderr
    bad = cosim("validate", "lying.fmu", cwd=tmp_path)
    assert bad.returncode != 0
    assert "instance 'BouncingBall': fmi2GetEventIndicators returned fmi2Error at t = 0 s: Expected nz = 1 but was 2." in bad.stdout


def test_the_pages_table_of_solvers_is_the_registry_s():
    import algorithm_list

    assert algorithm_list.page_section("solvers") == algorithm_list.markdown("solvers"), "python tests/algorithm_list.py --write"


def test_cosim_export_writes_the_interface_and_the_solver_that_cosim_run_then_runs(cosim, tmp_path):
    import shutil

    ball = shutil.copy(reference_build.built("BouncingBall", 2), tmp_path / "ball.fmu")
    done = cosim("export", "--fmu", f"b={ball}", "--interface", "b=me", "--solver", "b=rk4:step=0.001", "--out", "ball.ssp",
                 "--stop-time", "1", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    from cosim.master.ssp import open_system

    with open_system(tmp_path / "ball.ssp") as system:
        assert (system.interfaces, system.solvers) == ({"b": "me"}, {"b": "rk4:step=0.001"})
        exported = Master(system).run().rows
    _, direct = ours(ball, 1.0, 0.01, solver="rk4:step=0.001", interface="me", instance="b")
    assert exported == direct.rows
