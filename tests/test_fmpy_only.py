"""Our FMUs where a user has only FMPy: a virtual environment with FMPy installed and nothing of
this project, as a notebook user has it.  Every pair of our FMUs one after the other, all of them
alive at once, and an FMU from a build with a changed law beside one from this build: each FMU
gives its own numbers, the ones it gives alone in a fresh process.  (Before each FMU had Python
of its own, the second FMU of a pair ran the first one's copy of the shared packages, or failed
with "No module named 'fmu_glue.controller'" once the first one's folder was gone.)
"""
import json
import shutil
import subprocess
import sys
from itertools import permutations
from pathlib import Path

import machines
import pytest
from fmpy_venv import clean_environment, make_fmpy_venv

pytestmark = pytest.mark.slow  # starts processes of its own

ROOT = Path(__file__).resolve().parents[1]
STOP = 0.05
INPUTS = {  # inputs that make every FMU move: a torque for the plant, a measured state for a controller
    "TwoLinkArm": {"tau[1]": 20.0, "tau[2]": -4.0},
    "controller": {"q[1]": 0.201, "q[2]": 1.999, "qdot[1]": 0.0, "qdot[2]": 0.0},  # near q_ref(0): no torque saturated
}

HOST = r"""
import json, sys
import numpy as np
from fmpy import read_model_description, simulate_fmu, extract
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

def inputs_of(path, table):
    md = read_model_description(path)
    name = md.coSimulation.modelIdentifier
    values = table["TwoLinkArm"] if name == "TwoLinkArm" else table["controller"]
    return md, values

def simulate(path, table):
    md, values = inputs_of(path, table)
    names = list(values)
    signals = np.array([(0.0, *values.values()), (1.0, *values.values())],
                       dtype=[("time", float)] + [(n, float) for n in names])
    result = simulate_fmu(path, stop_time=STOP, output_interval=1e-3, input=signals)
    return [list(map(float, row)) for row in result]

def together(paths, table):
    # every FMU instantiated before any steps; stepped interleaved
    slaves = []
    for i, path in enumerate(paths):
        md, values = inputs_of(path, table)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        three = md.fmiVersion.startswith("3")
        fmu = (FMU3Slave if three else FMU2Slave)(guid=md.guid, unzipDirectory=extract(path),
                                                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{i}")
        fmu.instantiate()
        if three:
            fmu.enterInitializationMode(startTime=0.0)
        else:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        setter, getter = (fmu.setFloat64, fmu.getFloat64) if three else (fmu.setReal, fmu.getReal)
        slaves.append((fmu, setter, getter, [vr[n] for n in values], list(values.values()), outs, []))
    n = round(STOP / 1e-3)
    for k in range(n + 1):
        t = k * 1e-3
        for fmu, setter, getter, ivr, ivals, outs, rows in slaves:
            setter(ivr, ivals)
            rows.append([t, *getter(outs)])
            if k < n:
                fmu.doStep(t, 1e-3)
    for fmu, *_ in slaves:
        fmu.terminate()
        fmu.freeInstance()
    return [rows for *_, rows in slaves]

STOP = float(sys.argv[1])
job = json.loads(sys.argv[2])
table = job["inputs"]
if job["mode"] == "sequence":
    print(json.dumps([simulate(p, table) for p in job["paths"]]))
else:
    print(json.dumps(together(job["paths"], table)))
"""


def run(python, mode: str, paths, cwd) -> list:
    job = json.dumps({"mode": mode, "paths": [str(p) for p in paths], "inputs": INPUTS})
    done = subprocess.run([str(python), "-c", HOST, repr(STOP), job], capture_output=True, text=True, cwd=cwd, timeout=600,
                          env=clean_environment())
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1])  # FMPy prints its warnings (unset inputs) before


