"""Our FMUs on Windows, under Wine (tests/wine.py), with python.org's CPython for Windows (found by
the front's Windows search, python_find_windows.inc): a native Windows C host of ours
(tests/native, cross-compiled by the pinned zig), started with
nothing set, running plant and controller in one process on a machine whose only CPython is 3.13
(registered) or 3.11 (in the user's folder, not registered), and on one with none; Windows FMPy
in a Windows CPython running the FMI 2.0 and FMI 3.0 FMUs and the paper's closed loop.

Expectations come from FMPy driving the same FMUs on Linux in this process.  Windows' C runtime
(the UCRT) has a libm of its own, which may round a function differently in the last bit than
glibc's, so the numbers are asked to agree to 1e-12 rad, not to the bit; benchmarks/bench_windows.py
says how close they are.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import wine
from native_hosts import PLANT_OUT, STEP, compile_host, fmpy_loop, fmpy_run, native_loop, native_run
from test_pythonfmus_suite import RESISTOR_CASE, resistors  # noqa: F401 (a fixture)

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Wine runs on Linux here")]

PLANT_CASE = ({"m2": 1.7, "payload_time": 0.1}, {"tau[1]": 20.0, "tau[2]": -4.0}, ["q[1]", "q[2]", "qdot[1]", "qdot[2]"])
PAPER_STEPS = 10_000


@pytest.fixture(scope="module")
def windows_hosts(tmp_path_factory):
    """{name: path} of tests/native's hosts built for Windows x86_64."""
    folder = tmp_path_factory.mktemp("windows-hosts")
    return {name: compile_host(folder, name, "windows") for name in ("loop_host", "fmi_host")}


def in_wine(name, extra=None):
    def runner(argv, cwd, folders):
        return wine.run(name, argv, cwd=cwd, extra=extra)
    return runner


@pytest.fixture(scope="module")
def reference_loop(fmus):
    return fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"])


