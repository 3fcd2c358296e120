"""Runs that hang or are interrupted (the command line's supervision, cosim/supervise.py): they
stop, say where, keep every row recorded so far in a CSV that parses to its last row, and leave
no temporary folder behind."""
import os
import signal
import subprocess
import sys
import time

import pytest
from fmi_helpers import ssd_folder
from fmpy.util import read_csv

from cosim.master.system import Connection, System

pytestmark = pytest.mark.slow  # starts processes of its own



def hanging_system(toy_fmus, folder):
    system = System(components={"clock": str(toy_fmus["Integrator"]), "bad": str(toy_fmus["Faulty"])},
                    connections=[Connection("clock.y", "bad.u")], parameters={"bad.mode": 4, "bad.fault_time": 0.3},
                    stop_time=1.0, step=0.1)
    return ssd_folder(system, folder)


def test_a_step_that_never_returns_stops_at_the_step_timeout(start, toy_fmus, tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    ssd = hanging_system(toy_fmus, tmp_path)
    began = time.monotonic()
    proc = start(["run", str(ssd), "--step-timeout", "1", "--output", "out.csv", "--quiet"], tmp_path, tmp)
    _out, err = proc.communicate(timeout=60)
    assert time.monotonic() - began < 30  # the step itself would sleep an hour
    assert proc.returncode == 124, err
    assert "instance 'bad': fmi2DoStep" in err and "t = 0.3" in err and "did not return within --step-timeout 1 s" in err
    data = read_csv(str(tmp_path / "out.csv"))
    assert [round(t, 9) for t in data["time"]] == [0.0, 0.1, 0.2, 0.3]
    assert f"wrote 4 rows up to t = 0.3 s to {tmp_path / 'out.csv'}" in err  # exactly what the file holds
    assert "from t = 0.3 s did not return" in err  # the step under way, not an earlier one
    assert list(tmp.iterdir()) == []


def well_into_the_run(folder, name: str, size: int = 64_000, within: float = 120.0) -> None:
    """Until the file being written as ``name`` in ``folder`` holds ``size`` bytes (a loaded
    machine may take seconds to start a run: a fixed wait could land before its loop)."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        if any(p.stat().st_size >= size for p in folder.glob(f".{name}.*.partial")):
            return
        time.sleep(0.05)
    raise AssertionError(f"no {size} bytes of {name} within {within:g} s")


def test_ctrl_c_stops_cleanly_with_the_rows_so_far(start, fmus, tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = start(["run", "--stop-time", "1000", "--output", "out.csv", "--quiet", "--fmu-dir", fmu_dir], tmp_path, tmp)
    well_into_the_run(tmp_path, "out.csv")  # some hundred rows
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted (SIGINT) at t = " in err
    stopped_at = float(err.split("interrupted (SIGINT) at t = ")[1].split()[0])
    data = read_csv(str(tmp_path / "out.csv"))
    assert len(data) > 100 and round(data["time"][-1], 9) == round(stopped_at, 9)
    assert all(len(row) == len(data.dtype.names) for row in data)  # complete to its last row
    header = (tmp_path / "out.csv").read_text().splitlines()
    assert len(header) == len(data) + 1 and header[-1].count(",") == header[0].count(",")
    assert list(tmp.iterdir()) == []


def test_ctrl_c_stops_a_comparison_too(start, fmus, tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = start(["compare", "--stop-time", "1000", "--quiet", "--fmu-dir", fmu_dir], tmp_path, tmp)
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted (SIGINT) at t = " in err, err
    assert list(tmp.iterdir()) == []


def test_an_interrupted_run_past_the_window_prints_the_whole_table(start, fmus, tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = start(["run", "--stop-time", "1000", "--quiet", "--fmu-dir", fmu_dir], tmp_path, tmp)
    time.sleep(3.0)  # far past t = 2 s: the loop runs 20-50 simulated seconds per second here
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    lines = out.splitlines()
    assert lines[0].startswith("IAE and ITAE over [0, 2] s beside the paper's Table 3")
    assert [line.split()[:2] for line in lines[2:]] == [["APIDSM", "1"], ["APIDSM", "2"]]
    assert "after recording it" not in err  # nothing was saved: no --output


def test_an_interrupted_run_inside_the_window_prints_the_part_it_covered_marked_partial(start, fmus, tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = start(["run", "--stop-time", "2", "--step", "1e-5", "--quiet", "--fmu-dir", fmu_dir], tmp_path, tmp)
    time.sleep(2.0)  # 200,000 steps take about 8 s here
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    stopped_at = float(err.split("interrupted (SIGTERM) at t = ")[1].split()[0])
    head = out.splitlines()[0]
    assert head.startswith(f"IAE and ITAE over [0, {stopped_at:g}] s (partial: the run was interrupted before the end of the window [0, 2] s")
    assert "paper" in out.splitlines()[1] and "%" not in out  # no comparison with the paper's values over another window


def test_an_interrupted_comparison_prints_the_table_of_the_laws_that_finished(start, fmus, tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = start(["compare", "--stop-time", "200", "--fmu-dir", fmu_dir], tmp_path, tmp)
    for line in proc.stderr:  # "co-simulating APIDSM ...", then ITSM's: APIDSM is done
        if line.startswith("co-simulating ITSM"):
            break
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    rows = [line.split()[:2] for line in out.splitlines()[2:]]
    assert rows == [["APIDSM", "1"], ["APIDSM", "2"]], out


def test_a_long_run_without_a_progress_bar_says_how_long_it_will_take(start, fmus, tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = start(["run", "--stop-time", "1e6", "--quiet", "--fmu-dir", fmu_dir], tmp_path, tmp)
    note = proc.stderr.readline()  # said about a second into the loop
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=60)
    assert note.startswith("note: this run has 1,000,000,000 steps to t = 1e+06 s; at the pace of its first 1 s it needs about ")
    assert note.rstrip().endswith("more (no progress bar: --quiet or no terminal; Ctrl-C stops it and keeps what it recorded)")
    assert proc.returncode == 143 and "interrupted (SIGTERM)" in err


def test_a_short_run_says_nothing_of_the_kind(fmus, tmp_path, fmu_dir):
    done = subprocess.run([sys.executable, "-m", "cosim", "run", "--stop-time", "30", "--quiet", "--fmu-dir", fmu_dir],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 0 and done.stderr == "", done.stderr


@pytest.mark.parametrize("args", [["run", "--stop-time", "1e6", "--quiet"], ["robustness", "--samples", "400", "--workers", "1"]])
def test_sigint_inherited_as_ignored_stays_ignored_and_sigterm_still_stops(fmus, tmp_path, fmu_dir, args):
    """A script that starts cosim in the background (`cosim ... &`) gives it SIGINT ignored, so
    that a Ctrl-C at the terminal is not for it: every command keeps it so; SIGTERM stops it."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "cosim", *args, "--fmu-dir", fmu_dir], cwd=tmp_path, env={**os.environ, "TMPDIR": str(tmp)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    time.sleep(1.0)
    assert proc.poll() is None  # still running
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "interrupted (SIGTERM)" in err
