import os
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.toolchain.build import build_all

# Only benchmarks/mutation_score.py sets this: each mutant runs the tests in a new process, and
# building the FMUs there for every mutant would take most of the run.  The suite never does.
PREBUILT = os.environ.get("COSIM_TEST_PREBUILT_FMUS")


@pytest.fixture(autouse=True)
def c_loop_loaded_anew(monkeypatch):
    """Each test meets the C loop's library as cosim.master.native loads and declares it, not as an
    earlier test of the process left it (it is loaded once per process and kept)."""
    from cosim.master import native

    monkeypatch.setattr(native, "_loaded", None)
    monkeypatch.setattr(native, "_csv", [])
    monkeypatch.setattr(native, "_threads", {})


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """All four FMUs, built once per test session from the sources; {model name: path}."""
    if PREBUILT:
        return {path.stem: path for path in sorted(Path(PREBUILT, "fmus").glob("*.fmu"))}
    out = tmp_path_factory.mktemp("fmus")
    return {path.stem: path for path in build_all(out)}


@pytest.fixture(scope="session")
def fmu_dir(fmus) -> str:
    """The folder of the four FMUs built for this session."""
    return str(next(iter(fmus.values())).parent)


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory):
    """Small FMUs that are not ours (a gain, an integrator, one that misbehaves on purpose, one
    whose state restore is broken, one that takes its process down), built
    on the same glue and with the same FMI 2.0 front; {name: path}."""
    from fmi_helpers import TOY_FMUS as names

    from cosim.toolchain.build import build_script

    if PREBUILT:
        return {name: Path(PREBUILT, "toys", f"{name}.fmu") for name in names}
    out = tmp_path_factory.mktemp("toys")
    here = Path(__file__).parent / "slaves"
    return {name: build_script(here / f"{name}.py", out, canGetAndSetFMUstate=True) for name in names}


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory):
    """All four FMUs in FMI 3.0 (cosim build --fmi-version 3), built once per session; {model name: path}."""
    if PREBUILT and Path(PREBUILT, "fmi3").is_dir():
        return {path.stem: path for path in sorted(Path(PREBUILT, "fmi3").glob("*.fmu"))}
    out = tmp_path_factory.mktemp("fmus3")
    return {path.stem: path for path in build_all(out, fmi_version=3)}


@pytest.fixture(scope="session")
def toy_fmus3(tmp_path_factory):
    """The toy slaves of toy_fmus as FMI 3.0 FMUs, on our FMI 3.0 library; {name: path}."""
    from fmi_helpers import TOY_FMUS as names

    from cosim.toolchain.build import build_script, targets

    if PREBUILT and Path(PREBUILT, "toys3").is_dir():
        return {name: Path(PREBUILT, "toys3", f"{name}.fmu") for name in names}
    out = tmp_path_factory.mktemp("toys3")
    here = Path(__file__).parent / "slaves"
    return {name: build_script(here / f"{name}.py", out, targets(3), canGetAndSetFMUstate=True) for name in names}


@pytest.fixture(scope="session")
def foreign3(tmp_path_factory):
    """FMI 3.0 test FMUs that are not ours (tests/fmi3_fmus.py): {"Types3": C, "Mirror3": PythonFMU3}."""
    from fmi3_fmus import build_mirror3, build_types3

    if PREBUILT and Path(PREBUILT, "foreign3").is_dir():
        return {name: Path(PREBUILT, "foreign3", f"{name}.fmu") for name in ("Types3", "Mirror3")}
    out = tmp_path_factory.mktemp("foreign3")
    return {"Types3": build_types3(out), "Mirror3": build_mirror3(out)}


@pytest.fixture(scope="session")
def host(tmp_path_factory):
    """tests/native/fmi_host.c compiled: a native host of one FMU."""
    from native_hosts import compile_host

    return compile_host(tmp_path_factory.mktemp("native"), "fmi_host")


@pytest.fixture(scope="session")
def loop_host(tmp_path_factory):
    """tests/native/loop_host.c compiled: a native host of a plant and a controller in one process."""
    from native_hosts import compile_host

    return compile_host(tmp_path_factory.mktemp("native"), "loop_host")


