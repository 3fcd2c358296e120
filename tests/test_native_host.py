"""Native hosts: C programs (tests/native/*.c, compiled here with the system compiler) load our
FMUs with dlopen and drive them through the C API, as Simulink, Dymola or OMSimulator do, started
as a user starts a tool: under ``env -i``, nothing set.  The FMUs bring their own Python
(status_shim.c) and give FMPy's numbers to the bit: one FMU alone, and a plant with a controller
in one process, freed in either order, terminated or not, two instances of each at once, stepped
from the thread that instantiated them or another.  Where no fitting libpython is to be found the
failure is a clear fmi2Instantiate error.  And a Python host made of the standard library alone,
in the base interpreter without site-packages, gets the same numbers too."""
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from cosim.toolchain.hostenv import native_environment
from cosim.toolchain.shim import LIBPYTHON_VARIABLE, _fmi_headers
from fmi_helpers import Instance

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the host is written for Linux (dlopen, linux64)")
STEPS, STEP = 300, 1e-3


NOTHING_SET: dict[str, str] = {}  # the environment of `env -i`


def compile_host(folder: Path, name: str) -> Path:
    compiler = shlex.split(os.environ.get("CC", "cc"))
    assert shutil.which(compiler[0]), "a C compiler is needed (set CC)"
    exe = folder / name
    source = Path(__file__).parent / "native" / f"{name}.c"
    subprocess.run([*compiler, "-O2", "-Wall", "-Werror", "-I", str(_fmi_headers()), str(source), "-o", str(exe), "-ldl", "-lpthread"],
                   check=True)
    return exe


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return compile_host(tmp_path_factory.mktemp("native"), "fmi_host")


@pytest.fixture(scope="module")
def loop_host(tmp_path_factory):
    return compile_host(tmp_path_factory.mktemp("native"), "loop_host")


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
    try:
        for k in range(STEPS + 1):
            t = k * STEP
            inst.set_reals(list(inputs), list(inputs.values()))
            rows.append([t, *inst.get(outputs)])
            if k < STEPS:
                inst.fmu.doStep(t, STEP)
    finally:
        inst.free()
    return rows


CASES = {
    "TwoLinkArm": ({"m2": 1.7, "payload_time": 0.1}, {"tau[1]": 20.0, "tau[2]": -4.0}, ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]),
    "APIDSMController": ({"zeta": 0.3}, {"q[1]": 0.45, "q[2]": 1.4, "qdot[1]": 0.1, "qdot[2]": 0.0}, ["tau[1]", "tau[2]", "a_hat[0]", "s[2]"]),
}


@pytest.mark.parametrize("name", list(CASES))
def test_a_c_program_with_nothing_set_runs_the_fmu_and_gets_fmpys_numbers(host, fmus, name):
    parameters, inputs, outputs = CASES[name]
    done = native_run(host, fmus[name], parameters, inputs, outputs, NOTHING_SET)
    assert done.returncode == 0, done.stderr
    native = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert len(native) == STEPS + 1
    assert native == fmpy_run(fmus[name], parameters, inputs, outputs)


def test_with_the_host_env_variables_a_c_program_gets_fmpys_numbers_too(host, fmus):
    """`cosim host-env` stays for unusual setups: a preloaded libpython that nobody started yet."""
    parameters, inputs, outputs = CASES["TwoLinkArm"]
    done = native_run(host, fmus["TwoLinkArm"], parameters, inputs, outputs, native_environment())
    assert done.returncode == 0, done.stderr
    assert [[float(x) for x in line.split()] for line in done.stdout.splitlines()] == fmpy_run(fmus["TwoLinkArm"], parameters, inputs, outputs)


@pytest.mark.parametrize("name", list(CASES))
def test_a_bare_interpreter_without_this_project_or_fmpy_runs_the_fmu_and_gets_fmpys_numbers(fmus, name):
    """The base interpreter in isolated mode without site-packages (-I -S): the standard library
    only, as `cosim host-env` promises; the host is tests/native/stdlib_host.py (ctypes)."""
    from cosim.toolchain.hostenv import base_python

    parameters, inputs, outputs = CASES[name]
    host = [base_python(), "-I", "-S", str(Path(__file__).parent / "native" / "stdlib_host.py")]
    done = native_run(host, fmus[name], parameters, inputs, outputs, dict(os.environ))
    assert done.returncode == 0, done.stderr
    assert [[float(x) for x in line.split()] for line in done.stdout.splitlines()] == fmpy_run(fmus[name], parameters, inputs, outputs)


@pytest.mark.parametrize("override", ["/nonexistent/libpython3.so", "/lib/x86_64-linux-gnu/libc.so.6"])
def test_without_a_fitting_libpython_instantiate_fails_with_a_message_naming_what_it_tried(host, fmus, override):
    done = native_run(host, fmus["TwoLinkArm"], {}, {}, ["q[1]"], {LIBPYTHON_VARIABLE: override})
    assert done.returncode == 2, done.stderr  # the host's own "bad status" exit: no crash
    assert "fmi2Instantiate returned NULL" in done.stderr
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    message = next(line for line in done.stderr.splitlines() if "libpython" in line)
    assert override in message and f"Python {version}" in message and LIBPYTHON_VARIABLE in message


