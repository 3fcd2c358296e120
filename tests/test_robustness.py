"""`cosim robustness`: random plant uncertainty, samples in parallel processes or on dask; the
results depend on the seed only."""
import json
import subprocess
import sys

import numpy as np
import pytest

from cosim.paper.reference import simulate
from cosim.paper.robustness import draws, study
from fmu_src.arm import ArmParams
from fmu_src.laws import make_law
from fmu_src.plant import PlantParams

pytestmark = pytest.mark.slow  # starts processes of its own


def test_draws_are_the_documented_ranges_and_depend_only_on_seed_and_index():
    a = [draws(7, i, (0.5, 1.5), (0.2, 2.0)) for i in range(200)]
    assert a == [draws(7, i, (0.5, 1.5), (0.2, 2.0)) for i in range(200)]
    assert a[3] != draws(8, 3, (0.5, 1.5), (0.2, 2.0))
    for lo, hi, key in ((0.35, 0.65, "plant.m1"), (1.05, 1.95, "plant.m2"), (0.0, 3.0, "plant.disturbance_gain"),
                        (0.0, 3.0, "plant.payload_mass"), (0.5, 8.0, "plant.payload_time"), (-0.8, 1.2, "plant.q0[1]"),
                        (1.0, 3.0, "plant.q0[2]")):
        values = [d[key] for d in a]
        assert lo <= min(values) and max(values) <= hi, key
        assert max(values) - min(values) > 0.8 * (hi - lo), key  # the whole range is used


def test_the_ci_sample_passes_the_same_in_one_process_and_in_two(fmus):
    plant, controller = str(fmus["TwoLinkArm"]), str(fmus["APIDSMController"])
    one = study(4, 11, plant, controller, workers=1)
    two = study(4, 11, plant, controller, workers=2)
    assert one == two
    assert all(r["passed"] for r in one), [r["reason"] for r in one]
    for r in one:  # the figures are those of the same plant in the monolithic loop (co-simulation = monolithic, to the bit)
        d = r["draws"]
        params = PlantParams(arm=ArmParams(m1=d["plant.m1"], m2=d["plant.m2"]), disturbance_gain=d["plant.disturbance_gain"],
                             payload_mass=d["plant.payload_mass"], payload_time=d["plant.payload_time"],
                             q0=(d["plant.q0[1]"], d["plant.q0[2]"]))
        trace = simulate(make_law("apidsm"), params, stop_time=10.0, step=1e-3)
        tail = trace.time >= 9.0 - 1e-9
        assert r["max_abs_q"] == np.abs(trace.q).max() and r["max_abs_tau"] == np.abs(trace.tau).max()
        assert r["settle_p2p"] == [np.ptp(trace.e[tail, j]) for j in (0, 1)]
        assert r["max_abs_tau"] <= 150.0 and r["max_abs_q"] < 10 and max(r["settle_p2p"]) < 0.01


def test_a_sample_whose_run_fails_is_a_failed_sample_with_the_reason(fmus):
    """Robustness is a Study: a draw whose run fails is a failed sample, its reason the run's error."""
    from cosim.paper.robustness import Verdict, robustness_study, sample_of
    from cosim.studies.study import Study
    from fmu_src.trajectory import paper_reference

    chosen = robustness_study(1, 0, str(fmus["TwoLinkArm"]), str(fmus["APIDSMController"]))
    assert [type(m) for m in chosen.metrics] == [Verdict] and chosen.varied == list(chosen.points[0])
    failing = Study(chosen.system.override(stop_time=0.01), [{**chosen.points[0], "plant.m1": -1.0}], chosen.metrics)
    [row] = failing.run(workers=1)
    r = sample_of(row, paper_reference(0.0).q)
    assert r["passed"] is False and "parameter m1 = -1.0 violates the rule: must be > 0" in r["reason"]
    assert r["draws"]["plant.m1"] == -1.0 and "steady_error" not in r


def test_a_dask_cluster_gives_the_same_results(fmus):
    distributed = pytest.importorskip("distributed")
    plant, controller = str(fmus["TwoLinkArm"]), str(fmus["APIDSMController"])
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        on_dask = study(3, 11, plant, controller, scheduler=cluster.scheduler_address)
    assert on_dask == study(3, 11, plant, controller, workers=1)


def test_the_command_prints_the_draws_and_the_worst_case(fmus, tmp_path, fmu_dir):
    done = subprocess.run([sys.executable, "-m", "cosim", "robustness", "--samples", "2", "--seed", "3", "--workers", "2",
                           "--json", "r.json", "--fmu-dir", fmu_dir], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "2 of 2 samples passed (seed 3" in done.stdout and "worst case: sample" in done.stdout
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["seed"] == 3 and len(data["samples"]) == 2 and data["passed"] == 2


@pytest.mark.parametrize("args, words", [(["--samples", "0"], "at least 1"), (["--stop-time", "5"], "after the latest payload"),
                                         (["--seed", "-3"], "--seed must be a whole number >= 0, got '-3'"),
                                         (["--scheduler", "tcp://127.0.0.1:9"], "cannot connect")])
def test_bad_robustness_options_are_one_line(fmus, tmp_path, args, words, fmu_dir):
    done = subprocess.run([sys.executable, "-m", "cosim", "robustness", *args, "--fmu-dir", fmu_dir], capture_output=True, text=True, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1 and words in lines[0], done.stderr


def test_ctrl_c_keeps_the_finished_samples_and_ends_promptly(fmus, tmp_path, fmu_dir):
    """Ctrl-C reaches the whole process group, workers included: they finish the sample under
    way, no other starts, and the finished ones are printed and written."""
    import os
    import signal
    import time
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "robustness", "--samples", "200", "--workers", "2", "--json", "r.json",
                             "--fmu-dir", fmu_dir], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    time.sleep(10.0)  # the workers are up and some samples are done (each takes about a second here; 200 take minutes)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    (line,) = err.strip().splitlines()
    data = json.loads((tmp_path / "r.json").read_text())
    n = len(data["samples"])
    assert line == f"cosim: interrupted (SIGINT) after {n} of 200 samples" and 0 < n < 200
    assert data["complete"] is False and [s["index"] for s in data["samples"]] == sorted({s["index"] for s in data["samples"]})
    assert f"{data['passed']} of {n} samples passed" in out and f"({n} of 200 samples)" in out
