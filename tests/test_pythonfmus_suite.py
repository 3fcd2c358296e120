"""Other people's slaves, not ours: PythonFMU's own test suite (the one pythonfmu installs,
pythonfmu/tests) run with our builder in place of its own (tests/pythonfmu_suite/ours.py changes
only how the FMUs are built), and PythonFMU's examples (tests/pythonfmu_suite/examples, copied
unchanged) built by `cosim build-fmu` and run in FMPy, in an FMPy-only venv, in CPython 3.10 and
3.13, in fmusim under ``env -i`` and (self-contained) on a machine without Python, and in
OMSimulator's command line, with pythonfmu's numbers where pythonfmu's own build runs at all
(under Wine: tests/test_windows.py)."""
import csv
import subprocess
import sys
import tarfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from fmi_helpers import shared_tool
from fmpy import simulate_fmu

from cosim.toolchain.user import build_user_fmu

HERE = Path(__file__).parent / "pythonfmu_suite"
SUITE = ("test_integration.py", "test_multiple_fmus.py", "test_logger.py", "test_csvslave.py", "test_default_experiment.py")
SUITE3 = ("test_integration.py", "test_multiple_fmus.py", "test_logger.py")  # PythonFMU3's that build FMUs

pytestmark = pytest.mark.slow  # each builds many FMUs in processes of their own

# Where the suite's outcome with our builder differs from its outcome with pythonfmu's, and why:
# nowhere.  Our libraries keep pythonfmu's rules for a model's messages and statuses (a logged
# status tags its message, the call's status is what the method answered; with logging off a
# successful call says nothing), so every entry here would be a defect of ours.
OURS_DIFFER: dict[str, str] = {}


def outcomes(tmp_path: Path, ours: bool, package: str = "pythonfmu") -> dict[str, tuple[str, str]]:
    """{test: (passed | failed | skipped, the failure's message)} of ``package``'s suite
    (pythonfmu's, or PythonFMU3's), built by our builder or by the package's own."""
    import importlib

    tests = Path(importlib.import_module(package).__file__).parent / "tests"
    who = f"{package}-{'ours' if ours else 'theirs'}"
    report = tmp_path / f"{who}.xml"
    plugin = ["-p", "ours" if package == "pythonfmu" else "ours3"] if ours else []
    env = {"PYTHONPATH": f"{HERE}:{Path(__file__).parents[1]}", "PATH": "/usr/bin:/bin", "COSIM_SUITE_BUILT": str(tmp_path / "built.txt")}
    subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *plugin, f"--junitxml={report}",
                    "--basetemp", str(tmp_path / who), *(str(tests / t) for t in (SUITE if package == "pythonfmu" else SUITE3))],
                   cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    found = {}
    for case in ET.parse(report).iter("testcase"):
        name = f"{case.get('classname').rsplit('.', 1)[-1]}.py::{case.get('name')}"
        problem = next(iter(case), None)
        kind = "passed" if problem is None else "skipped" if problem.tag == "skipped" else "failed"
        found[name] = (kind, (problem.get("message") or "") if problem is not None else "")
    return found


def test_pythonfmus_own_tests_give_with_our_builder_what_they_give_with_theirs(tmp_path):
    """Every test of the suite has the outcome it has with pythonfmu's own builder (OURS_DIFFER
    names none that differs), the logging tests (a message of every status, fmi2Fatal included,
    logged from a do_step that returns True) included."""
    theirs, ours = outcomes(tmp_path, ours=False), outcomes(tmp_path, ours=True)
    assert set(ours) == set(theirs) and len(ours) >= 19, (sorted(ours), sorted(theirs))
    assert sum(kind == "passed" for kind, _ in theirs.values()) >= 18  # the suite runs here (one fails on today's FMPy: below)
    assert {t for t in ours if "test_logger" in t or "test_log_categories" in t} and \
        all(ours[t][0] == "passed" for t in ours if "test_logger" in t or "test_log_categories" in t)
    differing = {}
    for test, (kind, message) in ours.items():
        key = test if test in OURS_DIFFER else test.split("::")[-1]
        if key in OURS_DIFFER:
            assert kind == "failed" and OURS_DIFFER[key] in message and theirs[test][0] == "passed", (test, kind, message)
            differing[test] = message
        else:
            assert kind == theirs[test][0], (test, ours[test], theirs[test])
    assert len(differing) == len(OURS_DIFFER)
    import zipfile

    built = (tmp_path / "built.txt").read_text().split()
    assert len(built) >= 10  # every FMU of the run with our builder is ours: our slave library beside our front
    for fmu in built:
        with zipfile.ZipFile(fmu) as archive:
            assert any(n.endswith(".python.so") for n in archive.namelist()), fmu
    # on either builder: FMPy 0.3.2x reads the DefaultExperiment's values as strings, which the suite compares as floats
    assert theirs["test_default_experiment.py::test_default_experiment"][0] == "failed"


