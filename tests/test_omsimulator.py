"""OpenModelica's OMSimulator runs what `cosim export` writes, as it is: its native command line
started with nothing set (``env -i``), and its Python API.  Built from its public sources, it
is one of the independent tools (docs/testing.md says where they are looked for); without it these tests skip.

What is checked for each law: exit code 0, no algebraic loop reported (the FMUs declare their
true initial dependencies), nothing left in the working folder but the result file, and the
plant's q equal to our ordered Jacobi run to 1e-9 rad (OMSimulator's fixed-step master steps every
FMU, then updates the inputs in dependency order, as our ordered Jacobi does; its CSV writes 12
significant digits and two rows per communication point, the last one of each time being the
consistent one).
"""
import csv
import os
import subprocess
import sys
import tarfile
from pathlib import Path

import machines
import pytest
from fmi_helpers import shared_tool

from cosim.cli import main as cosim
from cosim.master import Master
from cosim.master.ssp import open_system

TOOL = shared_tool("omsimulator-linux64.tar.xz")
STOP = 2.2  # through the payload pick-up at 2 s
LAWS = ("apidsm", "itsm", "anftsm")
Q = ("q[1]", "q[2]", "qdot[1]", "qdot[2]")

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not TOOL.exists() or not sys.platform.startswith("linux"),
                                reason=f"OMSimulator is not here ({TOOL} is absent, or this is not Linux)")]


@pytest.fixture(scope="module")
def omsimulator(tmp_path_factory):
    """The tool, unpacked: (command line, folder of its Python API)."""
    folder = tmp_path_factory.mktemp("omsimulator")
    with tarfile.open(TOOL) as tar:
        tar.extractall(folder, filter="tar")
    root = folder / "omsimulator"
    return root / "bin" / "OMSimulator", root / "lib" / "x86_64-linux-gnu"


@pytest.fixture(scope="module")
def exported(fmus, tmp_path_factory, fmu_dir):
    """{law: the .ssp `cosim export` writes for it}."""
    out = tmp_path_factory.mktemp("exported")
    archives = {}
    for law in LAWS:
        archives[law] = out / f"paper_{law}.ssp"
        assert cosim(["export", "--controller", law, "--out", str(archives[law]), "--stop-time", str(STOP), "--fmu-dir", str(fmu_dir)]) == 0
    return archives


def ordered_jacobi(archive) -> dict[float, list[float]]:
    with open_system(archive) as system, Master(system, algorithm="ordered-jacobi") as m:
        r = m.run()
    return {round(t, 9): [r.column(f"plant.{n}")[k] for n in Q] for k, t in enumerate(r.column("time"))}


