"""`cosim sweep` and ``sweep()``: the rows, their order and their numbers against `cosim run`'s,
the same file from 1 worker, 2 workers and a Dask cluster, a failing point, an interrupted sweep
and its --resume, a system that is not ours, the plots (cosim/paper/sweep_plots.py) and the mistakes."""
import csv
import io
import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from fmi_helpers import REFERENCE_FMUS
from fmpy import simulate_fmu

from cosim import sweep
from cosim.master import Master
from cosim.master.ssp import open_system
from cosim.paper.report import ClosedLoopFigures
from cosim.paper.sweeps import PaperFigures
from cosim.paper.system import paper_system

pytestmark = pytest.mark.slow  # starts processes of its own

GRID = ["--vary", "plant.m2=1.5,1.8", "--vary", "controller.k3[1]=15,20", "--vary", "plant.payload_mass=2,3"]
STOP = "2.5"


def rows_of(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def figures_of_run(fmu_dir, parameters, stop=2.5):
    """What `cosim run --set ...` computes: the paper's figures streamed from its rows."""
    system = paper_system("apidsm", fmu_dir)
    system = system.override(stop_time=stop, parameters=parameters)
    figures = ClosedLoopFigures(2.0)
    with Master(system, record=["controller.e[1]", "controller.e[2]", "controller.tau[1]", "controller.tau[2]"]) as master:
        master.run([figures])
    f = figures.figures()
    return [f[f"joint{j}"][name] for name in ("IAE", "ITAE", "TV") for j in (1, 2)]


@pytest.fixture(scope="module")
def grid_file(fmu_dir, tmp_path_factory):
    """The 2x2x2 grid of the issue, with 2 workers: (folder, the CSV's bytes, its rows)."""
    folder = tmp_path_factory.mktemp("grid")
    done = subprocess.run([sys.executable, "-m", "cosim", "sweep", *GRID, "--stop-time", STOP, "--workers", "2", "--output", "g.csv",
                           "--fmu-dir", fmu_dir, "--quiet"], cwd=folder, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "8 points run in 2 processes" in done.stdout and "8 of 8 in the table" in done.stdout
    return folder, (folder / "g.csv").read_bytes(), rows_of(folder / "g.csv")


def test_a_2x2x2_grid_gives_eight_rows_in_the_points_order(grid_file):
    _, _, rows = grid_file
    header, body = rows[0], rows[1:]
    assert header == ["plant.m2", "controller.k3[1]", "plant.payload_mass", "IAE[1]", "IAE[2]", "ITAE[1]", "ITAE[2]", "TV[1]", "TV[2]",
                      "error"]
    assert [r[:3] for r in body] == [[m, k, p] for m in ("1.5", "1.8") for k in ("15", "20") for p in ("2", "3")]
    assert all(r[-1] == "" for r in body)


def test_the_papers_own_point_gives_cosim_runs_figures_to_the_bit(grid_file, fmu_dir):
    _, _, rows = grid_file
    paper_row = rows[1]  # m2 = 1.5, k3[1] = 15, payload 2 kg: the paper's values
    assert [float(v) for v in paper_row[3:9]] == figures_of_run(fmu_dir, {})


def test_a_point_gives_cosim_run_set_with_its_values(grid_file, fmu_dir):
    _, _, rows = grid_file
    row = rows[7]  # m2 1.8, k3[1] 20, payload 2
    assert row[:3] == ["1.8", "20", "2"]
    values = {"plant.m2": 1.8, "controller.k3[1]": 20, "plant.payload_mass": 2}
    assert [float(v) for v in row[3:9]] == figures_of_run(fmu_dir, values)


def test_one_worker_gives_the_same_file_as_two(grid_file, fmu_dir, tmp_path):
    _, expected, _ = grid_file
    done = subprocess.run([sys.executable, "-m", "cosim", "sweep", *GRID, "--stop-time", STOP, "--workers", "1", "--output", "one.csv",
                           "--fmu-dir", fmu_dir], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "one.csv").read_bytes() == expected


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """A `dask scheduler` and a `dask worker` (two processes) on 127.0.0.1, started here."""
    pytest.importorskip("distributed")
    from distributed import Client

    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    started = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], cwd=tmp_path,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        time.sleep(1.0)
        started.append(subprocess.Popen([dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard"], cwd=tmp_path,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for process in reversed(started):
            process.terminate()
            process.wait(timeout=30)


def test_a_dask_cluster_gives_the_same_file(grid_file, fmu_dir, dask_cluster, tmp_path):
    _, expected, _ = grid_file
    done = subprocess.run([sys.executable, "-m", "cosim", "sweep", *GRID, "--stop-time", STOP, "--scheduler", dask_cluster, "--output",
                           "dask.csv", "--fmu-dir", fmu_dir], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"on the dask scheduler {dask_cluster}" in done.stdout
    assert (tmp_path / "dask.csv").read_bytes() == expected


def test_a_failing_point_is_a_row_with_its_error_and_the_others_complete(fmu_dir, tmp_path):
    done = subprocess.run([sys.executable, "-m", "cosim", "sweep", "--vary", "plant.m1=-1,0.5,0.6", "--stop-time", "1", "--output",
                           "f.csv", "--json", "f.json", "--fmu-dir", fmu_dir], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 1, done.stderr
    rows = rows_of(tmp_path / "f.csv")
    assert [r[0] for r in rows[1:]] == ["-1", "0.5", "0.6"]  # as given
    assert rows[1][1:7] == [""] * 6 and "parameter m1 = -1.0 violates the rule: must be > 0" in rows[1][-1]
    assert all(r[-1] == "" and all(r[1:7]) for r in rows[2:])
    assert "1 failed (see their error)" in done.stdout
    data = json.loads((tmp_path / "f.json").read_text())
    assert data["complete"] and [list(row.values()) for row in data["rows"]] == rows[1:] and data["columns"] == rows[0]


def test_sigint_keeps_the_finished_rows_and_resume_completes_the_file_to_the_same_bytes(fmu_dir, tmp_path):
    args = [sys.executable, "-m", "cosim", "sweep", "--vary", "plant.m2=1.2:1.9:12", "--stop-time", "8", "--workers", "2",
            "--fmu-dir", fmu_dir, "--quiet"]
    whole = subprocess.run([*args, "--output", "whole.csv"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert whole.returncode == 0, whole.stderr
    proc = subprocess.Popen([*args, "--output", "part.csv"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as in a terminal
    deadline = time.monotonic() + 60
    while not (tmp_path / "part.csv").exists() and time.monotonic() < deadline:  # the first rows are written
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    kept = rows_of(tmp_path / "part.csv")
    n = len(kept) - 1
    assert 0 < n < 12, n
    assert err.strip().splitlines()[-1] == f"cosim: interrupted (SIGINT) after {n} of 12 points (kept in {tmp_path / 'part.csv'}; " \
                                            "--resume completes it)"
    whole_rows = rows_of(tmp_path / "whole.csv")
    assert all(row in whole_rows for row in kept)  # the finished rows, as the whole run has them
    resumed = subprocess.run([*args, "--output", "part.csv", "--resume"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {n} of 12 points already in" in resumed.stderr and f"{12 - n} points run" in resumed.stdout
    assert (tmp_path / "part.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()


def test_resume_refuses_the_file_of_another_sweep(fmu_dir, tmp_path):
    (tmp_path / "other.csv").write_text("a.x,final(a.y),error\n1,2,\n")
    done = subprocess.run([sys.executable, "-m", "cosim", "sweep", "--vary", "plant.m2=1.5", "--stop-time", "1", "--output", "other.csv",
                           "--resume", "--fmu-dir", fmu_dir], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode != 0 and "has the columns a.x, final(a.y), error, not this sweep's (plant.m2, IAE[1]" in done.stderr
    assert (tmp_path / "other.csv").read_text() == "a.x,final(a.y),error\n1,2,\n"


@pytest.mark.skipif(not (REFERENCE_FMUS / "Dahlquist.fmu").exists(), reason=f"no Reference FMUs at {REFERENCE_FMUS}")
def test_a_sweep_of_a_reference_fmu_reports_its_final_values_as_fmpy_gives_them(tmp_path):
    fmu = str(REFERENCE_FMUS / "Dahlquist.fmu")
    result = sweep(fmu, vary={"Dahlquist.k": [0.5, 1.0, 2.0]}, workers=2)
    assert result.dtype.names == ("Dahlquist.k", "final(Dahlquist.x)", "max_abs(Dahlquist.x)", "error")
    for row in result:
        theirs = simulate_fmu(fmu, start_values={"k": row["Dahlquist.k"]}, step_size=0.1, output_interval=0.1)
        assert row["final(Dahlquist.x)"] == theirs["x"][-1] and row["max_abs(Dahlquist.x)"] == np.abs(theirs["x"]).max()
        assert row["error"] == ""


def test_the_api_gives_the_csvs_content(grid_file, fmu_dir):
    _, _, rows = grid_file
    result = sweep(paper_system("apidsm", fmu_dir), vary={"plant.m2": [1.5, 1.8], "controller.k3[1]": [15, 20],
                                                          "plant.payload_mass": [2, 3]}, stop_time=2.5, workers=1)
    assert list(result.dtype.names) == rows[0]
    for record, row in zip(result, rows[1:]):
        assert [repr(float(v)) if isinstance(v, float) else str(v) for v in list(record)[:-1]] == row[:-1]


def test_an_fmi3_paper_system_sweeps_to_the_fmi2_numbers(fmu_dir, fmus3):
    vary = {"plant.m2": [1.5, 1.7]}
    two = sweep(paper_system("apidsm", fmu_dir), vary=vary, stop_time=1.0, workers=1)
    three = sweep(paper_system("apidsm", str(next(iter(fmus3.values())).parent)), vary=vary, stop_time=1.0, workers=2)
    assert [tuple(r) for r in two] == [tuple(r) for r in three]


def test_latin_hypercube_points_follow_their_seed(fmu_dir, tmp_path):
    common = [sys.executable, "-m", "cosim", "sweep", "--vary", "plant.m2=1.2:1.9", "--vary", "controller.k3[1]=10:20",
              "--samples", "4", "--stop-time", "1", "--fmu-dir", fmu_dir, "--quiet"]
    texts = []
    for seed in ("7", "7", "8"):
        done = subprocess.run([*common, "--seed", seed], cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        texts.append(done.stdout)  # the table on stdout without --output
    assert texts[0] == texts[1] != texts[2]
    rows = list(csv.reader(io.StringIO(texts[0])))
    assert len(rows) == 5 and all(1.2 <= float(r[0]) <= 1.9 and 10 <= float(r[1]) <= 20 for r in rows[1:])


@pytest.mark.parametrize("varies, files", [
    (["--vary", "plant.m2=1.4,1.6,1.8"], "line"),
    (["--vary", "plant.m2=1.4,1.8", "--vary", "controller.k3[1]=10,20"], "heatmap"),
])
def test_plots_draw_each_result_against_the_varied_values(fmu_dir, tmp_path, varies, files):
    done = subprocess.run([sys.executable, "-m", "cosim", "sweep", *varies, "--stop-time", "1", "--plots", "plots", "--format", "svg",
                           "--fmu-dir", fmu_dir, "--quiet"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    written = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert written == sorted(f"{n}_{j}.svg" for n in ("IAE", "ITAE", "TV") for j in (1, 2))
    svg = (tmp_path / "plots" / "IAE_1.svg").read_text()
    assert ("<image" in svg) == (files == "heatmap")  # a heatmap is an image, a line a path


@pytest.mark.parametrize("args, words", [
    (["--vary", "plant.m2=1,2", "--resume"], "--resume completes the file --output names: give --output"),
    (["--vary", "plant.m2"], "--vary 'plant.m2' must look like instance.variable=V1,V2,..."),
    (["--vary", "plant.mass=1,2"], "instance 'plant' has no variable 'mass'"),
    (["--vary", "plant.m2=1,2", "--samples", "3"], "--samples draws from ranges: give --vary plant.m2=START:STOP, not a list"),
    (["--vary", "plant.m2=1:2:3", "--samples", "3"], "--samples draws its points from a range, START:STOP; a count N belongs to a grid"),
    (["--vary", "plant.m2=1,2", "--metric", "rms"], "--metric 'rms' is not one of paper, final, max_abs"),
    (["--vary", "plant.m2=1,2", "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "give one"),
    (["--vary", "plant.m2=1,2", "--scheduler", "tcp://127.0.0.1:9"], "cannot connect"),
    (["--vary", "plant.m2=1,2", "--horizon", "20"], "--horizon 20 must lie within the run"),
    (["--vary", "plant.substeps=1.5"], "cannot set 'plant.substeps' to 1.5"),
])
def test_sweep_mistakes_are_named_in_one_line(fmu_dir, tmp_path, args, words):
    done = subprocess.run([sys.executable, "-m", "cosim", "sweep", *args, "--stop-time", "1", "--fmu-dir", fmu_dir], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1 and words in lines[0], done.stderr


def test_the_paper_metric_reads_only_the_controllers_error_and_torque():
    metric = PaperFigures(2.0)
    assert metric.record == ("controller.e[1]", "controller.e[2]", "controller.tau[1]", "controller.tau[2]")
    assert metric.columns([]) == ["IAE[1]", "IAE[2]", "ITAE[1]", "ITAE[2]", "TV[1]", "TV[2]"]


def test_a_system_from_an_ssp_sweeps_as_the_built_in_one(fmu_dir, tmp_path):
    from cosim.master.ssp import write_ssp

    archive = write_ssp(paper_system("apidsm", fmu_dir), tmp_path / "p.ssp", name="paper")
    with open_system(archive) as system:
        from_ssp = sweep(system, vary={"plant.m2": [1.6]}, stop_time=1.0, workers=1)
    built_in = sweep(paper_system("apidsm", fmu_dir), vary={"plant.m2": [1.6]}, stop_time=1.0, workers=1)
    assert [tuple(r) for r in from_ssp] == [tuple(r) for r in built_in]
