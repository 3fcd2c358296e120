"""Our FMUs on someone else's machine, imitated here (tests/machines.py): a machine whose only
CPython is 3.10, 3.12 or 3.13, placed where a user's machine has it (under /usr/local, on the
dynamic linker's path, a python3 on PATH), or one with no CPython at all; native hosts started
with nothing set; hosts that hold a Python of their own, of any version.

Expectations come from FMPy driving the default FMUs in this process (CPython of the build): the
same calls give the same numbers to the bit, whichever interpreter the FMU ended up in, and a
self-contained FMU gives the default FMU's numbers.
"""
import re
import sys
import zipfile
from pathlib import Path

import machines
import pytest
from native_hosts import fmpy_loop, fmpy_run, native_loop, native_run

NEWEST = int(re.search(r"#define NEWEST_MINOR (\d+)", (Path(__file__).parents[1] / "cosim/runtime/shim/python_host.inc").read_text())[1])

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the FMUs' own libraries are Linux's")]

ONLY = [("3.10", "library-path"), ("3.12", "usr-local"), ("3.13", "path")]
PLANT_CASE = ({"m2": 1.7, "payload_time": 0.1}, {"tau[1]": 20.0, "tau[2]": -4.0}, ["q[1]", "q[2]", "qdot[1]", "qdot[2]"])
BROKEN = {"PYTHONHOME": "/nonexistent/home", "PYTHONPATH": "/nonexistent/path", "PYTHONSTARTUP": "/nonexistent/startup.py"}


@pytest.fixture(scope="module")
def apidsm_loop(fmus):
    return fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"])


@pytest.fixture(scope="module")
def plant_rows(fmus):
    return fmpy_run(fmus["TwoLinkArm"], *PLANT_CASE)


def rows_of(done):
    return [[float(x) for x in line.split()] for line in done.stdout.splitlines() if line[:1].isdigit()]


@pytest.mark.parametrize("minor, way", ONLY)
def test_on_a_machine_whose_only_cpython_is_another_version_a_c_host_runs_plant_and_controller_with_our_numbers(
        loop_host, fmus, apidsm_loop, minor, way):
    machines.require(minor)
    rows, done = native_loop(loop_host, fmus["TwoLinkArm"], fmus["APIDSMController"], machine={"keep": minor, "way": way})
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows[0] == apidsm_loop


def test_on_a_machine_without_any_cpython_a_c_host_runs_the_self_contained_fmus_with_the_default_fmus_numbers(
        loop_host, self_contained_fmus, apidsm_loop):
    machines.require()
    rows, done = native_loop(loop_host, self_contained_fmus["TwoLinkArm"], self_contained_fmus["APIDSMController"], loops=2,
                             thread="thread", free="controller-first", machine={"keep": None})
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows[0] == apidsm_loop and rows[1] == apidsm_loop


def test_on_a_machine_without_any_cpython_a_default_fmu_says_what_it_looked_for_and_the_ways_out(host, fmus):
    machines.require()
    done = native_run(host, fmus["TwoLinkArm"], *PLANT_CASE, {}, machine={"keep": None})
    assert done.returncode == 2, done.stderr  # fmi_host's exit for a refused call: no crash
    message = next(line for line in done.stderr.splitlines() if "status=4 logStatusFatal" in line)  # fmi2Fatal
    assert "this FMU runs its model in CPython 3.10 or newer and found none on this machine" in message
    assert "/usr/local/lib" in message and "the dynamic linker's path" in message and "beside each python3 on PATH" in message
    assert "Install CPython 3.10 or newer" in message and "cosim build --self-contained" in message
    assert "refused" not in message  # nothing was there to refuse
    assert f"it looked for libpython3.{sys.version_info.minor} (the build's) and libpython3.{NEWEST} to 3.10" in message


