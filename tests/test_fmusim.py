"""fmusim, the Modelica Association's own importer (FMI 1.0, 2.0 and 3.0; where docs/testing.md says the tools are), runs
every one of our FMUs as a foreign native host would: started with nothing set, from a folder of
its own, on this machine for the default FMUs and on a machine without any CPython for the
self-contained ones (tests/machines.py).  Its results are FMPy's, and it leaves nothing behind
but its result file."""
import csv
import subprocess
import sys

import machines
import numpy as np
import pytest
from fmi_helpers import shared_tool
from fmpy import simulate_fmu

FMUSIM = shared_tool("fmusim")
STOP, INTERVAL = 0.5, 1e-3
NAMES = ("TwoLinkArm", "APIDSMController", "ITSMController", "ANFTSMController")

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not FMUSIM.exists() or not sys.platform.startswith("linux"),
                                reason=f"fmusim is not here ({FMUSIM} is absent, or this is not Linux)")]


def fmusim(fmu, work, keep_machine: bool):
    argv = [str(FMUSIM), "--interface-type", "cs", "--stop-time", str(STOP), "--output-interval", str(INTERVAL),
            "--output-file", "out.csv", str(fmu)]
    if keep_machine:
        return subprocess.run(["env", "-i", *argv], cwd=work, capture_output=True, text=True, timeout=300)
    return machines.run(argv, keep=None, cwd=work)


@pytest.mark.parametrize("kind", ["default", "self-contained"])
@pytest.mark.parametrize("name", NAMES)
def test_fmusim_with_nothing_set_runs_each_fmu_with_fmpys_results(fmus, self_contained_fmus, tmp_path, name, kind):
    if kind == "self-contained":
        machines.require()
    fmu = (fmus if kind == "default" else self_contained_fmus)[name]
    work = tmp_path / "work"
    work.mkdir()
    done = fmusim(fmu, work, keep_machine=kind == "default")
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert sorted(p.name for p in work.iterdir()) == ["out.csv"]
    with open(work / "out.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    ours = simulate_fmu(str(fmus[name]), stop_time=STOP, output_interval=INTERVAL, output=header[1:])
    assert len(values) == len(ours) == round(STOP / INTERVAL) + 1
    for k, column in enumerate(header):
        np.testing.assert_allclose(values[:, k], ours[column], rtol=1e-14, atol=1e-14, err_msg=column)  # its CSV: 16 digits
