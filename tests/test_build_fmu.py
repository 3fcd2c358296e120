"""`cosim build-fmu`: anyone's pythonfmu model (tests/users/: a script whose class is pythonfmu's
own Fmi2Slave, nothing of this project, with a helper module and a data file) built on our
libraries.  Judged by numbers computed here by hand, through FMPy alone, in one process with
another user's FMU that has a module of the same name, by fmusim under ``env -i`` (a native host,
nothing set), as FMI 3.0, with its requirements (--requirements: cosim/toolchain/requirements.py),
and by its refusals."""
import csv
import json
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from fmi_helpers import Instance, shared_tool
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from wheels import requirements_file, wheel

from cosim.master.errors import UsageError
from cosim.toolchain.user import build_user_fmu

USERS = Path(__file__).parent / "users"
ALICE, BOB = USERS / "alice", USERS / "bob"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("users")
    return {"Scaler": build_user_fmu(ALICE / "Scaler.py", [ALICE / "model.py", ALICE / "offset.txt"], out),
            "Ramp": build_user_fmu(BOB / "Ramp.py", [BOB / "model.py"], out)}


def test_a_users_model_builds_valid_and_gives_its_numbers_in_fmpy(built):
    for path in built.values():
        assert validate_fmu(str(path)) == []
    scaler = simulate_fmu(str(built["Scaler"]), stop_time=0.02, output_interval=0.01, start_values={"u": 2.0})
    assert [tuple(row) for row in scaler][1:] == [(0.01, 6.5), (0.02, 6.5)]  # 3 u + 0.5, after the first step
    ramp = simulate_fmu(str(built["Ramp"]), stop_time=0.02, output_interval=0.01)
    assert [tuple(row) for row in ramp][1:] == [(0.01, -0.02), (0.02, -0.04)]


def test_two_users_modules_of_one_name_stay_each_their_own_in_one_process(built):
    """Both FMUs bundle a module model.py; alive at once in one process, each runs its own."""
    scaler, ramp = instances = [Instance(path, name).initialize() for name, path in built.items()]
    for k in range(3):
        for instance in instances:
            instance.fmu.doStep(k * 0.1, 0.1)
    assert scaler.get(["y"]) == [3.5] and ramp.get(["y"]) == [pytest.approx(-0.6, abs=1e-15)]
    for instance in instances:
        instance.fmu.terminate()
        instance.free()


