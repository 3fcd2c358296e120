"""A PythonFMU3 model (its ``Fmi3Slave``, not a pythonfmu one) built by `cosim build-fmu
--fmi-version 3` onto our libraries (cosim/runtime/fmi2_face.py drives it): erin's thermostat,
with a helper module, Python's logging, an exception and an end of the simulation it asks for.
Its numbers are those of PythonFMU3's own build, stepped by FMPy here; it runs in fmusim under
``env -i``, in our master, beside another FMU of a module of the same name, and self-contained
on a machine without Python; what our FMI 3.0 library cannot serve is refused at build time."""
import csv
import ctypes
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmi_helpers import shared_tool
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from cosim.master.errors import UsageError
from cosim.toolchain.user import build_user_fmu

ERIN = Path(__file__).parent / "users" / "erin"
START = {"temperature": 15.0, "setpoint": 21.5, "gain": 3, "label": "kitchen"}


@pytest.fixture(scope="module")
def thermostats(tmp_path_factory):
    """erin's Thermostat3 built by PythonFMU3 and by us."""
    out = tmp_path_factory.mktemp("erin")
    code = ("import sys; from pythonfmu3.builder import FmuBuilder; "
            "print(FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2], project_files=[sys.argv[3]]))")
    done = subprocess.run([sys.executable, "-c", code, str(ERIN / "Thermostat3.py"), str(out / "theirs"), str(ERIN / "control.py")],
                          capture_output=True, text=True, cwd=ERIN)
    assert done.returncode == 0, done.stderr[-2000:]
    return {"theirs": Path(done.stdout.strip().splitlines()[-1]),
            "ours": build_user_fmu(ERIN / "Thermostat3.py", [ERIN / "control.py"], out / "ours", fmi_version=3)}


def test_a_pythonfmu3_model_is_an_fmi3_fmu_on_our_libraries_that_fmpy_validates(thermostats):
    with zipfile.ZipFile(thermostats["ours"]) as z:
        names = z.namelist()
    binaries = sorted(n for n in names if n.startswith("binaries/"))
    assert binaries == sorted(f"binaries/{p}/Thermostat3{s}" for p, x in (("x86_64-linux", ".so"), ("aarch64-linux", ".so"),
                                                                          ("x86_64-windows", ".dll")) for s in (x, f".python{x}", ".python.cfg"))
    assert not [n for n in names if n.startswith("sources/") or "/builder.py" in n or "/deploy.py" in n]
    md = read_model_description(str(thermostats["ours"]))
    assert md.fmiVersion == "3.0" and md.generationTool.startswith("apidsm-cosim 0.1.0 (description by PythonFMU3 ")
    assert {"WARNING", "ERROR"} <= {c.name for c in md.logCategories}
    assert validate_fmu(str(thermostats["ours"])) == []


@pytest.mark.parametrize("stop_after", [1e9, 0.03])
def test_a_pythonfmu3_model_gives_the_numbers_of_pythonfmu3s_own_build_and_ends_where_it_asks(thermostats, stop_after):
    """Every type it has (Float64, Int32, Boolean, String parameters and outputs) and its
    terminateSimulation with the step taken: FMPy stops at 0.03 with both builds."""
    runs = {kind: simulate_fmu(str(fmu), stop_time=0.05, output_interval=0.01, start_values={**START, "stop_after": stop_after})
            for kind, fmu in thermostats.items()}
    assert runs["ours"].dtype.names == runs["theirs"].dtype.names and set(runs["ours"].dtype.names) == {"time", "heat", "heating", "steps"}
    assert runs["ours"].tolist() == runs["theirs"].tolist()
    rows = 6 if stop_after > 1 else 4
    ours = runs["ours"][["time", "heat", "heating", "steps"]].tolist()
    assert ours[1:] == [(0.01 * k, 3 * 6.5, True, k) for k in range(1, rows)]