def test_on_a_machine_without_any_cpython_a_users_default_fmu_names_the_build_that_carries_one(host, tmp_path):
    """A model built with `cosim build-fmu` names that command's --self-contained as its way out,
    not the project's `cosim build`."""
    from cosim.toolchain.user import build_user_fmu

    machines.require()
    alice = Path(__file__).parent / "users" / "alice"
    scaler = build_user_fmu(alice / "Scaler.py", [alice / "model.py", alice / "offset.txt"], tmp_path)
    done = native_run(host, scaler, {}, {"u": 2.0}, ["y"], {}, machine={"keep": None})
    assert done.returncode == 2, done.stderr
    message = next(line for line in done.stderr.splitlines() if "status=4 logStatusFatal" in line)
    assert "found none on this machine" in message and "use a self-contained build of this FMU (cosim build-fmu --self-contained)" in message


def test_a_default_fmu_without_its_build_record_looks_for_no_version_first(host, fmus, tmp_path):
    """The build record (binaries/linux64/<id>.python.cfg) removed: the FMU still runs where a
    CPython is, and where none is it names no build's version (no "libpython3.0") among what it
    looked for."""
    machines.require()
    bare = tmp_path / "TwoLinkArm.fmu"
    with zipfile.ZipFile(fmus["TwoLinkArm"]) as src, zipfile.ZipFile(bare, "w") as dst:
        for item in src.infolist():
            if not item.filename.endswith(".python.cfg"):
                dst.writestr(item, src.read(item))
    assert native_run(host, bare, *PLANT_CASE, {}).returncode == 0
    done = native_run(host, bare, *PLANT_CASE, {}, machine={"keep": None})
    message = next(line for line in done.stderr.splitlines() if "status=4 logStatusFatal" in line)
    assert f"it looked for libpython3.{NEWEST} to 3.10 in the build's location (none recorded)" in message, message


def test_on_a_machine_whose_only_cpython_is_3_9_the_fmu_names_it_as_too_old(host, fmus):
    machines.require("3.9")
    done = native_run(host, fmus["TwoLinkArm"], *PLANT_CASE, {}, machine={"keep": "3.9", "way": "usr-local"})
    assert done.returncode == 2, done.stderr
    assert "refused: /usr/local/lib/libpython3.9.so.1.0 (Python 3.9." in done.stderr and "older than 3.10)" in done.stderr


@pytest.mark.parametrize("kind", ["default", "self-contained"])
def test_a_host_environment_with_a_broken_pythonhome_and_pythonpath_does_not_break_our_interpreter(
        host, fmus, self_contained_fmus, plant_rows, kind):
    """Set for some other Python, they are ignored by the interpreter our FMUs start."""
    machines.require("3.12")
    chosen = fmus if kind == "default" else self_contained_fmus
    done = native_run(host, chosen["TwoLinkArm"], *PLANT_CASE, BROKEN,
                      machine={"keep": "3.12" if kind == "default" else None, "way": "usr-local"})
    assert done.returncode == 0, done.stderr
    assert rows_of(done) == plant_rows


def without(fmu: Path, target: Path, dropped) -> Path:
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            if not dropped(item.filename):
                dst.writestr(item, src.read(item))
    return target


@pytest.mark.parametrize("part, why", [("lib/libpython", "not found"), ("/os.py", "no lib/python3.")])
def test_a_self_contained_fmu_whose_own_python_was_removed_says_so(host, self_contained_fmus, tmp_path, part, why):
    damaged = without(self_contained_fmus["TwoLinkArm"], tmp_path / "TwoLinkArm.fmu", lambda name: "/python/" in name and part in name)
    done = native_run(host, damaged, *PLANT_CASE, {})  # this machine's CPythons are all there: it must not take one
    assert done.returncode == 2, done.stderr
    message = next(line for line in done.stderr.splitlines() if "status=4 logStatusFatal" in line)  # fmi2Fatal
    assert "this self-contained FMU runs its model in the Python it carries, and that is missing or damaged" in message
    assert why in message and "extract the FMU again" in message


