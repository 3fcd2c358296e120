"""`cosim run` end to end in a subprocess: CSV output, printed figures, one-line errors."""
import subprocess
import sys

import numpy as np
import pytest
from fmpy.util import read_csv

from fmu_src.laws import make_law
from fmu_src.reference import simulate


def cosim(*args, cwd):
    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True, text=True, cwd=cwd)


def test_run_writes_a_csv_that_fmpy_reads_and_matches_the_reference(fmus, tmp_path):
    fmu_dir = next(iter(fmus.values())).parent
    proc = cosim("run", "--stop-time", "0.5", "--output", "out.csv", "--output-interval", "0.01", "--fmu-dir", str(fmu_dir), "--horizon", "0.5", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "APIDSM" in proc.stdout and "IAE" in proc.stdout
    data = read_csv(str(tmp_path / "out.csv"))
    assert {"time", "plant.q[1]", "controller.tau[2]", "controller.a_hat[0]"} <= set(data.dtype.names)
    ref = simulate(make_law("apidsm"), stop_time=0.5)
    np.testing.assert_allclose(data["time"], ref.time[::10], atol=1e-12)
    np.testing.assert_allclose(data["plant.q[1]"], ref.q[::10, 0], atol=1e-9)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--set", "plant.m1=-1"], "parameter m1 = -1.0"),
        (["--set", "plant.nothing=1"], "no variable 'nothing'"),
        (["--set", "oops"], "instance.variable=value"),
        (["--set", "plant.m1=abc"], "not a number"),
        (["--step", "0"], "--step"),
        (["--stop-time", "0.1005"], "whole number of steps"),
        (["--output-interval", "0.0015"], "whole multiple"),
        (["--controller", "pid"], "pid"),
    ],
)
def test_user_errors_are_one_line_without_traceback(fmus, tmp_path, args, words):
    fmu_dir = next(iter(fmus.values())).parent
    proc = cosim("run", "--stop-time", "0.1", "--fmu-dir", str(fmu_dir), *args, cwd=tmp_path)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], proc.stderr