# Where PythonFMU3's suite differs with our builder, and why: what our FMI 3.0 library does not
# serve, refused when the FMU is built (or, for a model of both interfaces, left out of it), where
# PythonFMU3's own library serves it.  Limits of ours, not defects of theirs.
OURS_DIFFER3 = {
    "test_integration_demo_MX": "the model is a Model Exchange one only",
    "test_integration_solve_MX": "the model is a Model Exchange one only",
    "test_integration_demo_CS_MX": 'FMI type "ModelExchange" is not supported by the FMU',  # built for co-simulation only
    "test_integration_get_array": "imports 'numpy', which the FMU would not carry",  # and an array, which it would refuse next
}


def test_pythonfmu3s_own_tests_give_with_our_builder_what_they_give_with_theirs_but_for_model_exchange_and_arrays(tmp_path):
    theirs, ours = outcomes(tmp_path, False, "pythonfmu3"), outcomes(tmp_path, True, "pythonfmu3")
    assert set(ours) == set(theirs) and len(ours) >= 17, (sorted(ours), sorted(theirs))
    assert sum(kind == "passed" for kind, _ in theirs.values()) >= 15
    for test, (kind, message) in ours.items():
        name = test.split("::")[-1]
        if name in OURS_DIFFER3:
            assert kind == "failed" and OURS_DIFFER3[name] in message and theirs[test][0] == "passed", (test, kind, message)
        else:
            assert kind == theirs[test][0], (test, ours[test], theirs[test])
    assert sum(kind == "passed" for kind, _ in ours.values()) >= 11


@pytest.fixture(scope="module")
def resistors(tmp_path_factory):
    """PythonFMU's examples/demoslave.py (Resistor) built by pythonfmu and by us."""
    out = tmp_path_factory.mktemp("resistor")
    code = "import sys; from pythonfmu.builder import FmuBuilder; print(FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2]))"
    done = subprocess.run([sys.executable, "-c", code, str(HERE / "examples" / "demoslave.py"), str(out / "theirs")],
                          capture_output=True, text=True, check=True)
    return {"theirs": Path(done.stdout.strip().splitlines()[-1]),
            "ours": build_user_fmu(HERE / "examples" / "demoslave.py", [], out / "ours")}


def rows_of(path: Path) -> list[list[float]]:
    return [[float(x) for x in row] for row in list(csv.reader(path.open()))[1:]]


START = {"R": 5000.0, "positive_pin_v": 12.0, "negative_pin_v": 2.0}