def run_thermostat(path, temperatures):
    """(status, [(status, category, message)]) of each step of one instance, in FMPy's FMU3Slave
    with a logger, logging on, the temperature set before each step."""
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    said = []
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Thermostat3", instanceName="erin")
    fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: said.append((status, category.decode(),
                                                                                                  message.decode())))
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    flags = [ctypes.c_bool() for _ in range(3)]
    steps = []
    for k, temperature in enumerate(temperatures):
        said.clear()
        try:
            fmu.setFloat64([vr["temperature"]], [temperature])
            status = fmu.fmi3DoStep(fmu.component, 0.1 * k, 0.1, True, *map(ctypes.byref, flags), ctypes.byref(ctypes.c_double()))
        except FMICallException as exc:
            status = exc.status
        steps.append((status, list(said)))
    fmu.freeInstance()
    return steps


def test_a_pythonfmu3_models_logging_and_exception_reach_the_host_as_ours_do(thermostats):
    """Its logger's warning is a message of fmi3Warning in category WARNING, in a step that is fmi3OK
    (a message's status is its tag); its exception is fmi3Error with the traceback, and the
    instance then refuses what would go on simulating."""
    (ok, quiet), (warned, warning), (failed, error), (then, refused) = run_thermostat(thermostats["ours"], [20.0, 5.0, float("nan"), 20.0])
    assert (ok, quiet) == (0, [])
    assert (warned, warning) == (0, [(1, "WARNING", "room: 5.0 degrees is below 10")])
    assert failed == 3 and error[-1][:2] == (3, "logStatusError")
    assert error[-1][2].startswith("fmi3DoStep: the slave raised ValueError: the temperature is not a number\nTraceback")
    assert re.search(r'_fmi2_face\.py", line \d+, in do_step\n(?:    .*\n)*  File ".*/Thermostat3_[0-9a-f]{16}\.py", line \d+, in do_step\n',
                     error[-1][2]), error[-1][2]
    assert then == 3 and "refused: the instance is in error since fmi3DoStep" in refused[-1][2]


def test_two_pythonfmu3_models_with_a_helper_module_of_one_name_live_in_one_process_each_with_its_own(thermostats, tmp_path):
    """A second thermostat whose control.py doubles the gain, both instantiated at once in this
    process (which has imported PythonFMU3 itself, too): each steps with its own module."""
    import pythonfmu3  # noqa: F401 (the host's own, beside the FMUs' copies)
    from fmpy.fmi3 import FMU3Slave

    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "control.py").write_text("def proportional(gain, error):\n    return 2 * gain * error\n")
    (tmp_path / "src" / "Thermostat3.py").write_text((ERIN / "Thermostat3.py").read_text())
    doubled = build_user_fmu(tmp_path / "src" / "Thermostat3.py", [tmp_path / "src" / "control.py"], tmp_path / "out", fmi_version=3)
    instances = []
    for k, path in enumerate((thermostats["ours"], doubled)):
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Thermostat3", instanceName=f"t{k}")
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        fmu.setFloat64([vr["temperature"]], [20.0])
        instances.append((fmu, vr))
    for fmu, _ in instances:
        fmu.doStep(0.0, 0.1)
    heats = [fmu.getFloat64([vr["heat"]])[0] for fmu, vr in instances]
    for fmu, _ in instances:
        fmu.terminate()
        fmu.freeInstance()
    assert heats == [2.0, 4.0]


def test_an_fmi3_step_result_of_each_status_is_taken_as_pythonfmu3s_library_takes_it():
    """fmi2_face.accepted: True and False as they are; fmi3OK and fmi3Warning take the step (the
    result itself, its terminateSimulation read by the slave library), a warning logged for
    fmi3Warning; fmi3Discard refuses it; fmi3Error and fmi3Fatal raise."""
    from pythonfmu3 import Fmi3Slave, Fmi3Status, Fmi3StepResult

    from cosim.runtime.fmi2_face import StepFailed, accepted

    slave = Fmi3Slave(instance_name="s")
    assert accepted(slave, True) is True and accepted(slave, False) is False and accepted(slave, None) is False
    ends = Fmi3StepResult(terminateSimulation=True)
    assert accepted(slave, ends) is ends and slave.log_queue == []
    warned = Fmi3StepResult(status=Fmi3Status.warning)
    assert accepted(slave, warned) is warned and [(m.status, m.category) for m in slave.log_queue] == [(Fmi3Status.warning,
                                                                                                        "logStatusWarning")]
    assert accepted(slave, Fmi3StepResult(status=Fmi3Status.discard)) is False
    for status in (Fmi3Status.error, Fmi3Status.fatal):
        with pytest.raises(StepFailed, match=f"do_step returned Fmi3StepResult\\(status=<Fmi3Status.{status.name}"):
            accepted(slave, Fmi3StepResult(status=status))