def test_the_command_line_builds_it_and_runs_it(tmp_path):
    """Paths as a user types them, relative to the folder the command runs in."""
    import shutil

    shutil.copytree(ALICE, tmp_path / "alice")
    done = subprocess.run([sys.executable, "-m", "cosim", "build-fmu", "alice/Scaler.py", "alice/model.py", "alice/offset.txt",
                           "--out", "out"], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str((tmp_path / "out" / "Scaler.fmu").resolve())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["alice", "out"] and sorted(p.name for p in (tmp_path / "alice").iterdir()) == \
        ["Scaler.py", "model.py", "offset.txt"]
    ran = subprocess.run([sys.executable, "-m", "cosim", "run", "out/Scaler.fmu", "--stop-time", "0.02", "--step", "0.01",
                          "--set", "Scaler.u=2"], capture_output=True, text=True, cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    assert "Scaler.y  6.5" in ran.stdout


@pytest.mark.slow  # a native host in a process of its own
def test_fmusim_with_nothing_set_runs_a_users_fmu(built, tmp_path):
    fmusim = shared_tool("fmusim")
    if not fmusim.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"fmusim is not here ({fmusim} is absent, or this is not Linux)")
    done = subprocess.run(["env", "-i", str(fmusim), "--interface-type", "cs", "--stop-time", "0.02", "--output-interval", "0.01",
                           "--start-value", "u", "2", "--output-file", "out.csv", str(built["Scaler"])],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = list(csv.reader((tmp_path / "out.csv").open()))
    assert [[float(x) for x in row] for row in rows[2:]] == [[0.01, 6.5], [0.02, 6.5]]


@pytest.mark.slow  # builds a self-contained FMU, runs a native host on an imitated machine
def test_a_self_contained_users_fmu_runs_in_fmusim_on_a_machine_without_python(tmp_path):
    import machines

    fmusim = shared_tool("fmusim")
    if not fmusim.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"fmusim is not here ({fmusim} is absent, or this is not Linux)")
    if machines.why_not():
        pytest.skip(machines.why_not())
    path = build_user_fmu(ALICE / "Scaler.py", [ALICE / "model.py", ALICE / "offset.txt"], tmp_path, self_contained=True)
    done = machines.run([str(fmusim), "--interface-type", "cs", "--stop-time", "0.02", "--output-interval", "0.01", "--start-value", "u",
                         "2", "--output-file", "out.csv", str(path)], keep=None, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = list(csv.reader((tmp_path / "out.csv").open()))
    assert [[float(x) for x in row] for row in rows[2:]] == [[0.01, 6.5], [0.02, 6.5]]


def test_arch_builds_an_fmi2_fmu_for_an_arm_board_and_target_python_goes_only_with_self_contained_and_arch(tmp_path):
    import zipfile

    path = build_user_fmu(ALICE / "Scaler.py", [ALICE / "model.py", ALICE / "offset.txt"], tmp_path, arch="aarch64")
    with zipfile.ZipFile(path) as z:
        library = z.read("binaries/linux64/Scaler.so")
    assert library[:4] == b"\x7fELF" and int.from_bytes(library[18:20], "little") == 183  # EM_AARCH64
    for options in ({"target_python": "/x/libpython3.11.so.1.0"}, {"target_python": "/x/libpython3.11.so.1.0", "self_contained": True}):
        with pytest.raises(UsageError, match="--target-python names the CPython a self-contained FMU carries for another machine: it "
                                              "goes with --self-contained and --arch"):
            build_user_fmu(ALICE / "Scaler.py", [ALICE / "model.py", ALICE / "offset.txt"], tmp_path / "refused", **options)
    assert not (tmp_path / "refused").exists() or list((tmp_path / "refused").iterdir()) == []


def test_both_standards_name_this_project_and_the_builder_of_the_description_as_their_generation_tool(built, tmp_path, fmus):
    from importlib.metadata import version

    import pythonfmu

    ours = f"apidsm-cosim {version('apidsm-cosim')} (description by PythonFMU {pythonfmu.__version__})"
    three = build_user_fmu(ALICE / "Scaler.py", [ALICE / "model.py", ALICE / "offset.txt"], tmp_path, fmi_version=3)
    for path in (built["Scaler"], three, fmus["TwoLinkArm"]):
        assert read_model_description(str(path)).generationTool == ours, path


def test_the_same_script_builds_as_fmi3(tmp_path):
    path = build_user_fmu(ALICE / "Scaler.py", [ALICE / "model.py", ALICE / "offset.txt"], tmp_path, fmi_version=3)
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0" and validate_fmu(str(path)) == []
    result = simulate_fmu(str(path), stop_time=0.02, output_interval=0.01, start_values={"u": 2.0})
    assert [tuple(row) for row in result][1:] == [(0.01, 6.5), (0.02, 6.5)]


@pytest.mark.parametrize("script, files, words", [
    ("nope.py", [], "model script 'nope.py' does not exist"),
    (str(ALICE / "offset.txt"), [], "must be a Python file"),
    (str(ALICE / "Scaler.py"), [str(ALICE / "Scaler.py")], "is the model script itself"),
    (str(ALICE / "Scaler.py"), [str(ALICE / "gone.py")], "does not exist"),
    (str(ALICE / "model.py"), [], "No child class of Fmi2Slave"),
])
def test_what_cannot_be_built_is_refused_with_the_reason(tmp_path, script, files, words):
    with pytest.raises(UsageError, match=words):
        build_user_fmu(script, files, tmp_path)
    assert list(tmp_path.glob("*.fmu")) == []


IMPORT_FORMS = {  # how a script reaches its helper: (the import, the call of gain, the files beside it)
    "import model": ("import model", "model.gain(self.u)", {"model.py": "def gain(u):\n    return 3.0 * u\n"}),
    "import pkg.sub as s": ("import tools.sub as s", "s.gain(self.u)", {
        "tools/__init__.py": "from . import sub  # noqa: F401 (a relative import inside the package)\n",
        "tools/sub.py": "from .scale import FACTOR\n\n\ndef gain(u):\n    return FACTOR * u\n",
        "tools/scale.py": "FACTOR = 3.0\n"}),
    "import pkg.sub": ("import tools.sub", "tools.sub.gain(self.u)", {
        "tools/__init__.py": "", "tools/sub.py": "import tools.scale\n\n\ndef gain(u):\n    return tools.scale.FACTOR * u\n",
        "tools/scale.py": "FACTOR = 3.0\n"}),
    "importlib.import_module": ("import importlib", 'importlib.import_module("model").gain(self.u)',
                                {"model.py": "def gain(u):\n    return 3.0 * u\n"}),
}


@pytest.mark.parametrize("form", IMPORT_FORMS)
def test_every_import_form_of_a_helper_reaches_the_fmus_own_copy_beside_another_users_module_of_that_name(tmp_path, form,
                                                                                                        monkeypatch):
    """alice's Scaler with its helper imported as Python allows, and bob's Ramp with a module
    model.py of his own reached by a plain ``import model``: built, then alive at once in this
    process (which has a module ``model`` of its own too), each computes with its own."""
    import types

    statement, call, files = IMPORT_FORMS[form]
    src = tmp_path / "alice"
    for name, text in files.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(text)
    script = (ALICE / "Scaler.py").read_text().replace("from model import gain", statement).replace("gain(self.u)", call)
    (src / "Scaler.py").write_text(script)
    (tmp_path / "bob").mkdir()
    (tmp_path / "bob" / "model.py").write_text((BOB / "model.py").read_text())
    (tmp_path / "bob" / "Ramp.py").write_text((BOB / "Ramp.py").read_text().replace("from model import slope", "import model")
                                              .replace("slope()", "model.slope()"))
    tops = sorted({src / name.split("/")[0] for name in files})
    paths = {"Scaler": build_user_fmu(src / "Scaler.py", [*tops, ALICE / "offset.txt"], tmp_path / "out"),
             "Ramp": build_user_fmu(tmp_path / "bob" / "Ramp.py", [tmp_path / "bob" / "model.py"], tmp_path / "out")}
    monkeypatch.setitem(sys.modules, "model", types.ModuleType("model"))  # the host's own module of that name stays the host's
    scaler, ramp = instances = [Instance(path, name).initialize() for name, path in paths.items()]
    scaler.set_reals(["u"], [2.0])
    for instance in instances:
        instance.fmu.doStep(0.0, 0.1)
    assert scaler.get(["y"]) == [6.5] and ramp.get(["y"]) == [pytest.approx(-0.2, abs=1e-15)]
    for instance in instances:
        instance.fmu.terminate()
        instance.free()


def test_a_renamed_model_is_refused(tmp_path):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "model.py").write_text("def gain(u):\n    return u\n")
    renamed = (ALICE / "Scaler.py").read_text().replace("super().__init__(**kwargs)", "super().__init__(**kwargs)\n        self.modelName = 'Other'")
    (tmp_path / "src" / "Scaler.py").write_text(renamed)
    with pytest.raises(UsageError, match="the model is named 'Other'"):
        build_user_fmu(tmp_path / "src" / "Scaler.py", [tmp_path / "src" / "model.py", ALICE / "offset.txt"], tmp_path / "out")
    assert list((tmp_path / "out").glob("*.fmu")) == []


CAROL = USERS / "carol"


@pytest.fixture(scope="module")
def talkers(tmp_path_factory):
    out = tmp_path_factory.mktemp("carol")
    return {version: build_user_fmu(CAROL / "Talker.py", [CAROL / "checks.py"], out / str(version), fmi_version=version)
            for version in (2, 3)}


def talk(path, version, logging_on, categories, inputs):
    """Talker stepped once per input in ``inputs``, through FMPy: [(the step's status, [(status,
    category, message) said during it])]."""
    import ctypes

    from fmpy.fmi1 import FMICallException

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    said = []
    if version == 2:
        from fmi_helpers import callbacks_saying
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        callbacks = callbacks_saying([])
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message:
                                                  said.append((status, category.decode(), message.decode().replace("%%", "%"))))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Talker", instanceName="carol")
        fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        set_u, step = (lambda u: fmu.setReal([vr["u"]], [u])), (lambda t: fmu.fmi2DoStep(fmu.component, t, 0.1, True))
    else:
        from fmpy.fmi3 import FMU3Slave

        def logged(env, status, category, message):
            said.append((status, category.decode(), message.decode()))

        fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Talker", instanceName="carol")
        fmu.instantiate(loggingOn=logging_on, logMessage=logged)
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        set_u = lambda u: fmu.setFloat64([vr["u"]], [u])  # noqa: E731
        flags = [ctypes.c_bool() for _ in range(3)]  # eventHandlingNeeded, terminateSimulation, earlyReturn
        step = lambda t: fmu.fmi3DoStep(fmu.component, t, 0.1, True, *map(ctypes.byref, flags), ctypes.byref(ctypes.c_double()))  # noqa: E731
    if categories is not None:
        fmu.setDebugLogging(True, categories)
    steps = []
    for k, u in enumerate(inputs):
        said.clear()
        try:
            set_u(u)
            status = step(0.1 * k)
        except FMICallException as exc:
            status = exc.status
        steps.append((status, list(said)))
    fmu.freeInstance()
    return steps