@pytest.fixture(scope="module")
def private_host(tmp_path_factory):
    from native_hosts import compile_host

    return compile_host(tmp_path_factory.mktemp("native"), "private_python_host")


@pytest.mark.parametrize("kind", ["default", "self-contained"])
@pytest.mark.parametrize("minor", ["3.10", "3.12", "3.13"])
def test_a_host_holding_its_own_private_python_runs_our_fmu_in_it_and_keeps_its_python(
        private_host, fmus, self_contained_fmus, plant_rows, minor, kind):
    """As MATLAB holds one: loaded RTLD_LOCAL, started, used before and after our FMU.  A second
    interpreter beside it would take over its symbols (its next extension import crashed the
    process: "free(): invalid pointer"); our FMU runs in the host's instead, and after it the
    host's Python imports extension modules and finalizes."""
    library = machines.require(minor)[minor] / "lib" / f"libpython{minor}.so.1.0"
    chosen = fmus if kind == "default" else self_contained_fmus
    done = native_run([private_host, library], chosen["TwoLinkArm"], *PLANT_CASE, {})
    assert done.returncode == 0, done.stdout[-1000:] + done.stderr[-2000:]
    assert rows_of(done) == plant_rows
    lines = done.stdout.splitlines()
    version = next(line for line in lines if line.endswith(" before")).split()[2]
    assert version.startswith(minor + ".")
    assert f"host Python {version} after: [1.5] {{\"a\": 1}}" in lines and lines[-1] == "finalized 0"


def test_a_host_holding_a_private_python_older_than_3_10_gets_a_clear_refusal(private_host, fmus):
    library = machines.require("3.9")["3.9"] / "lib" / "libpython3.9.so.1.0"
    done = native_run([private_host, library], fmus["TwoLinkArm"], *PLANT_CASE, {})
    assert done.returncode == 2, done.stdout[-1000:] + done.stderr[-2000:]
    assert "this process already runs Python 3.9." in done.stderr and "needs CPython 3.10 or newer" in done.stderr
    assert done.stdout.splitlines()[-1] == "finalized 0"  # and the host's Python is unharmed


@pytest.mark.parametrize("kind", ["default", "self-contained"])
@pytest.mark.parametrize("minor", ["3.10", "3.12", "3.13"])
def test_a_python_host_of_another_version_runs_our_fmus_on_its_own_interpreter(fmus, self_contained_fmus, plant_rows, minor, kind):
    """The standard library's ctypes in CPython 3.x -I -S: no FMPy, nothing of ours."""
    python = machines.require(minor)[minor] / "bin" / f"python{minor}"
    chosen = fmus if kind == "default" else self_contained_fmus
    host = [str(python), "-I", "-S", str(Path(__file__).parent / "native" / "stdlib_host.py")]
    done = native_run(host, chosen["TwoLinkArm"], *PLANT_CASE, {})
    assert done.returncode == 0, done.stderr[-2000:]
    assert rows_of(done) == plant_rows


def test_a_python_host_older_than_3_10_is_refused_with_its_version(fmus):
    python = machines.require("3.9")["3.9"] / "bin" / "python3.9"
    host = [str(python), "-I", "-S", str(Path(__file__).parent / "native" / "stdlib_host.py")]
    done = native_run(host, fmus["TwoLinkArm"], *PLANT_CASE, {})
    assert done.returncode != 0 and "fmi2Instantiate returned NULL" in done.stderr
    assert "this process already runs Python 3.9." in done.stderr


def test_a_self_contained_fmu_is_at_most_16_mb_and_carries_what_it_imports(self_contained_fmus):
    for name, path in self_contained_fmus.items():
        assert path.stat().st_size <= 16 * 2**20, (name, path.stat().st_size)
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
        stdlib = f"binaries/linux64/python/lib/python{sys.version_info.major}.{sys.version_info.minor}/"
        assert f"binaries/linux64/python/lib/libpython{sys.version_info.major}.{sys.version_info.minor}.so.1.0" in names
        for module in ("os.py", "dataclasses.py", "encodings/utf_8.py", "encodings/latin_1.py", "LICENSE.txt"):
            assert stdlib + module in names, (name, module)
        assert any(n.startswith(stdlib + "lib-dynload/math.") for n in names)  # an extension module, traced
        assert not any(n.startswith(stdlib + m) for n in names for m in ("tkinter/", "unittest/", "asyncio/", "sqlite3/"))