def test_our_master_runs_it_to_the_end_it_asks_for(thermostats):
    from cosim.master import EndedEarly, simulate

    with pytest.warns(EndedEarly, match=r"instance 'Thermostat3' asked to terminate at t = 0\.03 s"):
        result = simulate(thermostats["ours"], stop_time=0.05, step=0.01, parameters={"Thermostat3.stop_after": 0.03}, progress=False)
    assert result.terminated and [round(t, 9) for t in result["time"]] == [0.0, 0.01, 0.02, 0.03]
    assert result["Thermostat3.steps"].tolist() == [0, 1, 2, 3]


@pytest.mark.parametrize("edit, words", [
    (lambda s: s.replace('Int32("steps"', 'Int64("steps"').replace("Fmi3Variability, Int32,", "Fmi3Variability, Int32, Int64,"),
     "variable 'steps' is of type Int64: our FMI 3.0 library serves scalar Float64, Int32, Boolean and String variables only"),
    (lambda s: s, "is a PythonFMU3 model (its Fmi3Slave): it builds as FMI 3.0 only (--fmi-version 3)"),
])
def test_what_our_fmi3_library_cannot_serve_is_refused_at_build_time_by_name(tmp_path, edit, words):
    script = tmp_path / "Thermostat3.py"
    script.write_text(edit((ERIN / "Thermostat3.py").read_text()))
    version = 2 if "--fmi-version 3" in words else 3
    with pytest.raises(UsageError, match=words.replace("(", r"\(").replace(")", r"\)")):
        build_user_fmu(script, [ERIN / "control.py"], tmp_path / "out", fmi_version=version)
    assert not list((tmp_path / "out").glob("*.fmu")) if (tmp_path / "out").exists() else True


def written(path: Path) -> list[dict]:
    """fmusim's rows after the first, by column name."""
    header, *rows = csv.reader(path.open())
    return [{name: float(x) for name, x in zip(header, row)} for row in rows[1:]]


@pytest.mark.slow  # native hosts in processes of their own; a self-contained build
def test_in_fmusim_with_nothing_set_and_self_contained_on_a_machine_without_python(thermostats, tmp_path):
    import machines

    fmusim = shared_tool("fmusim")
    if not fmusim.exists() or not sys.platform.startswith("linux"):
        pytest.skip(f"fmusim is not here ({fmusim} is absent, or this is not Linux)")
    start = [a for name, value in {"temperature": 15.0, "gain": 3}.items() for a in ("--start-value", name, repr(value))]
    argv = ["--interface-type", "cs", "--stop-time", "0.02", "--output-interval", "0.01", *start, "--output-file", "out.csv"]
    done = subprocess.run(["env", "-i", str(fmusim), *argv, str(thermostats["ours"])], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    expected = [{"time": 0.01, "heat": 18.0, "heating": 1.0, "steps": 1.0}, {"time": 0.02, "heat": 18.0, "heating": 1.0, "steps": 2.0}]
    assert written(tmp_path / "out.csv") == expected
    if machines.why_not():
        pytest.skip(machines.why_not())
    alone = build_user_fmu(ERIN / "Thermostat3.py", [ERIN / "control.py"], tmp_path / "self-contained", fmi_version=3, self_contained=True)
    (tmp_path / "out.csv").unlink()
    done = machines.run([str(fmusim), *argv, str(alone)], keep=None, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert written(tmp_path / "out.csv") == expected


def test_a_pythonfmu3_model_where_pythonfmu3_is_not_installed_is_refused_with_the_way_out(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pythonfmu3" else real(name, *a))
    with pytest.raises(UsageError, match=r"is a pythonfmu3 model, and pythonfmu3 is not installed here, .*: pip install pythonfmu3"):
        build_user_fmu(ERIN / "Thermostat3.py", [ERIN / "control.py"], tmp_path / "out", fmi_version=3)