@pytest.mark.parametrize("version", [2, 3])
def test_a_users_python_logging_reaches_the_fmi_logger_with_its_level_as_category(talkers, version):
    """The model's own loggers (its script's and its helper module's, by __name__) reach the
    host's logger during the call that emitted them: the level as the category, the message's
    status fmi2OK below WARNING and fmi2Warning from it, a tag that is no status of the step
    (pythonfmu's rule: the step answered True is fmi2OK, and an ERROR record fails nothing); with
    logging off, nothing from a step that succeeds; with categories chosen, those only; the
    modelDescription names the five categories."""
    md = read_model_description(str(talkers[version]))
    assert {"DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL"} <= {c.name for c in md.logCategories}
    assert validate_fmu(str(talkers[version])) == []
    steps = talk(talkers[version], version, True, None, [0.5, 1.5, 2.5])
    assert steps[0] == (0, [(0, "DEBUG", "step at t = 0 s"), (0, "INFO", "u = 0.5")])
    assert steps[1] == (0, [(0, "DEBUG", "step at t = 0.1 s"), (0, "INFO", "u = 1.5"), (1, "WARNING", "u = 1.5 is above 1")])
    assert steps[2][0] == 0 and steps[2][1][-1] == (1, "ERROR", "u = 2.5 is above 2")
    quiet = talk(talkers[version], version, False, None, [0.5, 2.5])
    assert quiet == [(0, []), (0, [])]
    chosen = talk(talkers[version], version, False, ["INFO", "ERROR"], [2.5])
    assert chosen == [(0, [(0, "INFO", "u = 2.5"), (1, "ERROR", "u = 2.5 is above 2")])]