def assert_close(rows, reference):
    """q within 1e-12 rad of Linux's (the issue's bound); the rates and torques, which the
    sliding-mode law turns a last-bit difference of libm into more of, within 1e-9 of theirs."""
    ours, theirs = np.array(rows), np.array(reference)
    assert ours.shape == theirs.shape
    assert np.array_equal(ours[:, 0], theirs[:, 0])
    assert np.max(np.abs(ours[:, 1:3] - theirs[:, 1:3])) <= 1e-12
    np.testing.assert_allclose(ours[:, 3:], theirs[:, 3:], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("machine, thread", [("py313", "thread"), ("py311", "thread"), ("py313", "threads")])
def test_a_windows_c_host_with_nothing_set_runs_plant_and_controller_on_the_machines_only_cpython(windows_hosts, fmus, reference_loop, machine,
                                                                                                   thread):
    """Two loops, on a thread other than the one that loaded them, or each on its own thread at
    once from instantiation to freeing (with the plant's state saved, restored, freed each step)."""
    wine.require(machine)
    rows, done = native_loop(windows_hosts["loop_host"], fmus["TwoLinkArm"], fmus["APIDSMController"], loops=2, thread=thread,
                             free="controller-first", runner=in_wine(machine))
    assert done.returncode == 0, done.stderr[-3000:]
    assert_close(rows[0], reference_loop)
    assert rows[1] == rows[0]


def test_a_windows_c_host_gets_the_plants_numbers_on_windows(windows_hosts, fmus):
    wine.require("py313")
    done = native_run(windows_hosts["fmi_host"], fmus["TwoLinkArm"], *PLANT_CASE, {}, runner=in_wine("py313"))
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert_close(rows, fmpy_run(fmus["TwoLinkArm"], *PLANT_CASE))


def test_a_refused_parameter_on_windows_is_fmi2error_with_its_message(windows_hosts, fmus):
    wine.require("py313")
    done = native_run(windows_hosts["fmi_host"], fmus["TwoLinkArm"], {"m2": -2.0}, {}, ["q[1]"], {}, runner=in_wine("py313"))
    assert done.returncode == 2, done.stderr[-3000:]  # the host's exit for a refused call: no crash
    said = [line for line in done.stderr.splitlines() if "status=3" in line]  # fmi2Error
    assert said and "m2" in said[0], done.stderr[-3000:]


def test_on_windows_without_any_cpython_a_default_fmu_says_what_it_looked_for_and_the_ways_out(windows_hosts, fmus):
    wine.require("none")
    done = native_run(windows_hosts["fmi_host"], fmus["TwoLinkArm"], *PLANT_CASE, {}, runner=in_wine("none"))
    assert done.returncode == 2, done.stderr[-3000:]
    message = [line for line in done.stderr.splitlines() if "status=4" in line]  # one fmi2Fatal line
    assert len(message) == 1, done.stderr[-3000:]
    text = message[0]
    assert "this FMU runs its model in CPython 3.10 or newer and found none on this machine" in text
    assert f"python3{sys.version_info.minor}.dll (the build's)" in text
    assert "the registry (HKEY_CURRENT_USER and HKEY_LOCAL_MACHINE\\Software\\Python\\PythonCore\\3.X\\InstallPath)" in text
    assert "%LOCALAPPDATA%\\Programs\\Python\\Python3X" in text and "each folder on PATH" in text
    assert "Install CPython 3.10 or newer" in text and "refused" not in text


WINDOWS_FMPY = r"""
import json, sys
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
plant2, ctrl2, plant3, steps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
out = {}
for kind, fmu in (("fmi2", plant2), ("fmi3", plant3)):
    r = simulate_fmu(fmu, stop_time=0.5, output_interval=1e-3, output=["q[1]", "q[2]"], start_values={"m2": 1.7})
    out[kind] = [list(map(float, r["q[1]"])), list(map(float, r["q[2]"]))]
names = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")
torques = ("tau[1]", "tau[2]")
def open_(fmu, name):
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    return s, vr
plant, pvr = open_(plant2, "plant")
ctrl, cvr = open_(ctrl2, "controller")
rows = []
for k in range(steps + 1):
    t = k * 1e-3
    ctrl.setReal([cvr[n] for n in names], plant.getReal([pvr[n] for n in names]))
    plant.setReal([pvr[n] for n in torques], ctrl.getReal([cvr[n] for n in torques]))
    rows.append([t, *plant.getReal([pvr[n] for n in names]), *ctrl.getReal([cvr[n] for n in torques])])
    if k < steps:
        plant.doStep(t, 1e-3)
        ctrl.doStep(t, 1e-3)
for s in (plant, ctrl):
    s.terminate(); s.freeInstance()
out["loop"] = rows
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def windows_fmpy(fmus, fmus3, tmp_path_factory):
    """What Windows FMPy in a Windows CPython 3.13 gives: the FMI 2.0 and 3.0 plant alone for
    0.5 s, and the paper's closed loop over 10 s (FMI 2.0)."""
    wine.require("fmpy")
    folder = tmp_path_factory.mktemp("windows-fmpy")
    script = folder / "run.py"
    script.write_text(WINDOWS_FMPY)
    python = wine.python_folder("fmpy", "3.13") / "python.exe"
    done = wine.run("fmpy", [python, script, fmus["TwoLinkArm"], fmus["APIDSMController"], fmus3["TwoLinkArm"], str(PAPER_STEPS)],
                    cwd=folder, timeout=1800)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1])


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
def test_windows_fmpy_runs_the_plant_with_the_linux_numbers(windows_fmpy, fmus, fmus3, kind):
    from fmpy import simulate_fmu

    fmu = (fmus if kind == "fmi2" else fmus3)["TwoLinkArm"]
    ours = simulate_fmu(str(fmu), stop_time=0.5, output_interval=1e-3, output=["q[1]", "q[2]"], start_values={"m2": 1.7})
    for k, name in enumerate(("q[1]", "q[2]")):
        np.testing.assert_allclose(windows_fmpy[kind][k], ours[name], rtol=0, atol=1e-12, err_msg=f"{kind} {name}")


def test_windows_fmpy_runs_the_papers_closed_loop_over_10_s_within_1e_12_rad_of_linux(windows_fmpy, fmus):
    reference = fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"], steps=PAPER_STEPS)
    rows = np.array(windows_fmpy["loop"])
    assert rows.shape == (PAPER_STEPS + 1, 1 + len(PLANT_OUT) + 2)
    assert np.array_equal(rows[:, 0], np.array(reference)[:, 0])
    assert np.max(np.abs(rows[:, 1:3] - np.array(reference)[:, 1:3])) <= 1e-12
    assert STEP == 1e-3


