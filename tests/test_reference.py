"""The monolithic reference run against the paper's Table 3 and its chattering claim."""
import json
import subprocess
import sys

import numpy as np
import pytest

from cosim.cli import main
from cosim.master.errors import UsageError
from cosim.paper.reference import simulate
from cosim.paper.table3 import TABLE3
from fmu_src.laws import make_law
from fmu_src.plant import PlantParams

# Entries the reconstruction reproduces; APIDSM joint 2 ITAE and ITSM joint 1 are explained in docs/model.md.
MATCHING = [
    ("APIDSM", "joint1", "IAE"), ("APIDSM", "joint1", "ITAE"), ("APIDSM", "joint2", "IAE"),
    ("ITSM", "joint2", "IAE"), ("ITSM", "joint2", "ITAE"),
    ("ANFTSM", "joint1", "IAE"), ("ANFTSM", "joint1", "ITAE"), ("ANFTSM", "joint2", "IAE"), ("ANFTSM", "joint2", "ITAE"),
]


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "table3.json"
    assert main(["reference", "--controller", "all", "--horizon", "2", "--json", str(out)]) == 0
    return json.loads(out.read_text())


@pytest.mark.parametrize("law, joint, key", MATCHING)
def test_table3_entry_is_reproduced_within_3_percent(figures, law, joint, key):
    assert figures[law][joint][key] == pytest.approx(TABLE3[law][joint][key], rel=0.03)


def test_apidsm_has_the_lowest_iae_on_both_joints(figures):
    for joint in ("joint1", "joint2"):
        assert figures["APIDSM"][joint]["IAE"] < min(figures["ITSM"][joint]["IAE"], figures["ANFTSM"][joint]["IAE"])


def test_apidsm_torque_chatters_at_least_ten_times_less_than_anftsm(figures):
    for joint in ("joint1", "joint2"):
        assert 10 * figures["APIDSM"][joint]["TV"] <= figures["ANFTSM"][joint]["TV"]


def test_json_has_the_documented_shape(figures):
    assert set(figures) == {"APIDSM", "ITSM", "ANFTSM"}
    for joints in figures.values():
        assert set(joints) == {"joint1", "joint2"}
        assert all(set(v) == {"IAE", "ITAE", "TV"} for v in joints.values())


@pytest.mark.slow  # converges: four runs at ever finer steps
def test_sampled_loop_converges_as_the_sampling_period_shrinks():
    """The zero-order hold is a first-order approximation of the continuous law."""
    runs = {h: simulate(make_law("apidsm"), PlantParams(substeps=8), stop_time=1.0, step=h) for h in (4e-4, 2e-4, 1e-4, 5e-5)}
    q = {h: r.q[:: round(r.time.size // 10)][:11] for h, r in runs.items()}
    steps = sorted(q, reverse=True)
    finest = q[steps[-1]]
    diffs = [np.abs(q[h] - finest).max() for h in steps[:-1]]
    # Richardson: errors against the finest run at h, h/2, h/4 relative to h/8 shrink ~2x per halving
    ratios = [diffs[i] / diffs[i + 1] for i in range(len(diffs) - 1)]
    assert all(1.6 < r < 3.5 for r in ratios), (diffs, ratios)


def test_state_and_trace_line_up():
    tr = simulate(make_law("apidsm"), stop_time=0.01, step=1e-3)
    assert tr.time.shape == (11,) and tr.q.shape == (11, 2) and tr.state.shape == (11, 5)
    assert tr.time[-1] == 0.01
    np.testing.assert_array_equal(tr.q[0], (0.5, 1.5))


def test_the_monolithic_loop_keeps_the_masters_time_grid_rule():
    """One rule for both loops (cosim.master.execution.step_count): a stop time that is not a
    whole number of steps is refused, naming it, before anything runs."""
    trace = simulate(make_law("apidsm"), stop_time=0.01, step=1e-3)
    assert len(trace.time) == 11 and trace.time[-1] == 0.01
    with pytest.raises(UsageError, match=r"^stop time 1.0005 is not a whole number of steps of 0.001 from 0.0$"):
        simulate(make_law("apidsm"), stop_time=1.0005, step=1e-3)


@pytest.mark.slow  # starts a process of its own
@pytest.mark.parametrize(
    "args, words",
    [
        (["--step", "0"], "--step"),
        (["--stop-time", "-1"], "--stop-time"),
        (["--controller", "pid"], "pid"),
        (["--step", "nan"], "--step"),
        (["--horizon", "5", "--stop-time", "2"], "--horizon"),
        (["--stop-time", "2.0005"], "whole number of steps"),
    ],
)
def test_bad_arguments_give_one_line_and_nonzero_exit(args, words):
    proc = subprocess.run([sys.executable, "-m", "cosim", "reference", *args], capture_output=True, text=True)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_the_default_sub_steps_keep_the_closed_loop_within_1e_9_rad_of_a_fine_plant():
    """The accuracy budget behind DEFAULT_SUBSTEPS (benchmarks/bench_cosim.py measures it over
    10 s: 1 sub-step 8e-10 rad, 2: 5e-11, 4: 3e-12): through the payload pick-up at 2 s."""
    from fmu_src.plant import DEFAULT_SUBSTEPS

    coarse = simulate(make_law("apidsm"), PlantParams(substeps=DEFAULT_SUBSTEPS), stop_time=2.5)
    fine = simulate(make_law("apidsm"), PlantParams(substeps=32), stop_time=2.5)
    assert np.abs(coarse.q - fine.q).max() < 1e-9


def test_simulate_defaults_to_the_papers_ten_seconds_at_one_millisecond():
    trace = simulate(make_law("itsm"))
    assert len(trace.time) == 10_001 and trace.time[-1] == 10.0 and trace.qdot.shape == (10_001, 2)