@pytest.mark.parametrize("version", [2, 3])
def test_a_users_exception_is_an_error_with_its_traceback_and_the_process_logging_is_untouched(talkers, version):
    """The model's exception (from its helper module) is fmi2Error / fmi3Error with the traceback
    as Python prints it, and what would go on simulating is refused (the next input); loading the FMU adds no handler to the
    process's root logger, and a record of the process's own outside any call reaches no FMU."""
    import logging

    root = logging.getLogger()
    handlers = list(root.handlers)
    steps = talk(talkers[version], version, False, None, [-1.0, 0.5])
    (status, said), (then, refused) = steps
    assert status == 3 and then == 3
    error = said[-1][2]
    assert said[-1][:2] == (3, "logStatusError")
    first = f"fmi{version}DoStep: the slave raised ValueError: u = -1.0 is negative"  # FMI 3.0's call named in an FMI 3.0 FMU
    assert error.startswith(first + "\nTraceback (most recent call last):\n")
    assert 'raise ValueError(f"u = {u} is negative")' in error and error.endswith("ValueError: u = -1.0 is negative")
    reset, restore, set_u = (("fmi2Reset", "fmi2SetFMUstate", "fmi2SetReal") if version == 2 else
                             ("fmi3Reset", "fmi3SetFMUState", "fmi3SetFloat64"))
    assert refused[-1][2] == (f"{set_u} refused: the instance is in error since {first} (call {reset}, or {restore} with a state "
                              "saved before the error)")
    assert root.handlers == handlers


@pytest.mark.slow  # a native host in a process of its own
def test_in_fmusim_with_nothing_set_a_users_warning_and_traceback_are_printed(talkers, tmp_path):
    """fmusim (a native host, env -i) prints what the model's logging said when it turns logging
    on, and runs on past the warning (the step answered True is fmi2OK, pythonfmu's rule); with
    logging off it prints nothing of a step that succeeds, and the exception's traceback always."""
    fmusim = shared_tool("fmusim")
    if not fmusim.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"fmusim is not here ({fmusim} is absent, or this is not Linux)")

    def run(u, *options):
        return subprocess.run(["env", "-i", str(fmusim), "--interface-type", "cs", "--stop-time", "0.02", "--output-interval", "0.01",
                               "--start-value", "u", str(u), *options, "--output-file", "out.csv", str(talkers[2])],
                              cwd=tmp_path, capture_output=True, text=True, timeout=300)

    warned = run(1.5, "--logging-on")
    assert warned.returncode == 0 and "[Warning] u = 1.5 is above 1" in warned.stdout + warned.stderr, warned
    assert (tmp_path / "out.csv").read_text().count("\n") == 4  # the header and t = 0, 0.01, 0.02
    quiet = run(1.5)
    assert quiet.returncode == 0 and "above 1" not in quiet.stdout + quiet.stderr, quiet
    failed = run(-1)
    said = failed.stdout + failed.stderr
    assert failed.returncode != 0 and "[Error] fmi2DoStep: the slave raised ValueError: u = -1.0 is negative\nTraceback" in said
    assert re.search(r'_lib/checks\.py", line 9, in check\n    raise ValueError', said), said


DAVE = USERS / "dave"


@pytest.fixture(scope="module")
def requirements(tmp_path_factory):
    """requirements.txt naming tinyunits, a pure-Python package made here."""
    return requirements_file(tmp_path_factory.mktemp("requirements"))


@pytest.fixture(scope="module")
def daves(requirements, tmp_path_factory):
    out = tmp_path_factory.mktemp("dave")
    return {"Scale": build_user_fmu(DAVE / "Scale.py", [], out, requirements=requirements),
            "Norm": build_user_fmu(DAVE / "Norm.py", [], out, requirements=requirements, site_packages=True)}