@pytest.fixture(scope="module")
def fmi3_host(tmp_path_factory):
    return compile_host(tmp_path_factory.mktemp("windows-fmi3-host"), "fmi3_host", "windows")


def test_on_windows_without_any_cpython_a_c_host_runs_the_self_contained_closed_loop(windows_hosts, self_contained_fmus, reference_loop):
    wine.require("none")
    rows, done = native_loop(windows_hosts["loop_host"], self_contained_fmus["TwoLinkArm"], self_contained_fmus["APIDSMController"],
                             runner=in_wine("none"))
    assert done.returncode == 0, done.stderr[-3000:]
    assert_close(rows[0], reference_loop)


CASES = {"TwoLinkArm": PLANT_CASE, **{law: ({}, {"q[1]": 0.4, "qdot[2]": -0.1}, ["tau[1]", "tau[2]"])
                                      for law in ("APIDSMController", "ITSMController", "ANFTSMController")}}


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("machine, kind", [("py313", "default"), ("none", "self-contained")])
def test_an_fmi3_c_host_on_windows_runs_each_fmi3_fmu_with_the_linux_numbers(fmi3_host, fmus, fmus3, self_contained_fmus3, machine, kind,
                                                                            name):
    wine.require(machine)
    fmu = (fmus3 if kind == "default" else self_contained_fmus3)[name]
    done = native_run(fmi3_host, fmu, *CASES[name], {}, runner=in_wine(machine))
    assert done.returncode == 0, done.stderr[-3000:]
    rows = np.array([[float(x) for x in line.split()] for line in done.stdout.splitlines()])
    reference = np.array(fmpy_run(fmus[name], *CASES[name]))
    assert rows.shape == reference.shape and np.array_equal(rows[:, 0], reference[:, 0])
    np.testing.assert_allclose(rows[:, 1:], reference[:, 1:], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("law", ["ITSMController", "ANFTSMController"])
def test_every_other_controller_runs_beside_the_plant_in_a_windows_process(windows_hosts, fmus, law):
    wine.require("py313")
    rows, done = native_loop(windows_hosts["loop_host"], fmus["TwoLinkArm"], fmus[law], runner=in_wine("py313"))
    assert done.returncode == 0, done.stderr[-3000:]
    assert_close(rows[0], fmpy_loop(fmus["TwoLinkArm"], fmus[law]))


def test_the_carried_windows_python_is_python_orgs_signed_build_with_its_license(self_contained_fmus, tmp_path):
    """The DLL's Authenticode signature is the Python Software Foundation's and its digest matches
    the file (osslsigncode; the certificate chain ends at a Microsoft root that Debian's store does
    not hold, so the chain itself is not what is checked); its SHA-256 is the one embed.py records."""
    import hashlib
    import shutil
    import subprocess
    import zipfile

    from cosim.toolchain import embed

    with zipfile.ZipFile(self_contained_fmus["TwoLinkArm"]) as z:
        dll = z.read("binaries/win64/python/python313.dll")
        assert b"PYTHON SOFTWARE FOUNDATION LICENSE" in z.read("binaries/win64/python/LICENSE.txt").upper()
        config = z.read("binaries/win64/TwoLinkArm.python.cfg").decode()
    assert "self_contained=1\npython_minor=13\npython_library=python/python313.dll\n" in config
    assert hashlib.sha256(dll).hexdigest() == embed.DLL_SHA256["python313.dll"]
    if not shutil.which("osslsigncode"):
        pytest.skip("osslsigncode is not installed (apt-get install osslsigncode)")
    (tmp_path / "python313.dll").write_bytes(dll)
    said = subprocess.run(["osslsigncode", "verify", "-in", str(tmp_path / "python313.dll")], capture_output=True, text=True).stdout
    current = [line.split(":")[1].strip() for line in said.splitlines() if line.startswith("Current message digest")]
    calculated = [line.split(":")[1].strip() for line in said.splitlines() if line.startswith("Calculated message digest")]
    assert current and current == calculated, said
    assert "O=Python Software Foundation/CN=Python Software Foundation" in said


@pytest.fixture(scope="module")
def windows_master(tmp_path_factory):
    """The project installed into Windows CPython 3.11 under Wine with pip (from its wheel, the
    dependencies from win_amd64 wheels, offline); a function running ``python -m cosim ARGS``
    there, and the work folder."""
    import subprocess

    wine.require("master")
    work = tmp_path_factory.mktemp("windows-master")
    root = Path(__file__).resolve().parent.parent
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", str(root), "-w", str(work / "wheel")], check=True,
                   capture_output=True)
    (wheel,) = (work / "wheel").glob("*.whl")
    python = wine.python_folder("master", "3.11") / "python.exe"
    done = wine.run("master", [python, "-m", "pip", "install", "--quiet", "--no-warn-script-location", "--force-reinstall", "--no-deps",
                               "--no-index", wheel])
    assert done.returncode == 0, done.stderr[-3000:]

    def cosim_on_windows(*args):
        return wine.run("master", [python, "-m", "cosim", *args], cwd=work)

    return cosim_on_windows, work


