"""fmusim, the Modelica Association's own importer (FMI 1.0, 2.0 and 3.0; where docs/testing.md says the tools are), runs
every one of our FMUs, FMI 2.0 and 3.0, as a foreign native host would: started with nothing set, from a folder of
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


def built(request, version: int, kind: str):
    """The FMUs of FMI ``version`` of ``kind``: "default" or "self-contained"."""
    names = {(2, "default"): "fmus", (2, "self-contained"): "self_contained_fmus", (3, "default"): "fmus3",
             (3, "self-contained"): "self_contained_fmus3"}
    return request.getfixturevalue(names[(version, kind)])


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["default", "self-contained"])
@pytest.mark.parametrize("name", NAMES)
def test_fmusim_with_nothing_set_runs_each_fmu_with_fmpys_results(request, tmp_path, name, kind, version):
    if kind == "self-contained":
        machines.require()
    fmu = built(request, version, kind)[name]
    work = tmp_path / "work"
    work.mkdir()
    done = fmusim(fmu, work, keep_machine=kind == "default")
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert sorted(p.name for p in work.iterdir()) == ["out.csv"]
    with open(work / "out.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    ours = simulate_fmu(str(built(request, version, "default")[name]), stop_time=STOP, output_interval=INTERVAL, output=header[1:])
    assert len(values) == len(ours) == round(STOP / INTERVAL) + 1
    for k, column in enumerate(header):
        np.testing.assert_allclose(values[:, k], ours[column], rtol=1e-14, atol=1e-14, err_msg=column)  # its CSV: 16 digits


def test_fmusim_runs_an_fmi3_fmu_on_a_machine_whose_only_cpython_is_another(fmus3, tmp_path):
    machines.require("3.12")
    work = tmp_path / "work"
    work.mkdir()
    argv = [str(FMUSIM), "--interface-type", "cs", "--stop-time", str(STOP), "--output-file", "out.csv", str(fmus3["TwoLinkArm"])]
    done = machines.run(argv, keep="3.12", cwd=work)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert sorted(p.name for p in work.iterdir()) == ["out.csv"]


@pytest.mark.parametrize("version", [2, 3])
def test_fmusim_saves_a_serialized_state_and_starts_a_second_run_from_it(request, tmp_path, version):
    """--final-fmu-state-file then --initial-fmu-state-file: the second run, from the state at
    0.25 s, ends where one run through ends (to its CSV's digits: the second run's grid starts at
    0.25 s, so its times are 0.25 + k*h, not k*h, and the plant's integration sees them)."""
    fmu = built(request, version, "default")["APIDSMController"]
    work = tmp_path / "work"
    work.mkdir()
    base = ["env", "-i", str(FMUSIM), "--interface-type", "cs", "--output-interval", str(INTERVAL)]
    runs = [[*base, "--stop-time", "0.25", "--final-fmu-state-file", "state.bin", "--output-file", "first.csv", str(fmu)],
            [*base, "--start-time", "0.25", "--stop-time", str(STOP), "--initial-fmu-state-file", "state.bin",
             "--output-file", "second.csv", str(fmu)],
            [*base, "--stop-time", str(STOP), "--output-file", "whole.csv", str(fmu)]]
    for argv in runs:
        done = subprocess.run(argv, cwd=work, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert (work / "state.bin").read_bytes().startswith(b'{"format":"apidsm-cosim FMU state"')
    last = {}
    for name in ("second", "whole"):
        with open(work / f"{name}.csv", newline="") as f:
            last[name] = np.array(list(csv.reader(f))[-1], dtype=float)
    np.testing.assert_allclose(last["second"], last["whole"], rtol=1e-12, atol=1e-15)
    assert sorted(p.name for p in work.iterdir()) == ["first.csv", "second.csv", "state.bin", "whole.csv"]