def test_a_pure_python_requirement_is_carried_and_a_compiled_one_refused_with_the_way_out(daves, requirements, tmp_path):
    import zipfile

    with zipfile.ZipFile(daves["Scale"]) as archive:
        names = archive.namelist()
        assert "resources/site-packages/tinyunits/__init__.py" in names
        assert archive.read("resources/sys_path.txt").decode().splitlines()[1:] == ["site-packages"]
    with zipfile.ZipFile(daves["Norm"]) as archive:
        listed = archive.read("resources/sys_path.txt").decode().splitlines()[1:]
    assert listed[0] == "site-packages" and listed[1] == f"3.{sys.version_info.minor} {__import__('numpy').__file__.rsplit('/numpy/', 1)[0]}"
    compiled = wheel(tmp_path, "tinyfast", {"tinyfast/__init__.py": b"", "tinyfast/_speed.cpython-311-x86_64-linux-gnu.so": b"\x7fELF"})
    (tmp_path / "requirements.txt").write_text(f"{compiled.name}\n")
    with pytest.raises(UsageError, match=r"hold compiled code \(tinyfast/_speed\.cpython-311-x86_64-linux-gnu\.so\), which runs only "
                                         r"in the CPython it was built for.*build with --self-contained to carry them for the Pythons it "
                                         r"carries, or .* build with --site-packages"):
        build_user_fmu(DAVE / "Scale.py", [], tmp_path / "out", requirements=tmp_path / "requirements.txt")
    with pytest.raises(UsageError, match=r"requirements file .* does not exist"):
        build_user_fmu(DAVE / "Scale.py", [], tmp_path / "out", requirements=tmp_path / "absent.txt")
    if sys.platform.startswith("linux") and sysconfig.get_platform() == "linux-x86_64":  # a wheel for this CPython only
        here = f"cp3{sys.version_info.minor}"
        only = wheel(tmp_path, "tinyonly", {"tinyonly/__init__.py": b"", f"tinyonly/_x.{here}-x86_64-linux-gnu.so": b"\x7fELF"},
                     tag=f"{here}-{here}-linux_x86_64")
        (tmp_path / "only.txt").write_text(f"{only.name}\n")
        with pytest.raises(UsageError, match=r"the requirements of .*only\.txt' cannot be installed for CPython 3\.13 on win-amd64 "
                                             r"\(binary wheels only\): .*is not a supported wheel on this platform"):
            build_user_fmu(DAVE / "Scale.py", [], tmp_path / "out", requirements=tmp_path / "only.txt", self_contained=True)
    with pytest.raises(UsageError, match=r"--site-packages takes this machine's installed packages .* choose one"):
        build_user_fmu(DAVE / "Norm.py", [], tmp_path / "out", site_packages=True, self_contained=True)
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


@pytest.mark.slow  # native hosts in processes of their own
def test_in_native_hosts_with_nothing_set_the_carried_package_and_numpy_from_the_site_packages_load(daves, tmp_path):
    """fmusim under env -i: Scale imports tinyunits from its FMU; Norm imports NumPy from the
    building machine's site-packages, in the interpreter our front starts, which loads libpython
    for the whole process (RTLD_GLOBAL): NumPy's extension modules, which link no libpython,
    resolve against it (PythonFMU #152's 'undefined symbol: PyObject_SelfIter' is their failure to,
    where libpython was loaded privately)."""
    fmusim = shared_tool("fmusim")
    if not fmusim.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"fmusim is not here ({fmusim} is absent, or this is not Linux)")
    for name, y in (("Scale", 2000.0), ("Norm", 6000.0)):
        out = tmp_path / f"{name}.csv"
        done = subprocess.run(["env", "-i", str(fmusim), "--interface-type", "cs", "--stop-time", "0.02", "--output-interval", "0.01",
                               "--start-value", "u", "2", "--output-file", str(out), str(daves[name])],
                              cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr
        rows = list(csv.reader(out.open()))
        assert [[float(x) for x in row] for row in rows[2:]] == [[0.01, y], [0.02, y]], name


@pytest.mark.slow  # compiles a native host, runs it in a process of its own
def test_numpy_in_a_users_fmu_runs_in_a_host_that_loaded_its_libpython_privately(daves, tmp_path):
    """PythonFMU #152 where it happens: a host holding a libpython it loaded with RTLD_LOCAL (as
    MATLAB does), so that NumPy's extension modules, which link no libpython, cannot resolve
    'PyObject_SelfIter' against it.  Our front finds that libpython among the loaded ones and
    makes its symbols global before the model runs: NumPy imports, the numbers are right, and the
    host's own Python goes on and finalizes."""
    import sysconfig

    from native_hosts import compile_host, native_run

    if not sys.platform.startswith("linux"):
        pytest.skip("the private host is a Linux program")
    library = Path(sysconfig.get_config_var("LIBDIR")) / (sysconfig.get_config_var("INSTSONAME") or "")
    if not library.is_file() or ".so" not in library.name:
        pytest.skip(f"this CPython has no shared libpython ({library})")
    host = compile_host(tmp_path, "private_python_host")
    done = native_run([host, library], daves["Norm"], {}, {"u": 2.0}, ["y"], {})
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines() if line[:1].isdigit()]
    assert rows[1:3] == [[0.001, 6000.0], [0.002, 6000.0]]
    assert done.stdout.splitlines()[-1] == "finalized 0"