def test_a_libpython_of_another_version_is_refused_by_name(host, fmus, tmp_path):
    """A libpython that loads but is not the version the FMU was built for is named with its version."""
    others = [p for p in Path("/usr/lib/x86_64-linux-gnu").glob("libpython3.*.so.1.0")
              if not p.name.startswith(f"libpython{sys.version_info.major}.{sys.version_info.minor}.")]
    if not others:
        pytest.skip("no libpython of another version on this machine")
    done = native_run(host, fmus["TwoLinkArm"], {}, {}, ["q[1]"], {LIBPYTHON_VARIABLE: str(others[0])})
    assert done.returncode == 2
    assert f"{others[0]} (Python 3." in done.stderr


PLANT_OUT = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")
TORQUE = ("tau[1]", "tau[2]")
LOOP_STEPS = 2500  # through the payload pick-up at 2 s


def fmpy_loop(plant_fmu, ctrl_fmu):
    """The reference: the same calls in the same order through FMPy in this process."""
    plant, ctrl = Instance(plant_fmu, "plant").initialize(), Instance(ctrl_fmu, "controller").initialize()
    rows = []
    try:
        for k in range(LOOP_STEPS + 1):
            t = k * STEP
            ctrl.set_reals(PLANT_OUT, plant.get(PLANT_OUT))
            plant.set_reals(TORQUE, ctrl.get(TORQUE))
            rows.append([t, *plant.get(PLANT_OUT), *ctrl.get(TORQUE)])
            if k < LOOP_STEPS:
                plant.fmu.doStep(t, STEP)
                ctrl.fmu.doStep(t, STEP)
    finally:
        plant.free()
        ctrl.free()
    return rows


def native_loop(loop_host, plant_fmu, ctrl_fmu, free="plant-first", loops=1, thread="main", terminate="terminate", env=None):
    """Run the closed loop in the C host; returns (rows of each loop, completed process)."""
    mds = [read_model_description(str(f)) for f in (plant_fmu, ctrl_fmu)]
    pvr, cvr = ({v.name: v.valueReference for v in md.modelVariables} for md in mds)
    args = [f"pc:{pvr[n]}={cvr[n]}" for n in PLANT_OUT] + [f"cp:{cvr[n]}={pvr[n]}" for n in TORQUE]
    args += [f"po:{pvr[n]}" for n in PLANT_OUT] + [f"co:{cvr[n]}" for n in TORQUE]
    dirs = [extract(str(f)) for f in (plant_fmu, ctrl_fmu)]
    try:
        ids = [(d, md.coSimulation.modelIdentifier, md.guid) for d, md in zip(dirs, mds)]
        done = subprocess.run([str(loop_host), *ids[0], *ids[1], str(LOOP_STEPS), repr(STEP), free, str(loops), thread, terminate, *args],
                              capture_output=True, text=True, env=NOTHING_SET if env is None else env, timeout=300, cwd=dirs[0])
    finally:
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)
    rows = [[] for _ in range(loops)]
    for line in done.stdout.splitlines():
        loop, *values = line.split()
        rows[int(loop)].append([float(x) for x in values])
    return rows, done


@pytest.fixture(scope="module")
def apidsm_loop(fmus):
    return fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"])


@pytest.mark.parametrize("free", ["plant-first", "controller-first"])
@pytest.mark.parametrize("terminate", ["terminate", "no-terminate"])
def test_a_plant_and_a_controller_in_one_native_process_give_fmpys_numbers_freed_in_either_order(loop_host, fmus, apidsm_loop, free, terminate):
    rows, done = native_loop(loop_host, fmus["TwoLinkArm"], fmus["APIDSMController"], free=free, terminate=terminate)
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows[0] == apidsm_loop


@pytest.mark.parametrize("thread", ["main", "thread"])
def test_two_instances_of_each_fmu_in_one_native_process_each_give_fmpys_numbers(loop_host, fmus, apidsm_loop, thread):
    rows, done = native_loop(loop_host, fmus["TwoLinkArm"], fmus["APIDSMController"], loops=2, thread=thread, free="controller-first")
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows[0] == apidsm_loop and rows[1] == apidsm_loop


@pytest.mark.parametrize("law", ["ITSMController", "ANFTSMController"])
def test_every_controller_runs_beside_the_plant_in_a_native_process(loop_host, fmus, law):
    rows, done = native_loop(loop_host, fmus["TwoLinkArm"], fmus[law], free="plant-first")
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows[0] == fmpy_loop(fmus["TwoLinkArm"], fmus[law])