def test_the_master_on_windows_builds_runs_and_exports_the_papers_scenario_with_the_linux_numbers(windows_master, cosim, fmus, tmp_path):
    import csv
    import zipfile

    from cosim.toolchain import shim

    run, work = windows_master
    done = run("build", "--out", work / "fmus")
    assert done.returncode == 0, done.stderr[-3000:]
    for name in ("TwoLinkArm", "APIDSMController"):
        with zipfile.ZipFile(work / "fmus" / f"{name}.fmu") as z:
            assert z.read(f"binaries/win64/{name}.dll") == (shim.PREBUILT / "x86_64-windows" / "front2.dll").read_bytes()
            assert "python_minor=11\npython_library=C:\\" in z.read(f"binaries/win64/{name}.python.cfg").decode()  # the build's
    windows = run("run", "--fmu-dir", work / "fmus", "--output", work / "out.csv")
    assert windows.returncode == 0, windows.stderr[-3000:]
    linux = cosim("run", "--fmu-dir", next(iter(fmus.values())).parent, "--output", tmp_path / "out.csv", cwd=tmp_path)
    assert linux.returncode == 0, linux.stderr[-3000:]
    assert windows.stdout.splitlines()[-4:] == linux.stdout.splitlines()[-4:]  # Table 3's lines, every digit
    ours, theirs = (list(csv.reader(open(p, newline=""))) for p in (work / "out.csv", tmp_path / "out.csv"))
    assert ours[0] == theirs[0] and len(ours) == len(theirs) == PAPER_STEPS + 2
    q = [ours[0].index(c) for c in ("plant.q[1]", "plant.q[2]")]
    assert max(abs(float(a[k]) - float(b[k])) for a, b in zip(ours[1:], theirs[1:]) for k in q) <= 1e-12
    exported = run("export", "--fmu-dir", work / "fmus", "--out", work / "paper.ssp", "--stop-time", "0.5")
    assert exported.returncode == 0, exported.stderr[-3000:]
    assert zipfile.ZipFile(work / "paper.ssp").read("SystemStructure.ssd")


def test_the_master_on_windows_loads_its_c_loop(windows_master):
    python = wine.python_folder("master", "3.11") / "python.exe"
    done = wine.run("master", [python, "-c", "from cosim.master import native; run, why = native.library(); print(run is not None, why)"])
    assert done.returncode == 0 and done.stdout.split() == ["True"], done.stdout + done.stderr[-2000:]


@pytest.fixture(scope="module")
def users_fmus(tmp_path_factory):
    """alice's Scaler (a helper module, a data file) and carol's Talker (logging, an exception),
    built by `cosim build-fmu`: anyone's pythonfmu models, with our Windows libraries."""
    from cosim.toolchain.user import build_user_fmu

    users = Path(__file__).parent / "users"
    out = tmp_path_factory.mktemp("users-windows")
    return {"Scaler": build_user_fmu(users / "alice" / "Scaler.py", [users / "alice" / "model.py", users / "alice" / "offset.txt"], out),
            "Talker": build_user_fmu(users / "carol" / "Talker.py", [users / "carol" / "checks.py"], out)}