@pytest.mark.slow  # another CPython, in a process of its own
@pytest.mark.parametrize("minor", ["3.10", "3.13"])
def test_a_carried_pure_python_requirement_serves_another_cpython(daves, minor):
    """The FMU's own tinyunits in a CPython other than the building one (the standard library's
    ctypes as the host, -I -S: nothing installed, nothing of ours)."""
    import machines
    from native_hosts import native_run

    python = machines.require(minor)[minor] / "bin" / f"python{minor}"
    host = [str(python), "-I", "-S", str(Path(__file__).parent / "native" / "stdlib_host.py")]
    done = native_run(host, daves["Scale"], {}, {"u": 2.0}, ["y"], {})
    assert done.returncode == 0, done.stderr[-2000:]
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert rows[1:3] == [[0.001, 2000.0], [0.002, 2000.0]]


USERS_TOGETHER = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
jobs = json.loads(sys.argv[1])  # [(path, {input: value}, [outputs])]
slaves = []
for i, (path, inputs, outputs) in enumerate(jobs):
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{i}")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    slaves.append((fmu, [vr[n] for n in inputs], list(inputs.values()), [vr[n] for n in outputs], []))
for k in range(5):
    for fmu, ivr, ivals, ovr, rows in slaves:
        if ivr:
            fmu.setReal(ivr, ivals)
        fmu.doStep(k * 0.01, 0.01)
        rows.append(fmu.getReal(ovr))
for fmu, *_ in slaves:
    fmu.terminate()
    fmu.freeInstance()
print(json.dumps([rows for *_, rows in slaves]))
"""


@pytest.mark.slow  # a virtual environment of its own
def test_users_fmus_alive_at_once_in_an_fmpy_only_environment_give_their_numbers(fmpy_venv, built, talkers, daves, tmp_path):
    """A notebook user's FMPy, nothing of this project nor pythonfmu: alice's and bob's FMUs (a
    module model.py each), carol's Talker and dave's Scale (its package from the FMU), two
    instances of each, stepped interleaved: each gives the numbers computed here by hand."""
    from fmpy_venv import clean_environment

    jobs = [(str(built["Scaler"]), {"u": 2.0}, ["y"]), (str(built["Ramp"]), {}, ["y"]), (str(talkers[2]), {"u": 0.5}, ["y"]),
            (str(daves["Scale"]), {"u": 2.0}, ["y"])] * 2
    done = subprocess.run([str(fmpy_venv), "-c", USERS_TOGETHER, json.dumps(jobs)], capture_output=True, text=True, cwd=tmp_path,
                          env=clean_environment(), timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    results = json.loads(done.stdout.strip().splitlines()[-1])
    expected = [[6.5] * 5, [-0.02 * (k + 1) for k in range(5)], [0.005 * (k + 1) for k in range(5)], [2000.0] * 5] * 2
    assert len(results) == len(expected)
    for got, want in zip(results, expected):
        assert [y for (y,) in got] == pytest.approx(want, abs=1e-15)


def assert_scale_loads(edited: Path, loads: bool) -> None:
    """Scale as edited gives y = 2000 for u = 2 in FMPy, in a process of its own (a slave's module
    and sys.path stay with the process), or fails to instantiate for want of tinyunits."""
    code = ("import sys; from fmpy import simulate_fmu; "
            "print(simulate_fmu(sys.argv[1], stop_time=0.01, output_interval=0.01, start_values={'u': 2.0})['y'][-1])")
    done = subprocess.run([sys.executable, "-c", code, str(edited)], capture_output=True, text=True, cwd=edited.parent)
    if loads:
        assert done.returncode == 0 and float(done.stdout.split()[-1]) == 2000.0, done.stderr[-2000:]
    else:
        assert done.returncode != 0 and "No module named 'tinyunits'" in done.stdout + done.stderr


@pytest.mark.parametrize("listed_minor, loads", [(sys.version_info.minor, True), (sys.version_info.minor + 1, False)])
def test_a_folder_listed_for_a_cpython_version_serves_that_version_only(daves, tmp_path, listed_minor, loads):
    """resources/sys_path.txt's "3.M /folder" (--site-packages) is taken by a CPython 3.M only:
    Scale without its carried site-packages, its tinyunits in a folder listed for this Python's
    version, loads; listed for another version, it fails to instantiate for want of tinyunits."""
    import zipfile

    folder = tmp_path / "elsewhere" / "tinyunits"
    folder.mkdir(parents=True)
    (folder / "__init__.py").write_text("MILLI = 1e-3\n")
    edited = tmp_path / "Scale.fmu"
    with zipfile.ZipFile(daves["Scale"]) as src, zipfile.ZipFile(edited, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("resources/site-packages/"):
                data = src.read(item)
                if item.filename == "resources/sys_path.txt":
                    data = f"3.{listed_minor} {folder.parent}\n".encode()
                dst.writestr(item, data)
    assert_scale_loads(edited, loads)


@pytest.mark.parametrize("folder, loads", [(f"cp3{sys.version_info.minor}-{sysconfig.get_platform()}", True),
                                           (f"cp3{sys.version_info.minor + 1}-{sysconfig.get_platform()}", False),
                                           (f"cp3{sys.version_info.minor}-win-amd64", False)])
def test_a_folder_listed_with_python_is_the_running_cpythons_and_platforms_own(daves, tmp_path, folder, loads):
    """"site-packages/{python}" in resources/sys_path.txt (a self-contained FMU's compiled
    requirements) is site-packages/cp3M-<platform> of the CPython and platform the slave runs in:
    Scale with its tinyunits moved into this Python's folder loads; in another version's or
    another platform's, it fails to instantiate for want of tinyunits."""
    import zipfile

    edited = tmp_path / "Scale.fmu"
    with zipfile.ZipFile(daves["Scale"]) as src, zipfile.ZipFile(edited, "w") as dst:
        for item in src.infolist():
            data, name = src.read(item), item.filename
            if name == "resources/sys_path.txt":
                data = b"site-packages/{python}\n"
            name = name.replace("resources/site-packages/", f"resources/site-packages/{folder}/")
            dst.writestr(name, data)
    assert_scale_loads(edited, loads)


