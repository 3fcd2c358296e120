"""A native host: a C program (tests/native/fmi_host.c, compiled here with the system compiler)
loads an FMU with dlopen and drives it through the C API, as Simulink or Dymola do.  With the
environment `cosim host-env` prints it gets fmpy's numbers to the bit; without it, it fails the
documented way (pythonfmu's library cannot resolve libpython's symbols).  And a Python host made
of the standard library alone, in the base interpreter without site-packages, gets them too:
the FMUs run where neither this project nor FMPy is installed."""
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from cosim.hostenv import native_environment
from cosim.shim import _fmi_headers
from fmi_helpers import Instance

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the host is written for Linux (dlopen, linux64)")
STEPS, STEP = 300, 1e-3


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    compiler = shlex.split(os.environ.get("CC", "cc"))
    assert shutil.which(compiler[0]), "a C compiler is needed (set CC)"
    exe = tmp_path_factory.mktemp("native") / "fmi_host"
    source = Path(__file__).parent / "native" / "fmi_host.c"
    subprocess.run([*compiler, "-O2", "-Wall", "-Werror", "-I", str(_fmi_headers()), str(source), "-o", str(exe), "-ldl"], check=True)
    return exe


def native_run(host, fmu, parameters, inputs, outputs, env):
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [f"p:{vr[k]}={v!r}" for k, v in parameters.items()] + [f"i:{vr[k]}={v!r}" for k, v in inputs.items()]
    args += [f"o:{vr[k]}" for k in outputs]
    unzip = extract(str(fmu))
    try:
        command = [str(host)] if isinstance(host, (str, Path)) else list(host)
        done = subprocess.run([*command, unzip, md.coSimulation.modelIdentifier, md.guid, str(STEPS), repr(STEP), *args],
                              capture_output=True, text=True, env=env, timeout=120, cwd=unzip)  # away from the project
    finally:
        shutil.rmtree(unzip, ignore_errors=True)
    return done


def fmpy_run(fmu, parameters, inputs, outputs):
    inst = Instance(fmu, "fmpy").initialize(parameters)
    rows = []
    for k in range(STEPS + 1):
        t = k * STEP
        inst.set_reals(list(inputs), list(inputs.values()))
        rows.append([t, *inst.get(outputs)])
        if k < STEPS:
            inst.fmu.doStep(t, STEP)
    inst.free()
    return rows


CASES = {
    "TwoLinkArm": ({"m2": 1.7, "payload_time": 0.1}, {"tau[1]": 20.0, "tau[2]": -4.0}, ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]),
    "APIDSMController": ({"zeta": 0.3}, {"q[1]": 0.45, "q[2]": 1.4, "qdot[1]": 0.1, "qdot[2]": 0.0}, ["tau[1]", "tau[2]", "a_hat[0]", "s[2]"]),
}


@pytest.mark.parametrize("name", list(CASES))
def test_a_c_program_runs_the_fmu_and_gets_fmpys_numbers(host, fmus, name):
    parameters, inputs, outputs = CASES[name]
    env = {**os.environ, **native_environment()}
    done = native_run(host, fmus[name], parameters, inputs, outputs, env)
    assert done.returncode == 0, done.stderr
    native = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert len(native) == STEPS + 1
    assert native == fmpy_run(fmus[name], parameters, inputs, outputs)


@pytest.mark.parametrize("name", list(CASES))
def test_a_bare_interpreter_without_this_project_or_fmpy_runs_the_fmu_and_gets_fmpys_numbers(fmus, name):
    """The base interpreter in isolated mode without site-packages (-I -S): the standard library
    only, as `cosim host-env` promises; the host is tests/native/stdlib_host.py (ctypes)."""
    from cosim.hostenv import base_python

    parameters, inputs, outputs = CASES[name]
    host = [base_python(), "-I", "-S", str(Path(__file__).parent / "native" / "stdlib_host.py")]
    done = native_run(host, fmus[name], parameters, inputs, outputs, dict(os.environ))
    assert done.returncode == 0, done.stderr
    assert [[float(x) for x in line.split()] for line in done.stdout.splitlines()] == fmpy_run(fmus[name], parameters, inputs, outputs)


def test_without_libpython_preloaded_the_failure_is_the_documented_one(host, fmus):
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    done = native_run(host, fmus["TwoLinkArm"], {}, {}, ["q[1]"], env)
    assert done.returncode == 2
    assert "undefined symbol: _Py" in done.stderr and "fmi2Instantiate returned NULL" in done.stderr