@pytest.fixture(scope="session")
def changed_law(tmp_path_factory):
    """APIDSMController.fmu built from a copy of the sources whose reaching law is changed
    (asinh replaced by atan), in its own folder."""
    copy = tmp_path_factory.mktemp("changed") / "project"
    for package in ("fmu_src", "fmu_glue", "plant_fmu", "controller_fmu", "cosim"):
        shutil.copytree(ROOT / package, copy / package, ignore=shutil.ignore_patterns("__pycache__"))
    law = copy / "fmu_src" / "apidsm.py"
    text = law.read_text()
    assert "math.asinh(" in text
    law.write_text(text.replace("math.asinh(", "math.atan("))
    out = copy / "dist"
    done = subprocess.run([sys.executable, "-c", "import sys; from cosim.toolchain.build import build_all; build_all(sys.argv[1], names=('APIDSMController',))",
                           str(out)], cwd=copy, capture_output=True, text=True, env={"PYTHONPATH": str(copy), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr[-3000:]
    return out / "APIDSMController.fmu"


@pytest.fixture(scope="session")
def alone(fmpy_venv, fmus, changed_law, tmp_path_factory):
    """{(mode, path): its result, run alone in a fresh process by the same driver}: fmpy's
    simulate_fmu ("sequence") or FMU2Slave calls ("together"; their time grid differs from
    simulate_fmu's in the last bit, and the plant's disturbance is a function of time)."""
    cwd = tmp_path_factory.mktemp("alone")
    paths = [*fmus.values(), changed_law]
    return {(mode, str(p)): run(fmpy_venv, mode, [p], cwd)[0] for p in paths for mode in ("sequence", "together")}


def test_every_pair_of_our_fmus_one_after_the_other_gives_each_its_own_numbers(fmpy_venv, fmus, alone, tmp_path):
    paths = [p for pair in permutations(fmus.values(), 2) for p in pair]  # every ordered pair, each back to back
    results = run(fmpy_venv, "sequence", paths, tmp_path)
    for path, result in zip(paths, results):
        assert result == alone["sequence", str(path)], path.name


def test_all_our_fmus_alive_at_once_give_each_its_own_numbers(fmpy_venv, fmus, alone, tmp_path):
    paths = list(fmus.values())
    results = run(fmpy_venv, "together", [*paths, *paths], tmp_path)  # two instances of each
    for path, rows in zip([*paths, *paths], results):
        assert rows == alone["together", str(path)], path.name


def test_a_changed_build_beside_this_build_runs_its_own_code(fmpy_venv, fmus, alone, changed_law, tmp_path):
    ours = fmus["APIDSMController"]
    assert alone["sequence", str(changed_law)] != alone["sequence", str(ours)]  # the change shows in the numbers
    results = run(fmpy_venv, "sequence", [ours, changed_law, ours, changed_law], tmp_path)
    assert results == [alone["sequence", str(ours)], alone["sequence", str(changed_law)]] * 2
    together = run(fmpy_venv, "together", [changed_law, ours], tmp_path)
    assert together == [alone["together", str(p)] for p in (changed_law, ours)]


def test_our_fmi2_and_fmi3_fmus_alive_at_once_give_each_its_fmi2_numbers(fmpy_venv, fmus, fmus3, alone, tmp_path):
    """All eight (the four in FMI 2.0 and the four in FMI 3.0) in one FMPy process, stepped
    interleaved: each FMI 3.0 FMU gives its FMI 2.0 twin's numbers alone, to the bit."""
    names = list(fmus)
    results = run(fmpy_venv, "together", [*(fmus[n] for n in names), *(fmus3[n] for n in names)], tmp_path)
    for name, rows in zip([*names, *names], results):
        assert rows == alone["together", str(fmus[name])], name


def test_every_pair_of_an_fmi2_and_an_fmi3_fmu_one_after_the_other_gives_the_fmi2_numbers(fmpy_venv, fmus, fmus3, alone, tmp_path):
    names = list(fmus)
    pairs = [(fmus[a], fmus3[b]) for a in names for b in names] + [(fmus3[a], fmus[b]) for a in names for b in names]
    paths = [p for pair in pairs for p in pair]
    results = run(fmpy_venv, "sequence", paths, tmp_path)
    for path, result in zip(paths, results):
        assert result == alone["sequence", str(fmus[path.stem])], path


@pytest.mark.parametrize("minor", ["3.10", "3.12", "3.13"])
def test_fmpy_on_another_python_runs_our_default_and_self_contained_fmus_two_at_once_with_our_numbers(
        fmus, self_contained_fmus, alone, minor, tmp_path):
    """A notebook user's FMPy on CPython 3.10, 3.12 or 3.13: our FMUs run on that interpreter (the
    default ones and the self-contained ones alike), plant and controller alive at once, and give
    the numbers they give on this one."""
    prefix = machines.require(minor)[minor]
    python = make_fmpy_venv(tmp_path / "venv", str(prefix / "bin" / f"python{minor}"))
    for chosen in (fmus, self_contained_fmus):
        pair = [chosen["TwoLinkArm"], chosen["APIDSMController"]]
        results = run(python, "together", pair, tmp_path)
        assert results == [alone["together", str(fmus[n])] for n in ("TwoLinkArm", "APIDSMController")]