@pytest.fixture(scope="session")
def self_contained_fmus(tmp_path_factory):
    """All four FMUs, self-contained (cosim build --self-contained), built once per session."""
    if PREBUILT and Path(PREBUILT, "self-contained").is_dir():
        return {path.stem: path for path in sorted(Path(PREBUILT, "self-contained").glob("*.fmu"))}
    out = tmp_path_factory.mktemp("self-contained")
    return {path.stem: path for path in build_all(out, self_contained=True)}


@pytest.fixture(scope="session")
def self_contained_fmus3(tmp_path_factory):
    """All four FMUs in FMI 3.0 and self-contained, built once per session."""
    out = tmp_path_factory.mktemp("self-contained3")
    return {path.stem: path for path in build_all(out, self_contained=True, fmi_version=3)}


@pytest.fixture
def new_instance():
    """Makes fmi_helpers.Instance objects and frees every one at teardown, whatever the outcome."""
    from fmi_helpers import Instance

    made = []

    def make(*args, **kwargs):
        made.append(Instance(*args, **kwargs))
        return made[-1]

    yield make
    for inst in made:
        inst.free()


@pytest.fixture(params=["C loop", "Python loop"])
def each_loop(request, monkeypatch):
    """Runs a test once with the master's C loop and once with its Python loop (as on a machine
    without a C compiler): the two must make the same calls and give the same results.  The C
    loop's run must have run in it: a system the C loop does not serve (a recorded output that is
    not Float64) would take the Python loop unseen, so its absence fails the test."""
    from cosim.master import loops, native

    if request.param == "C loop":
        run, why = native.library()
        assert run is not None, why
        entered = []

        def noted(name: str):
            body = getattr(loops, name)
            return lambda *args: entered.append(name) or body(*args)

        for name in ("c_loop", "plan_loop", "algorithm_loop"):
            monkeypatch.setattr(loops, name, noted(name))
        yield request.param
        assert not entered or "c_loop" in entered, f"this test's runs took {set(entered)}, never the C loop"
    else:
        monkeypatch.setattr(native, "library", lambda: (None, "no C loop (the test's choice)"))
        yield request.param


@pytest.fixture
def cosim():
    """``cosim(*args, cwd, umask=None, env=None)``: the command line, ``python -m cosim ARGS``, run to
    its end in a process of its own (as a user runs it), its output captured as text."""
    def run(*args, cwd, umask=None, env=None, timeout=600):
        return subprocess.run([sys.executable, "-m", "cosim", *map(str, args)], capture_output=True, text=True, cwd=cwd, env=env,
                              timeout=timeout, preexec_fn=(lambda: os.umask(umask)) if umask is not None else None)

    return run


@pytest.fixture
def start():
    """``start(args, cwd, tmp)``: the command line started and left running (for signals), its
    temporary files in ``tmp``, its output piped; any still running at teardown is killed.  It
    starts with SIGINT as a terminal's foreground job has it, even when the tests run where SIGINT
    is ignored (a background job, nohup): the command line rightly keeps an inherited SIG_IGN."""
    import signal

    started = []

    def begin(args, cwd, tmp, **popen):
        env = {**os.environ, "TMPDIR": str(tmp)}
        popen.setdefault("preexec_fn", lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        started.append(subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=cwd, env=env, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True, **popen))
        return started[-1]

    yield begin
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


@pytest.fixture(scope="session")
def fmpy_venv(tmp_path_factory):
    """A virtual environment with FMPy and nothing of this project, of this Python (fmpy_venv.py)."""
    import sys

    from fmpy_venv import make_fmpy_venv

    return make_fmpy_venv(tmp_path_factory.mktemp("fmpy-only") / "venv", getattr(sys, "_base_executable", sys.executable))


@pytest.fixture(scope="session")
def self_contained_norm(tmp_path_factory):
    """dave's Norm built self-contained with its requirements, NumPy among them: NumPy carried for
    the Linux CPython and the Windows one the FMU carries (wheels.NUMPY; pip fetches them)."""
    from pathlib import Path

    from wheels import NUMPY, requirements_file

    from cosim.toolchain.user import build_user_fmu

    folder = tmp_path_factory.mktemp("norm-self-contained")
    return build_user_fmu(Path(__file__).parent / "users" / "dave" / "Norm.py", [], folder / "out", self_contained=True,
                          requirements=requirements_file(folder, NUMPY))
