"""Native hosts: C programs (tests/native/*.c, compiled here with the system compiler) load our
FMUs with dlopen and drive them through the C API, as Simulink, Dymola or OMSimulator do, started
as a user starts a tool: under ``env -i``, nothing set.  The FMUs bring their own Python
(fmi2_front.c) and give FMPy's numbers to the bit: one FMU alone, and a plant with a controller
in one process, freed in either order, terminated or not, two instances of each at once, stepped
from the thread that instantiated them or another.  Where no fitting libpython is to be found the
failure is a clear fmi2Instantiate error; a libpython of another version (3.10 or newer) serves
as well (tests/test_other_machines.py imitates machines that have only such one, or none).  And a Python host made of the standard library alone,
in the base interpreter without site-packages, gets the same numbers too."""
import os
import sys
from pathlib import Path

import machines
import pytest
from native_hosts import NOTHING_SET, STEPS, fmpy_loop, fmpy_run, native_loop, native_run

from cosim.toolchain.hostenv import native_environment
from cosim.toolchain.shim import LIBPYTHON_VARIABLE

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the host is written for Linux (dlopen, linux64)")]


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
    assert "files of the FMU left open: 0\n" in done.stderr, done.stderr  # what it read of its folder, closed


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
def test_an_override_that_names_no_libpython_fails_instantiate_with_a_message_naming_it(host, fmus, override):
    done = native_run(host, fmus["TwoLinkArm"], {}, {}, ["q[1]"], {LIBPYTHON_VARIABLE: override})
    assert done.returncode == 2, done.stderr  # the host's own "bad status" exit: no crash
    assert "fmi2Instantiate returned NULL" in done.stderr
    message = next(line for line in done.stderr.splitlines() if "libpython" in line)
    assert f"{LIBPYTHON_VARIABLE} names {override} ({'not found' if 'nonexistent' in override else 'not a libpython'})" in message
    assert "CPython 3.10 or newer" in message


def test_an_override_naming_a_libpython_older_than_3_10_is_refused_with_its_version(host, fmus):
    old = machines.require("3.9")["3.9"] / "lib" / "libpython3.9.so.1.0"
    done = native_run(host, fmus["TwoLinkArm"], {}, {}, ["q[1]"], {LIBPYTHON_VARIABLE: str(old)})
    assert done.returncode == 2
    assert f"{old} (Python 3.9." in done.stderr and "older than 3.10" in done.stderr


@pytest.mark.parametrize("minor", ["3.10", "3.12", "3.13"])
def test_an_override_naming_a_libpython_of_another_version_runs_the_fmu_with_fmpys_numbers(host, fmus, minor):
    library = machines.require(minor)[minor] / "lib" / f"libpython{minor}.so.1.0"
    parameters, inputs, outputs = CASES["APIDSMController"]
    done = native_run(host, fmus["APIDSMController"], parameters, inputs, outputs, {LIBPYTHON_VARIABLE: str(library)})
    assert done.returncode == 0, done.stderr
    assert [[float(x) for x in line.split()] for line in done.stdout.splitlines()] == fmpy_run(fmus["APIDSMController"], parameters, inputs, outputs)


@pytest.fixture(scope="module")
def apidsm_loop(fmus):
    return fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"])


@pytest.mark.parametrize("free", ["plant-first", "controller-first"])
@pytest.mark.parametrize("terminate", ["terminate", "no-terminate"])
def test_a_plant_and_a_controller_in_one_native_process_give_fmpys_numbers_freed_in_either_order(loop_host, fmus, apidsm_loop, free, terminate):
    rows, done = native_loop(loop_host, fmus["TwoLinkArm"], fmus["APIDSMController"], free=free, terminate=terminate)
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows[0] == apidsm_loop


@pytest.mark.parametrize("thread", ["main", "thread", "threads"])
def test_two_instances_of_each_fmu_in_one_native_process_each_give_fmpys_numbers(loop_host, fmus, apidsm_loop, thread):
    """Two closed loops in one native process: on its main thread, on another, or (threads) each
    on a thread of its own at once, instantiated, stepped and freed there while the other runs,
    its plant's FMU state saved, restored and freed at every step."""
    rows, done = native_loop(loop_host, fmus["TwoLinkArm"], fmus["APIDSMController"], loops=2, thread=thread, free="controller-first")
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows[0] == apidsm_loop and rows[1] == apidsm_loop


@pytest.mark.parametrize("law", ["ITSMController", "ANFTSMController"])
def test_every_controller_runs_beside_the_plant_in_a_native_process(loop_host, fmus, law):
    rows, done = native_loop(loop_host, fmus["TwoLinkArm"], fmus[law], free="plant-first")
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows[0] == fmpy_loop(fmus["TwoLinkArm"], fmus[law])