@pytest.mark.slow  # pip fetches NumPy for two Pythons; fmusim runs on an imitated machine
def test_a_self_contained_fmu_carries_numpy_for_each_of_its_pythons_and_runs_where_no_python_is(self_contained_norm, tmp_path):
    """Compiled requirements in a self-contained FMU: NumPy as pip installs it for the Linux
    CPython and for the Windows one the FMU carries, each in its folder, the glibc its
    extension modules need within the floor the FMU states; fmusim on a machine with no Python
    runs the model on the carried NumPy."""
    import zipfile

    import machines

    from cosim.toolchain.hostenv import glibc_floor
    from cosim.toolchain.shim import MACHINE

    here = f"resources/site-packages/cp3{sys.version_info.minor}-linux-{MACHINE}"
    with zipfile.ZipFile(self_contained_norm) as z:
        names = z.namelist()
        listed = z.read("resources/sys_path.txt").decode().splitlines()[1:]
        config = z.read("binaries/linux64/Norm.python.cfg").decode()
        extensions = {n: z.read(n) for n in names if n.startswith(here) and ".so" in n}
    assert listed == ["site-packages/{python}"]
    assert {f"{here}/numpy/__init__.py", f"{here}/tinyunits/__init__.py", "resources/site-packages/cp313-win-amd64/tinyunits/__init__.py"} <= set(names)
    assert any(n.startswith("resources/site-packages/cp313-win-amd64/numpy/") and n.endswith(".pyd") for n in names)
    assert not [n for n in names if n.startswith(("resources/site-packages/numpy/", "resources/site-packages/tinyunits/"))]
    needed = tuple(int(x) for x in glibc_floor(extensions).split("."))
    stated = tuple(int(x) for x in re.search(r"glibc_floor=([\d.]+)", config).group(1).split("."))
    assert extensions and needed <= stated
    fmusim = shared_tool("fmusim")
    if not fmusim.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"fmusim is not here ({fmusim} is absent, or this is not Linux)")
    if machines.why_not():
        pytest.skip(machines.why_not())
    done = machines.run([str(fmusim), "--interface-type", "cs", "--stop-time", "0.02", "--output-interval", "0.01", "--start-value", "u",
                         "2", "--output-file", "out.csv", str(self_contained_norm)], keep=None, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = list(csv.reader((tmp_path / "out.csv").open()))
    assert [[float(x) for x in row] for row in rows[2:]] == [[0.01, 6000.0], [0.02, 6000.0]]


def test_a_model_that_cannot_be_made_is_a_null_instance_with_its_traceback_and_the_host_goes_on(built, tmp_path):
    """alice's Scaler with its data file taken out of the FMU: its __init__ raises, so
    fmi2Instantiate returns NULL with the exception and its traceback in the log (the status
    fmi2Error); the process then runs her complete FMU as if nothing had happened, on this thread
    and another."""
    import threading
    import zipfile

    from fmi_helpers import callbacks_saying

    broken = tmp_path / "Scaler.fmu"
    with zipfile.ZipFile(built["Scaler"]) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            if item.filename != "resources/offset.txt":
                dst.writestr(item, src.read(item))
    md = read_model_description(str(broken))
    said = []
    callbacks = callbacks_saying(said)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(broken)), modelIdentifier="Scaler", instanceName="broken")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=callbacks)
    status, message = said[-1]
    assert status == 3 and message.startswith("fmi2Instantiate: the slave raised FileNotFoundError: ")
    assert "offset.txt" in message and "Traceback (most recent call last)" in message and "in __init__" in message
    results = []

    def run():
        results.append(simulate_fmu(str(built["Scaler"]), stop_time=0.02, output_interval=0.01, start_values={"u": 2.0})["y"][-1])

    run()
    other = threading.Thread(target=run)
    other.start()
    other.join(60)
    assert results == [6.5, 6.5]