def test_pythonfmus_resistor_gives_pythonfmus_numbers_in_fmpy_and_runs_in_fmusim_where_theirs_does_not(resistors, tmp_path):
    theirs, ours = (simulate_fmu(str(resistors[k]), stop_time=0.01, output_interval=0.005, start_values=START) for k in ("theirs", "ours"))
    assert ours.dtype.names == theirs.dtype.names and (ours == theirs).all()
    assert ours["positive_pin_i"][-1] == pytest.approx(10.0 / 5000.0) and ours["negative_pin_i"][-1] == pytest.approx(-10.0 / 5000.0)
    fmusim = shared_tool("fmusim")
    if not fmusim.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"fmusim is not here ({fmusim} is absent, or this is not Linux)")
    runs = {}
    for kind, fmu in resistors.items():
        start = [a for name, value in START.items() for a in ("--start-value", name, repr(value))]
        runs[kind] = subprocess.run(["env", "-i", str(fmusim), "--interface-type", "cs", "--stop-time", "0.01", "--output-interval", "0.005",
                                     *start, "--output-file", f"{kind}.csv", str(fmu)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert runs["ours"].returncode == 0, runs["ours"].stdout + runs["ours"].stderr
    assert rows_of(tmp_path / "ours.csv") == [list(row) for row in ours[["time", "positive_pin_i", "negative_pin_i"]].tolist()]
    # pythonfmu's library links a libpython that a host with nothing set does not find (PythonFMU #192)
    assert runs["theirs"].returncode != 0 and "Failed to load shared library" in runs["theirs"].stdout + runs["theirs"].stderr


RESISTOR_CASE = ({"R": 5000.0}, {"positive_pin_v": 12.0, "negative_pin_v": 2.0}, ["positive_pin_i", "negative_pin_i"])

NOTEBOOK = r"""
import json, sys
from fmpy import simulate_fmu
result = simulate_fmu(sys.argv[1], stop_time=0.01, output_interval=0.005, start_values=json.loads(sys.argv[2]))
print(json.dumps(result[["time", "positive_pin_i", "negative_pin_i"]].tolist()))
"""


def test_pythonfmus_resistor_gives_pythonfmus_numbers_in_an_fmpy_only_venv_and_in_other_cpythons(resistors, fmpy_venv, tmp_path):
    """Ours in a notebook user's FMPy (nothing of this project, nor pythonfmu), and in CPython
    3.10 and 3.13 through the standard library's ctypes (-I -S): pythonfmu's build's numbers,
    stepped here by FMPy."""
    import json

    import machines
    from fmpy_venv import clean_environment
    from native_hosts import fmpy_run, native_run

    theirs = simulate_fmu(str(resistors["theirs"]), stop_time=0.01, output_interval=0.005, start_values=START)
    done = subprocess.run([str(fmpy_venv), "-c", NOTEBOOK, str(resistors["ours"]), json.dumps(START)],
                          capture_output=True, text=True, cwd=tmp_path, env=clean_environment(), timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert json.loads(done.stdout.splitlines()[-1]) == [list(row) for row in theirs[["time", "positive_pin_i", "negative_pin_i"]].tolist()]
    reference = fmpy_run(resistors["theirs"], *RESISTOR_CASE)
    pythons = machines.require("3.10", "3.13")
    for minor, folder in pythons.items():
        host = [str(folder / "bin" / f"python{minor}"), "-I", "-S", str(Path(__file__).parent / "native" / "stdlib_host.py")]
        done = native_run(host, resistors["ours"], *RESISTOR_CASE, {})
        assert done.returncode == 0, done.stderr[-2000:]
        assert [[float(x) for x in line.split()] for line in done.stdout.splitlines()] == reference, minor


def test_pythonfmus_resistor_self_contained_runs_in_fmusim_on_a_machine_without_python(resistors, tmp_path):
    import machines

    fmusim = shared_tool("fmusim")
    if not fmusim.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"fmusim is not here ({fmusim} is absent, or this is not Linux)")
    if machines.why_not():
        pytest.skip(machines.why_not())
    path = build_user_fmu(HERE / "examples" / "demoslave.py", [], tmp_path / "self-contained", self_contained=True)
    start = [a for name, value in START.items() for a in ("--start-value", name, repr(value))]
    done = machines.run([str(fmusim), "--interface-type", "cs", "--stop-time", "0.01", "--output-interval", "0.005", *start,
                         "--output-file", "out.csv", str(path)], keep=None, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    theirs = simulate_fmu(str(resistors["theirs"]), stop_time=0.01, output_interval=0.005, start_values=START)
    assert rows_of(tmp_path / "out.csv") == [list(row) for row in theirs[["time", "positive_pin_i", "negative_pin_i"]].tolist()]


def test_two_of_pythonfmus_resistors_as_an_ssp_in_omsimulators_command_line_give_our_masters_numbers(resistors, tmp_path):
    """`cosim export` of two Resistors, one's current into the other's pin voltage, run by
    OMSimulator's command line under env -i and by our master."""
    from cosim.master import Master
    from cosim.master.ssp import open_system

    tool = shared_tool("omsimulator-linux64.tar.xz")
    if not tool.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"OMSimulator is not here ({tool} is absent, or this is not Linux)")
    with tarfile.open(tool) as tar:
        tar.extractall(tmp_path / "oms", filter="tar")
    archive = tmp_path / "resistors.ssp"
    done = subprocess.run([sys.executable, "-m", "cosim", "export", "--fmu", f"a={resistors['ours']}", "--fmu", f"b={resistors['ours']}",
                           "--connect", "a.positive_pin_i=b.positive_pin_v", "--name", "resistors", "--stop-time", "0.01",
                           "--step", "0.005", "--out", str(archive)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with open_system(archive) as system, Master(system) as master:
        result = master.run()
    oms = subprocess.run(["env", "-i", str(tmp_path / "oms" / "omsimulator" / "bin" / "OMSimulator"), str(archive), "--stopTime=0.01",
                          "--resultFile=oms.csv"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert oms.returncode == 0, oms.stdout[-2000:] + oms.stderr[-2000:]
    lines = list(csv.reader((tmp_path / "oms.csv").open()))
    column = next(i for i, name in enumerate(lines[0]) if name.endswith("b.positive_pin_i"))
    last = {round(float(row[0]), 9): float(row[column]) for row in lines[1:]}
    ours = dict(zip((round(t, 9) for t in result.column("time")), result.column("b.positive_pin_i")))
    assert last[0.01] == pytest.approx(ours[0.01], rel=1e-12)


def test_pythonfmus_mldemo_builds_and_without_tensorflow_fails_its_step_with_an_error_and_its_traceback(tmp_path):
    """examples/mldemo.py builds without TensorFlow (as its author meant); run without the
    TensorFlow model it was written for, its step raises, and ours says so as fmi2Error with the
    traceback where pythonfmu's library says fmi2Fatal."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    path = build_user_fmu(HERE / "examples" / "mldemo.py", [], tmp_path)
    md = read_model_description(str(path))
    said = []
    from fmi_helpers import callbacks_saying

    callbacks = callbacks_saying(said)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="MLDemo", instanceName="ml")
    fmu.instantiate(callbacks=callbacks)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException) as info:
        fmu.doStep(0.0, 0.1)
    assert info.value.status == 3
    status, message = said[-1]
    assert status == 3 and message.startswith("fmi2DoStep: the slave raised AttributeError: 'MLDemo' object has no attribute 'model'")
    assert "Traceback (most recent call last)" in message and "self.sin_output_tf = self.model(" in message
    fmu.freeInstance()