def test_a_users_fmu_runs_on_windows_with_its_module_its_data_its_warnings_and_its_traceback(windows_hosts, users_fmus):
    """Its warnings reach a host with debug logging on; with it off, a step taken (fmi2OK) says
    nothing, as pythonfmu's library has it, and a failed one says why with its traceback."""
    wine.require("py313")
    done = native_run(windows_hosts["fmi_host"], users_fmus["Scaler"], {}, {"u": 2.0}, ["y"], {}, runner=in_wine("py313"))
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert rows[1:3] == [[STEP, 6.5], [2 * STEP, 6.5]] and rows == fmpy_run(users_fmus["Scaler"], {}, {"u": 2.0}, ["y"])
    quiet = native_run(windows_hosts["fmi_host"], users_fmus["Talker"], {}, {"u": 1.5}, ["y"], {}, runner=in_wine("py313"))
    assert quiet.returncode == 0 and "is above 1" not in quiet.stderr, quiet.stderr[-3000:]  # a step taken (fmi2OK), logging off: silent
    warned = native_run(windows_hosts["fmi_host"], users_fmus["Talker"], {}, {"u": 1.5}, ["y"], {}, runner=in_wine("py313"), logging_on=True)
    assert warned.returncode == 0 and "status=1 WARNING] u = 1.5 is above 1" in warned.stderr, warned.stderr[-3000:]
    failed = native_run(windows_hosts["fmi_host"], users_fmus["Talker"], {}, {"u": -1.0}, ["y"], {}, runner=in_wine("py313"))
    assert failed.returncode == 2, failed.stderr[-3000:]
    said = failed.stderr
    assert "status=3 logStatusError] fmi2DoStep: the slave raised ValueError: u = -1.0 is negative\nTraceback" in said, said[-3000:]
    assert 'checks.py", line 9, in check' in said


WHICH = '''"""Which CPython runs it: y = its minor version."""
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Which(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = float(sys.version_info.minor)
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        return True
'''


def test_on_a_machine_with_two_pythons_neither_the_builds_the_newest_is_taken(windows_hosts, tmp_path):
    """The documented order (the build's version, then 3.19 down to 3.10, each in every place):
    CPython 3.12 registered and 3.13 only in the user's folder, the build 3.11's: 3.13 runs the
    model, though 3.12's place is searched first."""
    from cosim.toolchain.user import build_user_fmu

    wine.require("py312_313")
    if sys.version_info[:2] in ((3, 12), (3, 13)):
        pytest.skip("the machine holds 3.12 and 3.13 for a build on another version (CI builds on 3.11)")
    (tmp_path / "Which.py").write_text(WHICH)
    fmu = build_user_fmu(tmp_path / "Which.py", [], tmp_path / "out")
    done = native_run(windows_hosts["fmi_host"], fmu, {}, {}, ["y"], {}, runner=in_wine("py312_313"))
    assert done.returncode == 0, done.stderr[-3000:]
    assert {float(line.split()[1]) for line in done.stdout.splitlines()} == {13.0}, done.stdout[:500]


@pytest.mark.slow  # pip fetches NumPy for two Pythons
def test_a_self_contained_users_fmu_runs_on_its_carried_numpy_on_a_windows_machine_without_python(windows_hosts, self_contained_norm):
    """dave's Norm on NumPy, self-contained: in a Wine prefix with no Python, the FMU's python.org
    CPython 3.13 imports the NumPy carried for it (resources/site-packages/cp313-win-amd64)."""
    wine.require("none")
    done = native_run(windows_hosts["fmi_host"], self_contained_norm, {}, {"u": 2.0}, ["y"], {}, runner=in_wine("none"))
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert rows[1:3] == [[STEP, 6000.0], [2 * STEP, 6000.0]]


@pytest.mark.parametrize("machine, kind", [("py313", "default"), ("none", "self-contained")])
def test_pythonfmus_resistor_built_by_us_runs_on_windows_with_pythonfmus_numbers(windows_hosts, resistors, tmp_path, machine, kind):  # noqa: F811
    """PythonFMU's example, built by `cosim build-fmu` (self-contained where the machine has no
    Python), in a C host under Wine: the numbers of pythonfmu's own build, stepped here by FMPy."""
    from cosim.toolchain.user import build_user_fmu

    wine.require(machine)
    fmu = resistors["ours"] if kind == "default" else build_user_fmu(
        Path(__file__).parent / "pythonfmu_suite" / "examples" / "demoslave.py", [], tmp_path, self_contained=True)
    done = native_run(windows_hosts["fmi_host"], fmu, *RESISTOR_CASE, {}, runner=in_wine(machine))
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert rows == fmpy_run(resistors["theirs"], *RESISTOR_CASE)