def host_env(*args, env=None):
    import os
    import subprocess

    return subprocess.run([sys.executable, "-m", "cosim", "host-env", *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=300)


def test_host_env_says_which_python_each_fmu_starts_in_a_native_host_here(fmus, self_contained_fmus):
    from cosim.toolchain.shim import LIBPYTHON_VARIABLE, libpython

    version = f"{sys.version_info.major}.{sys.version_info.minor}.{sys.version_info.micro}"
    done = host_env(fmus["TwoLinkArm"], self_contained_fmus["TwoLinkArm"])
    assert done.returncode == 0, done.stdout + done.stderr
    default, carried = [line for line in done.stdout.splitlines() if "a native host here starts" in line]
    assert f"CPython {version}, {libpython()}" in default
    assert f"the FMU's own CPython {version} (python/lib/{libpython().name})" in carried
    assert "its libraries are built for glibc 2.17 or newer" in default and "carries need glibc 2." not in default
    assert "its libraries are built for glibc 2.17 or newer" in carried and "the CPython and packages it carries need glibc 2." in carried
    assert done.stdout.count(": ok") == 2
    other = machines.require("3.12")["3.12"] / "lib" / "libpython3.12.so.1.0"
    done = host_env(fmus["TwoLinkArm"], env={LIBPYTHON_VARIABLE: str(other)})
    assert "a native host here starts CPython 3.12." in done.stdout and str(other) in done.stdout
    done = host_env(fmus["TwoLinkArm"], env={LIBPYTHON_VARIABLE: "/nonexistent/libpython3.12.so"})
    assert done.returncode == 1
    assert "a native host here gets: this FMU runs its model in CPython 3.10 or newer" in done.stdout


def test_host_env_says_an_fmu_not_of_ours_is_not_ours(fmus):
    from fmi_helpers import REFERENCE_FMUS

    other = REFERENCE_FMUS / "Dahlquist.fmu"
    if not other.exists():
        pytest.skip(f"the Reference FMUs are not here ({other})")
    done = host_env(other)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Dahlquist.fmu: not built by this project" in done.stdout and "check: Dahlquist" not in done.stdout


def test_cosim_run_takes_a_folder_of_self_contained_fmus_like_the_default_ones(fmus, self_contained_fmus, tmp_path):
    from cosim.cli import main as cosim

    outputs = {}
    for kind, chosen in (("default", fmus), ("self-contained", self_contained_fmus)):
        outputs[kind] = tmp_path / f"{kind}.csv"
        folder = str(next(iter(chosen.values())).parent)
        assert cosim(["run", "--fmu-dir", folder, "--stop-time", "0.5", "--quiet", "--output", str(outputs[kind])]) == 0
    assert outputs["default"].read_bytes() == outputs["self-contained"].read_bytes()


def test_each_fmus_documentation_says_what_it_needs_on_the_target_machine(fmus, self_contained_fmus):
    for kind, chosen in (("default", fmus), ("self-contained", self_contained_fmus)):
        for name, path in chosen.items():
            with zipfile.ZipFile(path) as z:
                page = z.read("documentation/index.html").decode()
            assert "What it needs on the target machine" in page and "glibc 2.17 or newer on x86_64 (binaries/linux64/)" in page
            if kind == "default":
                assert "Windows x86_64 (binaries/win64/): CPython 3.10 or newer installed" in page, name
                assert "CPython 3.10 or newer with its shared library" in page and "cosim build --self-contained" in page
            else:
                assert "nothing: it carries its own CPython" in page and "nothing: it carries python.org's CPython 3.13" in page, name