def omsimulator_csv(path: Path, prefix: str) -> dict[float, list[float]]:
    """{time: plant q, qdot} from OMSimulator's CSV, the last row of each time; its columns are
    ``<prefix>.plant.<variable>``."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    header = rows[0]
    columns = [header.index(f"{prefix}.plant.{n}") for n in Q]
    return {round(float(row[0]), 9): [float(row[c]) for c in columns] for row in rows[1:]}


def assert_equal_to_ours(theirs, ours):
    assert set(theirs) == set(ours), "the communication points differ"
    gap = max(abs(a - b) for t in ours for a, b in zip(theirs[t], ours[t]))
    assert gap < 1e-9, gap


def run_with_nothing_set(command, archive, work) -> str:
    """OMSimulator's command line on ``archive`` under ``env -i`` in the new folder ``work``: exit 0,
    no error said, nothing left but the result file; its log."""
    work.mkdir()
    done = subprocess.run(["env", "-i", str(command), str(archive), f"--stopTime={STOP}", "--resultFile=out.csv"],
                          cwd=work, capture_output=True, text=True, timeout=600)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-3000:]
    assert "error" not in log.lower(), log[-3000:]
    assert sorted(p.name for p in work.iterdir()) == ["out.csv"]
    return log


@pytest.mark.parametrize("law", LAWS)
def test_the_command_line_with_nothing_set_runs_our_export(omsimulator, exported, law, tmp_path):
    work = tmp_path / "work"
    log = run_with_nothing_set(omsimulator[0], exported[law], work)
    assert "Alg. loop" not in log, log[-3000:]
    assert_equal_to_ours(omsimulator_csv(work / "out.csv", f"paper_{law}.paper_{law}"), ordered_jacobi(exported[law]))  # model.system


@pytest.fixture(scope="module")
def exported3(fmus, fmus3, tmp_path_factory):
    """{name: an .ssp of FMI 3.0 FMUs}: `cosim export --fmi-version 3` for each law, and a mixed
    system (an FMI 3.0 plant, an FMI 2.0 controller)."""
    from cosim.master.ssp import write_ssp
    from cosim.paper.system import paper_system

    out = tmp_path_factory.mktemp("exported3")
    folder = str(next(iter(fmus3.values())).parent)
    archives = {}
    for law in LAWS:
        archives[law] = out / f"paper_{law}.ssp"
        assert cosim(["export", "--fmi-version", "3", "--controller", law, "--out", str(archives[law]), "--stop-time", str(STOP),
                      "--fmu-dir", folder]) == 0
    mixed = paper_system("apidsm", folder)
    mixed.components["controller"] = str(fmus["APIDSMController"])
    mixed.stop_time = STOP
    archives["mixed"] = write_ssp(mixed, out / "mixed.ssp", name="mixed")
    return archives


@pytest.mark.parametrize("name", [*LAWS, "mixed"])
def test_the_command_line_with_nothing_set_runs_an_fmi3_export(omsimulator, exported3, name, tmp_path):
    """OMSimulator's FMI 3.0 import reads no InitialUnknown (it looks for "InitialUnknowns", FMI
    2.0's word) and takes FMI 3.0's value references for FMI 2.0's indices, so it reports an
    algebraic loop at initialization that is not there and iterates it; the results are ours
    all the same."""
    work = tmp_path / "work"
    run_with_nothing_set(omsimulator[0], exported3[name], work)
    model = name if name == "mixed" else f"paper_{name}"
    assert_equal_to_ours(omsimulator_csv(work / "out.csv", f"{model}.{model}"), ordered_jacobi(exported3[name]))


API_RUN = """
import sys
from OMSimulator import SSP
im = SSP(sys.argv[1]).instantiate()
im.setResultFile("out.csv"); im.setStopTime(float(sys.argv[2]))
im.setFixedStepSize(1e-3); im.setLoggingInterval(1e-3)
im.initialize(); im.simulate(); im.terminate(); im.delete()
"""


@pytest.mark.parametrize("law", LAWS)
def test_the_python_api_runs_our_export(omsimulator, exported, law, tmp_path):
    _, api = omsimulator
    work = tmp_path / "work"
    work.mkdir()
    done = subprocess.run([sys.executable, "-c", API_RUN, str(exported[law]), str(STOP)], cwd=work, capture_output=True, text=True,
                          timeout=600, env={"PYTHONPATH": str(api), "PATH": "/usr/bin:/bin"})
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-3000:]
    assert "Alg. loop" not in log, log[-3000:]
    assert sorted(p.name for p in work.iterdir()) == ["out.csv"]
    assert_equal_to_ours(omsimulator_csv(work / "out.csv", f"paper_{law}"), ordered_jacobi(exported[law]))  # the system alone


def export_self_contained(out, says: str, *options) -> Path:
    """`cosim export --self-contained [options]` as a user runs it: the FMUs built into a fresh per-user cache."""
    env = {**os.environ, "XDG_CACHE_HOME": str(out / "cache")}
    archive = out / "paper_apidsm.ssp"
    done = subprocess.run([sys.executable, "-m", "cosim", "export", *options, "--self-contained", "--out", str(archive), "--stop-time",
                           str(STOP)], cwd=out, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert f"building the {says}" in done.stderr
    return archive


@pytest.fixture(scope="module")
def exported_self_contained(tmp_path_factory):
    return export_self_contained(tmp_path_factory.mktemp("exported-self-contained"), "self-contained FMUs")


@pytest.fixture(scope="module")
def exported3_self_contained(tmp_path_factory):
    return export_self_contained(tmp_path_factory.mktemp("exported3-self-contained"), "self-contained FMI 3.0 FMUs", "--fmi-version", "3")


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind, keep", [("default", "3.13"), ("self-contained", None)])
def test_the_command_line_runs_our_export_on_a_machine_with_only_another_cpython_or_none(omsimulator, request, version, kind, keep,
                                                                                         tmp_path):
    """Another machine: only CPython 3.13 (installed under /usr/local) for the default FMUs, no
    CPython at all for the self-contained ones (tests/machines.py); nothing set; FMI 2.0 and 3.0."""
    machines.require(*([keep] if keep else []))
    command, _ = omsimulator
    exports = request.getfixturevalue("exported" if version == 2 else "exported3")
    archive = exports["apidsm"] if kind == "default" else \
        request.getfixturevalue("exported_self_contained" if version == 2 else "exported3_self_contained")
    work = tmp_path / "work"
    work.mkdir()
    done = machines.run([str(command), str(archive), f"--stopTime={STOP}", "--resultFile=out.csv"], keep=keep, way="usr-local", cwd=work)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-3000:]
    assert "error" not in log.lower(), log[-3000:]
    assert sorted(p.name for p in work.iterdir()) == ["out.csv"]
    assert_equal_to_ours(omsimulator_csv(work / "out.csv", "paper_apidsm.paper_apidsm"), ordered_jacobi(exports["apidsm"]))


def test_the_command_line_reports_no_error_on_an_export_of_reference_fmus_with_string_variables(omsimulator, tmp_path):
    """Feedthrough has String inputs and outputs; unconnected, the SSD declares none of them (the
    command line reported two errors for each it met)."""
    from fmi_helpers import REFERENCE_FMUS

    from cosim.master.ssp import write_ssp
    from cosim.master.system import Connection, System

    feedthrough = REFERENCE_FMUS / "Feedthrough.fmu"
    if not feedthrough.is_file():
        pytest.skip(f"the Reference FMUs are not at {REFERENCE_FMUS}")
    system = System(components={"a": str(feedthrough), "b": str(feedthrough)},
                    connections=[Connection("a.Float64_continuous_output", "b.Float64_continuous_input")], stop_time=STOP, step=0.1)
    run_with_nothing_set(omsimulator[0], write_ssp(system, tmp_path / "feedthrough.ssp"), tmp_path / "work")


def test_the_command_line_runs_an_export_with_an_enumeration_connection_and_binding(omsimulator, tmp_path):
    """Feedthrough's Enumeration connected a -> b, a's input bound to the item "Option 2": its
    ssc:Enumeration connectors, the SSD's Enumerations and the binding (by the item's number)
    read without an error, and b's output is 2 from the start, as in our run of the same archive."""
    from fmi_helpers import REFERENCE_FMUS

    from cosim.master.ssp import write_ssp
    from cosim.master.system import Connection, System

    feedthrough = REFERENCE_FMUS / "Feedthrough.fmu"
    if not feedthrough.is_file():
        pytest.skip(f"the Reference FMUs are not at {REFERENCE_FMUS}")
    system = System(components={"a": str(feedthrough), "b": str(feedthrough)},
                    connections=[Connection("a.Enumeration_output", "b.Enumeration_input")],
                    parameters={"a.Enumeration_input": "Option 2"}, stop_time=STOP, step=0.1)
    archive = write_ssp(system, tmp_path / "enumeration.ssp")
    work = tmp_path / "work"
    run_with_nothing_set(omsimulator[0], archive, work)
    with open(work / "out.csv", newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    column = rows[0].index("system.system.b.Enumeration_output")
    theirs = {round(float(row[0]), 9): int(row[column]) for row in rows[1:]}
    with open_system(archive) as read, Master(read) as m:
        r = m.run()
    ours = {round(t, 9): e for t, e in zip(r.column("time"), r.column("b.Enumeration_output"))}
    assert set(theirs) == set(ours) and theirs == ours and set(ours.values()) == {2}, (theirs, ours)


@pytest.mark.parametrize("algorithm", (None, "jacobi"))
def test_the_command_line_runs_a_users_declared_feedback_loop_with_our_ordered_jacobi_numbers(omsimulator, algorithm, tmp_path):
    """frank's DC motor and PI controller (tests/users/frank), built with `cosim build-fmu`: their
    declared dependencies leave OMSimulator no algebraic loop, and it steps in dependency order
    as our ordered Jacobi does, also for an archive that names Jacobi (an annotation of ours, which
    it skips)."""
    from cosim.toolchain.user import build_user_fmu

    frank = Path(__file__).parent / "users" / "frank"
    fmus = [f"{instance}={build_user_fmu(frank / f'{model}.py', [], tmp_path / 'fmus')}" for instance, model in
            (("motor", "DCMotor"), ("pi", "SpeedPI"))]
    archive = tmp_path / "loop.ssp"
    chosen = ["--algorithm", algorithm] if algorithm else []
    assert cosim(["export", "--fmu", fmus[0], "--fmu", fmus[1], "--connect", "motor.omega=pi.omega", "--connect", "pi.V=motor.V",
                  "--stop-time", str(STOP), *chosen, "--out", str(archive)]) == 0
    work = tmp_path / "work"
    log = run_with_nothing_set(omsimulator[0], archive, work)
    assert "Alg. loop" not in log, log[-3000:]
    with open(work / "out.csv", newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    column = rows[0].index("system.system.motor.omega")
    theirs = {round(float(row[0]), 9): [float(row[column])] for row in rows[1:]}
    with open_system(archive) as system, Master(system, algorithm="ordered-jacobi") as m:
        r = m.run()
    assert_equal_to_ours(theirs, {round(t, 9): [w] for t, w in zip(r.column("time"), r.column("motor.omega"))})


@pytest.fixture(scope="module")
def exported_with_model_exchange(fmus, tmp_path_factory):
    """The paper's loop through two model exchange FMUs (Reference Feedthroughs offering model
    exchange alone: plant.q[1] -> controller.q[1], controller.tau[1] -> plant.tau[1]) and a
    Reference VanDerPol beside it, written by write_ssp: the SSP's implementation attributes and
    OMSimulator's solver annotations (its importer nests each model exchange FMU in a system of
    its own, and needs at least two such solvers beside co-simulation FMUs)."""
    import reference_build

    from cosim.master.ssp import write_ssp
    from cosim.master.system import Connection
    from cosim.paper.system import paper_system

    plain = paper_system("apidsm", str(fmus["TwoLinkArm"].parent))
    plain.stop_time = STOP
    ft = str(reference_build.built("Feedthrough", 2, "me"))
    through = [Connection("plant.q[1]", "ft1.Float64_continuous_input"), Connection("ft1.Float64_continuous_output", "controller.q[1]"),
               Connection("controller.tau[1]", "ft2.Float64_continuous_input"), Connection("ft2.Float64_continuous_output", "plant.tau[1]")]
    mixed = plain.copy(components={**plain.components, "ft1": ft, "ft2": ft, "vdp": str(reference_build.built("VanDerPol", 2, "me"))},
                       connections=[c for c in plain.connections if c.dst not in ("controller.q[1]", "plant.tau[1]")] + through,
                       solvers={"vdp": "cvode:rtol=1e-10:max_steps=100000"})
    out = tmp_path_factory.mktemp("exported-me")
    return plain, write_ssp(mixed, out / "mixed.ssp", name="mixed")


def test_the_python_api_runs_our_export_of_model_exchange_and_co_simulation_fmus(omsimulator, exported_with_model_exchange, tmp_path):
    """Ours: the loop through the model exchange Feedthroughs equals the paper's loop to the bit
    (each is an identity with direct feedthrough, exchanged in dependency order). OMSimulator's
    run of the same SSP equals ours to 1e-9 rad at every point (its CSV's 12 digits), and its
    VanDerPol under its CVODE at the tolerance the SSP gives (1e-10) equals ours (our CVODE at
    rtol 1e-10) to 1e-6 (measured: 3.3e-9).  OMSimulator's command line refuses a model exchange
    FMU in a system (it says the FMU "doesn't support co-simulation mode"); its Python API
    imports it."""
    from cosim.master.ssp import open_system

    plain, archive = exported_with_model_exchange
    with open_system(archive) as system:
        assert system.interfaces == {"ft1": "me", "ft2": "me", "vdp": "me"} and system.solvers["vdp"].startswith("cvode:rtol=1e-10")
        ours = Master(system).run()
    alone = Master(plain).run()
    assert all(ours.column(f"plant.{n}") == alone.column(f"plant.{n}") for n in Q)
    _, api = omsimulator
    work = tmp_path / "work"
    work.mkdir()
    done = subprocess.run([sys.executable, "-c", API_RUN, str(archive), str(STOP)], cwd=work, capture_output=True, text=True,
                          timeout=600, env={"PYTHONPATH": str(api), "PATH": "/usr/bin:/bin"})
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-3000:]
    assert "[fmi2Error]" not in log and "[fmi2Warning]" not in log, log[-3000:]
    theirs = omsimulator_csv(work / "out.csv", "mixed")
    by_time = {round(t, 9): [ours.column(f"plant.{n}")[k] for n in Q] for k, t in enumerate(ours.column("time"))}
    assert_equal_to_ours(theirs, by_time)
    with open(work / "out.csv", newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    column = rows[0].index("mixed.vdp.x0")
    vdp = {round(float(row[0]), 9): float(row[column]) for row in rows[1:]}
    gap = max(abs(vdp[round(t, 9)] - x) for t, x in zip(ours.column("time"), ours.column("vdp.x0")))
    assert gap < 1e-6, gap
