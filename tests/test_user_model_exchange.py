"""A user's pythonfmu model with a model exchange interface (cosim/toolchain/exchange.py, through
`cosim build-fmu`): gina's bouncing ball (tests/users/gina) built for FMI 2.0 and 3.0, its
description checked by FMPy's validator, integrated by FMPy's CVODE, by fmusim under ``env -i``
and by our master, each bounce where physics puts it; and the mistakes a modeller makes in its
declarations named in one line at the build."""
import csv
import itertools
import math
import re
import subprocess
import sys
from pathlib import Path

import fmpy
import pytest
from fmi_helpers import shared_tool
from fmpy.validation import validate_fmu

from cosim.master import Master, System
from cosim.master.errors import UsageError
from cosim.toolchain.user import build_user_fmu

GINA = Path(__file__).parent / "users" / "gina"
FMUSIM = shared_tool("fmusim")


def analytic_bounces(count: int) -> list[float]:
    """From 1 m at rest under 9.81 m/s², restitution 0.7: the first at sqrt(2 h0 / g), then each
    2 v_k / g later, v_k = 0.7^k sqrt(2 g h0)."""
    first, speed = math.sqrt(2 / 9.81), math.sqrt(2 * 9.81)
    return [first + sum(2 * speed * 0.7**k / 9.81 for k in range(1, n + 1)) for n in range(count)]


@pytest.fixture(scope="module")
def balls(tmp_path_factory):
    out = tmp_path_factory.mktemp("gina")
    return {version: build_user_fmu(GINA / "Ball.py", out_dir=out / str(version), fmi_version=version) for version in (2, 3)}


@pytest.mark.parametrize("version", [2, 3])
def test_the_ball_offers_both_interfaces_and_fmpys_cvode_bounces_it_where_physics_does(balls, version):
    path = str(balls[version])
    assert validate_fmu(path) == []
    md = fmpy.read_model_description(path)
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "Ball"
    assert (md.numberOfContinuousStates, md.numberOfEventIndicators) == (2, 1)
    assert [(d.variable.name, d.variable.derivative.name) for d in md.derivatives] == [("der(h)", "h"), ("der(v)", "v")]
    result = fmpy.simulate_fmu(path, fmi_type="ModelExchange", relative_tolerance=1e-8, output_interval=1e-2)
    bounces = [a["time"] for a, b in itertools.pairwise(result) if a["time"] == b["time"] and a["v"] != b["v"]]
    assert len(bounces) >= 5
    assert bounces[:5] == pytest.approx(analytic_bounces(5), abs=1e-6)


@pytest.mark.slow
@pytest.mark.skipif(not FMUSIM.exists() or not sys.platform.startswith("linux"), reason=f"fmusim is not here ({FMUSIM})")
@pytest.mark.parametrize("version", [2, 3])
def test_fmusim_with_nothing_set_bounces_the_users_ball_where_physics_does(balls, tmp_path, version):
    done = subprocess.run(["env", "-i", str(FMUSIM), "--interface-type", "me", "--solver", "cvode", "--tolerance", "1e-8",
                           "--output-file", "out.csv", str(balls[version])], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]
    with open(tmp_path / "out.csv", newline="") as f:
        rows = list(csv.reader(f))[1:]
    bounces = [float(a[0]) for a, b in itertools.pairwise(rows) if a[0] == b[0]]  # its rows before and after each event
    assert bounces[:5] == pytest.approx(analytic_bounces(5), abs=1e-6)


@pytest.mark.parametrize("version", [2, 3])
def test_our_master_runs_the_users_ball_through_either_interface(balls, version):
    """As model exchange (asked: the FMU offers both) equal to FMPy's CVODE run to 1e-9 on the
    grid (measured: 9.9e-11 m); as co-simulation, its own Euler (100 steps a communication step), bouncing within its
    0.1 ms of the analytic times."""
    path = str(balls[version])
    me = Master(System({"Ball": path}, [], stop_time=3.0, step=1e-2, interfaces={"Ball": "me"})).run()
    theirs = fmpy.simulate_fmu(path, fmi_type="ModelExchange", output_interval=1e-2)
    grid = {round(row["time"] / 1e-2): (row["h"], row["v"]) for row in theirs  # the points (the last row at each), not its events'
            if abs(round(row["time"] / 1e-2) * 1e-2 - row["time"]) < 1e-12}
    assert max(abs(a - b) for row in me.rows for a, b in zip(row[1:], grid[round(row[0] / 1e-2)])) < 1e-9  # measured: 9.9e-11
    cs = Master(System({"Ball": path}, [], stop_time=1.0, step=1e-2)).run()
    turns = [a[0] for a, b in itertools.pairwise(cs.rows) if a[2] < 0 <= b[2]]  # v turning up within a communication step
    assert turns and abs(turns[0] - analytic_bounces(1)[0]) < 1e-2