@pytest.mark.parametrize("version", [2, 3])
def test_a_users_string_parameter_is_read_and_set(talkers, version):
    """carol's greeting, a String through the slave's own get_string/set_string: read as built,
    set in initialization mode, read back; several at once keep each its own."""
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(talkers[version]))
    vr = {v.name: v.valueReference for v in md.modelVariables}["greeting"]
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid=md.guid, unzipDirectory=extract(str(talkers[version])), modelIdentifier="Talker", instanceName="s")
    fmu.instantiate()
    if version == 2:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0)
    def read(*vrs):  # FMPy gives FMI 2.0's as bytes, FMI 3.0's as str
        return [v.decode() if isinstance(v, bytes) else v for v in fmu.getString(list(vrs))]

    assert read(vr) == ["hello"]
    fmu.setString([vr], ["grüß dich"])
    fmu.exitInitializationMode()
    assert read(vr, vr) == ["grüß dich", "grüß dich"]
    fmu.freeInstance()


ODD_MESSAGES = '''
import types

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Odd(Fmi2Slave):
    """Queues messages of its own making: one without a status, one whose status is no number."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.log_queue.append(types.SimpleNamespace(msg="without a status", category="odd"))
        self.log_queue.append(types.SimpleNamespace(msg="with a word for a status", category="odd", status="bad"))
        return True
'''


def odd_fmu(tmp_path: Path, source: str):
    """(FMPy's FMU2Slave, the list its logger appends (status, message) to, the callbacks to keep
    alive) of the FMU built from the script ``source`` of a model named Odd, not yet instantiated."""
    from fmi_helpers import callbacks_saying

    (tmp_path / "Odd.py").write_text(source)
    path = build_user_fmu(tmp_path / "Odd.py", [], tmp_path / "out")
    md = read_model_description(str(path))
    said = []
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Odd", instanceName="odd")
    return fmu, said, callbacks_saying(said)


def test_a_message_the_slave_queued_without_a_usable_status_reaches_the_host_as_an_error(tmp_path):
    """The slave library reads whatever the slave queues (a foreign slave may queue objects of its
    own): a message with no status, or one that is no number, is an fmi2Error message; the call
    says what the step answered (pythonfmu's rule)."""
    fmu, said, callbacks = odd_fmu(tmp_path, ODD_MESSAGES)
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert fmu.fmi2DoStep(fmu.component, 0.0, 0.1, True) == 0 and said[-2:] == [(3, "without a status"), (3, "with a word for a status")]
    fmu.freeInstance()


NO_LAYOUT = ODD_MESSAGES.replace("class Odd(Fmi2Slave):", "class Odd(Fmi2Slave):\n    def _fmi_layout(self):\n        raise RuntimeError(\"no layout\")\n")


def test_a_slave_whose_fast_path_cannot_describe_itself_is_not_made_and_says_why(tmp_path):
    """A slave offering the slave library's fast path (_fmi_layout) that raises: the instantiation
    fails with the traceback, and the host goes on."""
    fmu, said, callbacks = odd_fmu(tmp_path, NO_LAYOUT)
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=callbacks)
    assert said and said[-1][0] == 3 and said[-1][1].startswith("fmi2Instantiate: the slave raised RuntimeError: no layout\nTraceback")
    fmu.freeLibrary()


SYS_PATH_GROWTH = r"""
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
before = list(sys.path)
md = read_model_description(sys.argv[1])
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
fmu.instantiate()
print([p.rsplit("/resources", 1)[-1] for p in sys.path if p not in before])
fmu.freeInstance()
"""


def test_blank_lines_and_comments_of_sys_path_txt_add_nothing_to_sys_path(daves, tmp_path):
    """Scale's resources/sys_path.txt with a blank line, a comment and its folder: the resources
    folder and the listed one are all that sys.path gains (a blank line is no folder, not even the
    resources folder again)."""
    import zipfile

    edited = tmp_path / "Scale.fmu"
    with zipfile.ZipFile(daves["Scale"]) as src, zipfile.ZipFile(edited, "w") as dst:
        for item in src.infolist():
            data = b"\n# a comment\n\nsite-packages\n" if item.filename == "resources/sys_path.txt" else src.read(item)
            dst.writestr(item, data)
    done = subprocess.run([sys.executable, "-c", SYS_PATH_GROWTH, str(edited)], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "['', '/site-packages']"


MISCOUNTED = ODD_MESSAGES.replace("class Odd(Fmi2Slave):", "class Odd(Fmi2Slave):\n    def get_real(self, vrs):\n        return [0.0] * (len(vrs) + 1)\n")


def test_a_slave_that_answers_a_read_with_the_wrong_number_of_values_is_an_error_that_says_so(tmp_path):
    from fmpy.fmi1 import FMICallException

    fmu, said, callbacks = odd_fmu(tmp_path, MISCOUNTED)
    fmu.instantiate(callbacks=callbacks)
    with pytest.raises(FMICallException) as info:
        fmu.getReal([0])
    assert info.value.status == 3
    assert said[-1][0] == 3 and said[-1][1].startswith("fmi2GetReal: the slave raised TypeError: get_real returned 2 values for 1 value "
                                                        "references\n")
    fmu.freeInstance()