@pytest.mark.parametrize("machine, kind", [("py313", "default"), ("none", "self-contained")])
def test_a_pythonfmu3_model_built_by_us_runs_in_an_fmi3_c_host_on_windows(fmi3_host, tmp_path, machine, kind):
    """erin's thermostat (tests/users/erin, PythonFMU3's Fmi3Slave) as FMI 3.0 on our libraries, in
    a C host under Wine (self-contained where the machine has no Python): heat = 2 (21 - 15)."""
    from cosim.toolchain.user import build_user_fmu

    wine.require(machine)
    erin = Path(__file__).parent / "users" / "erin"
    fmu = build_user_fmu(erin / "Thermostat3.py", [erin / "control.py"], tmp_path, fmi_version=3, self_contained=kind == "self-contained")
    done = native_run(fmi3_host, fmu, {}, {"temperature": 15.0}, ["heat"], {}, runner=in_wine(machine))
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert rows[0] == [0.0, 0.0] and rows[1:3] == [[STEP, 12.0], [2 * STEP, 12.0]]


WINDOWS_MODEL_EXCHANGE = r"""
import json, sys
from fmpy import simulate_fmu
out = {}
for key, path in zip(("plant2", "plant3", "ball"), sys.argv[1:4]):
    inputs = {"tau[1]": 20.0, "tau[2]": 6.0} if key != "ball" else {}
    result = simulate_fmu(path, fmi_type="ModelExchange", solver="Euler", stop_time=0.5 if key != "ball" else 1.0, output_interval=1e-3,
                          start_values=inputs)
    out[key] = [[float(v) for v in row] for row in result]
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def windows_model_exchange(fmus, fmus3, tmp_path_factory):
    """Windows FMPy (a Windows CPython 3.13 under Wine) integrating model exchange interfaces by
    its explicit Euler: the plant's, FMI 2.0 and 3.0 (torques 20 and 6 N m, 0.5 s), and gina's
    ball (tests/users/gina, built with cosim build-fmu: a user's model), 1 ms a step."""
    from cosim.toolchain.user import build_user_fmu

    wine.require("fmpy")
    folder = tmp_path_factory.mktemp("windows-model-exchange")
    ball = build_user_fmu(Path(__file__).parent / "users" / "gina" / "Ball.py", out_dir=folder / "ball")
    script = folder / "run.py"
    script.write_text(WINDOWS_MODEL_EXCHANGE)
    python = wine.python_folder("fmpy", "3.13") / "python.exe"
    done = wine.run("fmpy", [python, script, fmus["TwoLinkArm"], fmus3["TwoLinkArm"], ball], cwd=folder, timeout=1800)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1]), {"plant2": fmus["TwoLinkArm"], "plant3": fmus3["TwoLinkArm"], "ball": ball}


@pytest.mark.parametrize("key", ["plant2", "plant3", "ball"])
def test_windows_fmpy_integrates_our_model_exchange_interfaces_with_the_linux_numbers(windows_model_exchange, key):
    """Every row Linux FMPy's Euler gives, to 1e-12 (the UCRT's sin and cos may differ from
    glibc's in the last bit; the ball's arithmetic is the same on both)."""
    from fmpy import simulate_fmu

    windows, fmus = windows_model_exchange
    inputs = {"tau[1]": 20.0, "tau[2]": 6.0} if key != "ball" else {}
    linux = simulate_fmu(str(fmus[key]), fmi_type="ModelExchange", solver="Euler", stop_time=0.5 if key != "ball" else 1.0,
                         output_interval=1e-3, start_values=inputs)
    rows = np.array(windows[key])
    assert rows.shape == (len(linux), len(linux.dtype.names))
    for k, name in enumerate(linux.dtype.names):
        np.testing.assert_allclose(rows[:, k], linux[name].astype(float), rtol=0, atol=1e-12, err_msg=f"{key} {name}")