MISTAKES = {  # (what the script's text has instead, the message)
    "a state that is no variable": ({'"v": "der(v)"}': '"x": "der(x)"}'}, "continuous_states names the state 'x', which is not a Real "
                                    "variable of the model"),
    "a parameter as a derivative": ({'"v": "der(v)"}': '"v": "g"}'}, "the derivative 'g' has variability 'fixed'"),
    "no derivatives' method": ({"def get_continuous_state_derivatives": "def derivatives"},
                               "declares continuous_states but has no get_continuous_state_derivatives"),
    "indicators without their method": ({"def get_event_indicators": "def indicators"}, "has no get_event_indicators"),
}


@pytest.mark.parametrize("mistake", MISTAKES)
def test_a_mistake_in_the_declarations_is_named_at_the_build(tmp_path, mistake):
    changes, said = MISTAKES[mistake]
    text = (GINA / "Ball.py").read_text()
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    script = tmp_path / "Ball.py"
    script.write_text(text)
    with pytest.raises(UsageError, match=re.escape(said)):
        build_user_fmu(script, out_dir=tmp_path / "out")


def test_an_fmi3_build_asks_for_the_event_indicators_variables(tmp_path):
    script = tmp_path / "Ball.py"
    script.write_text((GINA / "Ball.py").read_text().replace('    event_indicators = ("h",)', "    event_indicators = 1"))
    build_user_fmu(script, out_dir=tmp_path / "two")  # FMI 2.0 counts them
    with pytest.raises(UsageError, match=r"FMI 3.0 names the variable of each .*event_indicators = \('h',\)"):
        build_user_fmu(script, out_dir=tmp_path / "three", fmi_version=3)



@pytest.mark.parametrize("solver", ["cvode", "euler"])
def test_a_time_event_at_the_start_time_is_handled_before_anything_is_integrated(tmp_path, solver):
    """gina's ticker names the start time itself as its first time event: the first step handles
    it at once (the solver is not asked to integrate nothing), then one tick every 0.25 s; over
    1 s at 0.1 s steps its count at each point is floor(t / 0.25) + 1 from the first step on,
    as its co-simulation interface counts."""
    ticker = build_user_fmu(GINA / "Ticker.py", out_dir=tmp_path)
    me = Master(System({"t": str(ticker)}, [], stop_time=1.0, step=0.1, interfaces={"t": "me"}, solvers={"t": solver})).run()
    cs = Master(System({"t": str(ticker)}, [], stop_time=1.0, step=0.1)).run()
    assert [row[1] for row in me.rows[1:]] == [row[1] for row in cs.rows[1:]] == [math.floor(k / 2.5 + 1e-9) + 1 for k in range(1, 11)]


def test_a_step_event_and_a_terminate_from_the_completed_integrator_step_are_handled_as_fmpy_handles_them(tmp_path):
    """gina's marker asks for event mode from CompletedIntegratorStep at each mark (0.25, 0.5,
    0.75 s of its clock) and to end at 0.875 s: under Euler at 0.125 s (every value exact in
    binary) our master handles three step events, counts them at the points FMPy's Euler counts
    them, and ends the run at 0.875 s with a last row there, the step to it completed; FMPy stops
    there too (its last row is the one before)."""
    marker = build_user_fmu(GINA / "Marker.py", out_dir=tmp_path)
    assert fmpy.read_model_description(str(marker)).modelExchange.needsCompletedIntegratorStep
    master = Master(System({"m": str(marker)}, [], stop_time=1.0, step=0.125, interfaces={"m": "me"}, solvers={"m": "euler"}))
    master.components["m"].integration.events = []  # asked for: the events it handles
    me = master.run()
    assert master.components["m"].integration.events == [(0.25, "step"), (0.5, "step"), (0.75, "step")]
    assert me.terminated and me.rows[-1] == (0.875, 3, 0.875) and "asked to terminate at t = 0.875 s" in me.stopped
    theirs = fmpy.simulate_fmu(str(marker), fmi_type="ModelExchange", solver="Euler", output_interval=0.125, record_events=False)
    assert [(row["time"], row["marks"]) for row in theirs] == [(row[0], row[1]) for row in me.rows[:-1]]
