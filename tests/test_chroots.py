"""Our FMUs on real other machines: Debian userlands made by debootstrap from Debian's archive
(tests/chroots.py), each run as a foreign native host would run them, with nothing set.

- bookworm with no Python at all: the self-contained FMUs (FMI 2.0 and 3.0; their Python:
  cosim/toolchain/selfcontained.py) in a C host and in
  fmusim give the default FMUs' numbers to the bit, and OMSimulator's command line runs their
  closed loop;
- trixie with only Debian's libpython3.13 (no .pyc in its standard library): the default FMUs
  give the same numbers, and cache their bytecode in the user's cache, never beside the sources;
- bullseye (glibc 2.31, Python 3.9): our libraries load (glibc 2.17 is their floor), a default
  FMU names Python 3.9 as too old, a self-contained one runs or says which glibc it needs;
- Ubuntu 22.04 with no Python (glibc 2.35, the self-contained FMU's floor exactly): it runs;
- arm64 bookworm under qemu: the aarch64 libraries in a C host with Debian's python3, and an
  FMPy-only venv, against this machine's x86_64 numbers over the paper's 10 s.

The C hosts are tests/native's, compiled by the pinned zig for glibc 2.17 and each architecture.
"""
import csv
import sys
import zipfile

import chroots
import numpy as np
import pytest
from fmi_helpers import shared_tool
from fmpy import extract
from native_hosts import PLANT_OUT, TORQUE, compile_host, fmpy_loop, fmpy_run, native_loop, native_run
from test_omsimulator import exported, exported_self_contained  # noqa: F401 (fixtures)

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="chroots are Linux's")]

FMUSIM = shared_tool("fmusim")
PLANT_CASE = ({"m2": 1.7, "payload_time": 0.1}, {"tau[1]": 20.0, "tau[2]": -4.0}, ["q[1]", "q[2]", "qdot[1]", "qdot[2]"])
PAPER_STEPS = 10_000  # the paper's 10 s at 1 ms


def in_chroot(name, env=None):
    """A runner for native_hosts: argv inside machine ``name``, the folders it reads bound in."""
    def runner(argv, cwd, folders):
        with chroots.mounted(name, *folders):
            return chroots.run(name, argv, cwd=str(cwd), env=env)
    return runner


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """{(arch, name): path} of tests/native's hosts built by zig for glibc 2.17."""
    folder = tmp_path_factory.mktemp("chroot-hosts")
    return {(arch, name): compile_host(folder, name, arch) for arch in ("x86_64", "aarch64") for name in ("loop_host", "fmi_host")}


@pytest.fixture(scope="module")
def reference_loop(fmus):
    return fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"])


def test_bookworm_has_no_python_and_runs_the_self_contained_fmus_with_the_default_fmus_numbers(hosts, self_contained_fmus, reference_loop):
    root = chroots.require("bookworm-bare")
    assert not list(root.glob("usr/bin/python3*")) and not list(root.glob("usr/lib/*/libpython3*")) and not list(root.glob("usr/lib/python3*"))
    rows, done = native_loop(hosts["x86_64", "loop_host"], self_contained_fmus["TwoLinkArm"], self_contained_fmus["APIDSMController"],
                             loops=2, thread="thread", runner=in_chroot("bookworm-bare"))
    assert done.returncode == 0, done.stderr[-3000:]
    assert rows[0] == reference_loop and rows[1] == reference_loop


def fmusim_rows(name, fmu, tmp_path, env=None):
    """fmusim (the Reference FMUs' importer) runs ``fmu`` for 0.5 s inside machine ``name``."""
    if not FMUSIM.exists():
        pytest.skip(f"fmusim is not here ({FMUSIM} is absent)")
    work = tmp_path / "work"
    work.mkdir(mode=0o777)
    (work / "in").mkdir()
    fmu_copy = work / "in" / fmu.name
    fmu_copy.write_bytes(fmu.read_bytes())
    argv = [str(FMUSIM), "--interface-type", "cs", "--stop-time", "0.5", "--output-interval", "1e-3", "--output-file", str(work / "out.csv"),
            str(fmu_copy)]
    with chroots.mounted(name, FMUSIM.parent):
        inside = chroots.root(name) / str(work).lstrip("/")
        inside.parent.mkdir(parents=True, exist_ok=True)
        import shutil

        shutil.copytree(work, inside, dirs_exist_ok=True)
        try:
            done = chroots.run(name, argv, cwd=str(work), env=env)
            out = inside / "out.csv"
            rows = list(csv.reader(out.open(newline=""))) if out.exists() else None
        finally:
            shutil.rmtree(inside, ignore_errors=True)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    return rows


@pytest.mark.parametrize("version", [2, 3])
def test_fmusim_in_bookworm_without_python_runs_the_self_contained_plant_with_fmpys_numbers(
        request, tmp_path, version, fmus, fmus3):
    chroots.require("bookworm-bare")
    carried = request.getfixturevalue("self_contained_fmus" if version == 2 else "self_contained_fmus3")["TwoLinkArm"]
    default = (fmus if version == 2 else fmus3)["TwoLinkArm"]
    compare_with_fmpy(fmusim_rows("bookworm-bare", carried, tmp_path), default)


def compare_with_fmpy(rows, default):
    from fmpy import simulate_fmu

    header, values = rows[0], np.array(rows[1:], dtype=float)
    ours = simulate_fmu(str(default), stop_time=0.5, output_interval=1e-3, output=header[1:])
    assert len(values) == len(ours) == 501
    for k, column in enumerate(header):
        np.testing.assert_allclose(values[:, k], ours[column], rtol=1e-14, atol=1e-14, err_msg=column)  # its CSV: 16 digits


def test_trixie_with_only_debians_libpython_runs_the_default_fmus_with_our_numbers(hosts, fmus, reference_loop):
    root = chroots.require("trixie-libpython")
    assert not list(root.glob("usr/bin/python3*")) and list(root.glob("usr/lib/x86_64-linux-gnu/libpython3.13.so.1.0"))
    rows, done = native_loop(hosts["x86_64", "loop_host"], fmus["TwoLinkArm"], fmus["APIDSMController"], runner=in_chroot("trixie-libpython"))
    assert done.returncode == 0, done.stderr[-3000:]
    assert rows[0] == reference_loop


def test_fmusim_in_trixie_runs_the_default_fmi3_plant_with_fmpys_numbers(tmp_path, fmus3):
    chroots.require("trixie-libpython")
    compare_with_fmpy(fmusim_rows("trixie-libpython", fmus3["TwoLinkArm"], tmp_path), fmus3["TwoLinkArm"])


def test_in_trixie_bytecode_goes_to_the_users_cache_and_nowhere_else_and_pythondontwritebytecode_turns_it_off(hosts, fmus):
    root = chroots.require("trixie-libpython")
    stdlib = root / "usr/lib/python3.13"
    assert not list(stdlib.glob("__pycache__/*.pyc")), "the machine should have no bytecode of its own"
    import shutil

    # the cache's folder: $XDG_CACHE_HOME/apidsm-cosim/pycache where it is set (here under HOME, so
    # that a cache written to ~/.cache regardless is seen), else ~/.cache/apidsm-cosim/pycache
    for home, env, cache in (("/tmp/home-cached", {}, ".cache/apidsm-cosim/pycache/"),
                             ("/tmp/home-xdg", {"XDG_CACHE_HOME": "/tmp/home-xdg/xdg"}, "xdg/apidsm-cosim/pycache/"),
                             ("/tmp/home-off", {"PYTHONDONTWRITEBYTECODE": "1"}, None)):
        inside = root / home.lstrip("/")
        shutil.rmtree(inside, ignore_errors=True)
        inside.mkdir(parents=True)
        done = native_run(hosts["x86_64", "fmi_host"], fmus["TwoLinkArm"], *PLANT_CASE, {},
                          runner=in_chroot("trixie-libpython", {"HOME": home, **env}))
        assert done.returncode == 0, done.stderr[-3000:]
        cached = sorted(p.relative_to(inside).as_posix() for p in inside.rglob("*.pyc"))
        if cache is None:
            assert cached == []
        else:
            assert cached and all(c.startswith(cache) for c in cached), cached
            assert any(c.startswith(f"{cache}usr/lib/python3.13/") for c in cached), cached
        shutil.rmtree(inside)
    assert not list(stdlib.rglob("*.pyc")), "nothing is written into the system's standard library"


def test_bullseye_loads_our_library_and_a_default_fmu_names_python_3_9_as_too_old(hosts, fmus):
    chroots.require("bullseye")
    done = native_run(hosts["x86_64", "fmi_host"], fmus["TwoLinkArm"], *PLANT_CASE, {}, runner=in_chroot("bullseye"))
    assert done.returncode == 2, done.stderr  # a refused fmi2Instantiate, no crash, no loader error
    assert "libpython3.9.so.1.0 (Python 3.9." in done.stderr and "older than 3.10)" in done.stderr, done.stderr
    assert "GLIBC" not in done.stderr


def test_bullseye_runs_a_self_contained_fmu_or_it_says_which_glibc_its_python_needs(hosts, self_contained_fmus, fmus):
    chroots.require("bullseye")
    fmu = self_contained_fmus["TwoLinkArm"]
    config = zipfile.ZipFile(fmu).read("binaries/linux64/TwoLinkArm.python.cfg").decode()
    floor = tuple(int(x) for x in config.split("glibc_floor=")[1].split()[0].split("."))
    done = native_run(hosts["x86_64", "fmi_host"], fmu, *PLANT_CASE, {}, runner=in_chroot("bullseye"))
    if floor <= (2, 31):
        assert done.returncode == 0, done.stderr
        assert [[float(x) for x in line.split()] for line in done.stdout.splitlines()] == fmpy_run(fmus["TwoLinkArm"], *PLANT_CASE)
    else:
        assert done.returncode == 2, done.stderr
        said = [line for line in done.stderr.splitlines() if "glibc" in line]
        assert len(said) == 1 and f"built for glibc {'.'.join(map(str, floor))} or newer, and this machine has glibc 2.31" in said[0]
        assert "use the default build of this FMU (cosim build)" in said[0]


def test_a_machine_whose_glibc_is_the_self_contained_fmus_floor_exactly_runs_it(hosts, self_contained_fmus, fmus):
    """Ubuntu 22.04's glibc 2.35 is what CI's CPython (and so its self-contained FMU) asks for:
    the check lets an equal glibc through, and the numbers are the Linux ones."""
    chroots.require("jammy-bare")
    fmu = self_contained_fmus["TwoLinkArm"]
    config = zipfile.ZipFile(fmu).read("binaries/linux64/TwoLinkArm.python.cfg").decode()
    floor = config.split("glibc_floor=")[1].split()[0]
    if floor != "2.35":
        pytest.skip(f"this build's self-contained FMU asks for glibc {floor}, not jammy's 2.35 (CI's CPython asks for 2.35)")
    done = native_run(hosts["x86_64", "fmi_host"], fmu, *PLANT_CASE, {}, runner=in_chroot("jammy-bare"))
    assert done.returncode == 0, done.stderr
    assert [[float(x) for x in line.split()] for line in done.stdout.splitlines()] == fmpy_run(fmus["TwoLinkArm"], *PLANT_CASE)


@pytest.fixture(scope="module")
def aarch64_fmus(tmp_path_factory):
    """The four FMUs for aarch64: FMI 2.0 (cosim build --arch aarch64)."""
    from cosim.toolchain.build import build_all

    out = tmp_path_factory.mktemp("aarch64")
    return {p.stem: p for p in build_all(out, arch="aarch64")}


def test_arm64_runs_the_papers_closed_loop_in_a_c_host_within_1e_9_rad_of_x86_64_over_10_s(hosts, aarch64_fmus, fmus):
    chroots.require("arm64-bookworm")
    rows, done = native_loop(hosts["aarch64", "loop_host"], aarch64_fmus["TwoLinkArm"], aarch64_fmus["APIDSMController"],
                             runner=in_chroot("arm64-bookworm"), steps=PAPER_STEPS)
    assert done.returncode == 0, done.stderr[-3000:]
    ours = np.array(rows[0])
    reference = np.array(fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"], steps=PAPER_STEPS))
    assert ours.shape == reference.shape == (PAPER_STEPS + 1, 1 + len(PLANT_OUT) + len(TORQUE))
    assert np.array_equal(ours[:, 0], reference[:, 0])
    assert np.max(np.abs(ours[:, 1:3] - reference[:, 1:3])) <= 1e-9  # q[1], q[2] in rad


ARM_FMPY = r"""
import sys, json
from fmpy import simulate_fmu
rows = {}
for fmu in sys.argv[1:]:
    r = simulate_fmu(fmu, stop_time=0.5, output_interval=1e-3, output=["q[1]", "q[2]"], start_values={"m2": 1.7})
    rows[fmu] = [list(map(float, r["q[1]"])), list(map(float, r["q[2]"]))]
print(json.dumps(rows))
"""


def test_an_fmpy_only_venv_on_arm64_runs_the_fmi2_and_the_fmi3_plant_with_x86_64s_numbers(tmp_path, aarch64_fmus, fmus, fmus3):
    import json

    from fmpy import simulate_fmu

    chroots.require("arm64-bookworm")
    arm = {"fmi2": aarch64_fmus["TwoLinkArm"], "fmi3": fmus3["TwoLinkArm"]}
    folder = tmp_path / "in"
    folder.mkdir()
    paths = {}
    for kind, fmu in arm.items():
        paths[kind] = folder / f"{kind}-{fmu.name}"
        paths[kind].write_bytes(fmu.read_bytes())
    (folder / "run.py").write_text(ARM_FMPY)
    with chroots.mounted("arm64-bookworm", folder):
        done = chroots.run("arm64-bookworm", [f"{chroots.FMPY_VENV}/bin/python", str(folder / "run.py"), *map(str, paths.values())])
    assert done.returncode == 0, done.stderr[-3000:]
    got = json.loads(done.stdout.splitlines()[-1])  # FMPy 0.3.32 on aarch64 first says its logger proxy (an x86_64 library) does not load
    for kind, default in (("fmi2", fmus["TwoLinkArm"]), ("fmi3", fmus3["TwoLinkArm"])):
        ours = simulate_fmu(str(default), stop_time=0.5, output_interval=1e-3, output=["q[1]", "q[2]"], start_values={"m2": 1.7})
        for k, name in enumerate(("q[1]", "q[2]")):
            np.testing.assert_allclose(got[str(paths[kind])][k], ours[name], rtol=0, atol=1e-12, err_msg=f"{kind} {name}")


ARM_MODEL_EXCHANGE = r"""
import sys, json
from fmpy import simulate_fmu
rows = {}
for fmu in sys.argv[1:]:  # FMPy carries no SUNDIALS for aarch64 Linux: its Euler
    r = simulate_fmu(fmu, fmi_type="ModelExchange", solver="Euler", stop_time=0.5, output_interval=1e-3, output=["q[1]", "q[2]"],
                     start_values={"tau[1]": 20.0, "tau[2]": 6.0})
    rows[fmu] = [list(map(float, r["q[1]"])), list(map(float, r["q[2]"]))]
print(json.dumps(rows))
"""


def test_an_fmpy_only_venv_on_arm64_integrates_the_plants_model_exchange_interface_with_x86_64s_numbers(tmp_path, aarch64_fmus, fmus,
                                                                                                          fmus3):
    """The aarch64 libraries' model exchange calls (both fronts, the slave library): FMPy's Euler
    on arm64 under qemu gives x86_64's numbers to 1e-12, FMI 2.0 and 3.0."""
    import json

    from fmpy import simulate_fmu

    chroots.require("arm64-bookworm")
    folder = tmp_path / "in"
    folder.mkdir()
    paths = {}
    for kind, fmu in {"fmi2": aarch64_fmus["TwoLinkArm"], "fmi3": fmus3["TwoLinkArm"]}.items():
        paths[kind] = folder / f"{kind}-{fmu.name}"
        paths[kind].write_bytes(fmu.read_bytes())
    (folder / "run.py").write_text(ARM_MODEL_EXCHANGE)
    with chroots.mounted("arm64-bookworm", folder):
        done = chroots.run("arm64-bookworm", [f"{chroots.FMPY_VENV}/bin/python", str(folder / "run.py"), *map(str, paths.values())])
    assert done.returncode == 0, done.stderr[-3000:]
    got = json.loads(done.stdout.splitlines()[-1])
    for kind, default in (("fmi2", fmus["TwoLinkArm"]), ("fmi3", fmus3["TwoLinkArm"])):
        ours = simulate_fmu(str(default), fmi_type="ModelExchange", solver="Euler", stop_time=0.5, output_interval=1e-3,
                            output=["q[1]", "q[2]"], start_values={"tau[1]": 20.0, "tau[2]": 6.0})
        for k, name in enumerate(("q[1]", "q[2]")):
            np.testing.assert_allclose(got[str(paths[kind])][k], ours[name], rtol=0, atol=1e-12, err_msg=f"{kind} {name}")


def test_the_aarch64_fmus_unpacked_hold_the_aarch64_libraries(aarch64_fmus, fmus3):
    from pathlib import Path

    from elftools.elf.elffile import ELFFile

    for fmu, folder in ((aarch64_fmus["TwoLinkArm"], "linux64"), (fmus3["TwoLinkArm"], "aarch64-linux")):
        unzip = Path(extract(str(fmu)))
        for name in ("TwoLinkArm.so", "TwoLinkArm.python.so"):
            with open(unzip / "binaries" / folder / name, "rb") as f:
                assert ELFFile(f).header["e_machine"] == "EM_AARCH64", (fmu, name)


def test_omsimulators_command_line_in_bookworm_without_python_runs_the_self_contained_closed_loop(
        tmp_path, exported, exported_self_contained):  # noqa: F811 (the fixtures imported above)
    """OMSimulator's command line (built on Debian 12) in a real machine with no Python, nothing
    set, /proc mounted (without it, it segfaults): the self-contained export gives our run's q."""
    import tarfile

    from test_omsimulator import STOP, TOOL, assert_equal_to_ours, omsimulator_csv, ordered_jacobi

    root = chroots.require("bookworm-bare")
    if not TOOL.exists():
        pytest.skip(f"OMSimulator is not here ({TOOL} is absent)")
    tool = tmp_path / "tool"
    with tarfile.open(TOOL) as tar:
        tar.extractall(tool, filter="tar")
    work = root / "tmp" / f"oms-{tmp_path.name}"
    work.mkdir(parents=True)
    try:
        with chroots.mounted("bookworm-bare", tool, exported_self_contained.parent):
            done = chroots.run("bookworm-bare", [str(tool / "omsimulator" / "bin" / "OMSimulator"), str(exported_self_contained),
                                                 f"--stopTime={STOP}", "--resultFile=out.csv"], cwd=f"/tmp/{work.name}")
        log = done.stdout + done.stderr
        assert done.returncode == 0, log[-3000:]
        assert "error" not in log.lower(), log[-3000:]
        assert sorted(p.name for p in work.iterdir()) == ["out.csv"]
        assert_equal_to_ours(omsimulator_csv(work / "out.csv", "paper_apidsm.paper_apidsm"), ordered_jacobi(exported["apidsm"]))
    finally:
        import shutil

        shutil.rmtree(work, ignore_errors=True)


@pytest.fixture(scope="module")
def aarch64_self_contained(tmp_path_factory):
    """The four FMUs self-contained for aarch64, carrying the arm64 machine's own CPython
    (cosim build --self-contained --arch aarch64 --target-python its libpython)."""
    from cosim.toolchain.build import build_all

    root = chroots.require("arm64-bookworm")
    out = tmp_path_factory.mktemp("aarch64-self-contained")
    library = root / "usr/lib/aarch64-linux-gnu/libpython3.11.so.1.0"
    return {p.stem: p for p in build_all(out, self_contained=True, arch="aarch64", target_python=str(library))}


ARM_PYTHON = ("/usr/lib/python3.11", "/usr/lib/aarch64-linux-gnu/libpython3.11.so.1.0", "/usr/lib/aarch64-linux-gnu/libpython3.11.so.1",
              "/usr/bin/python3.11")


def test_arm64_without_any_python_runs_the_self_contained_closed_loop_within_1e_9_rad_of_x86_64(hosts, aarch64_self_contained, fmus):
    chroots.require("arm64-bookworm")

    def runner(argv, cwd, folders):
        with chroots.mounted("arm64-bookworm", *folders):
            return chroots.run("arm64-bookworm", argv, cwd=str(cwd), hide=ARM_PYTHON)

    rows, done = native_loop(hosts["aarch64", "loop_host"], aarch64_self_contained["TwoLinkArm"], aarch64_self_contained["APIDSMController"],
                             runner=runner, steps=PAPER_STEPS)
    assert done.returncode == 0, done.stderr[-3000:]
    ours = np.array(rows[0])
    reference = np.array(fmpy_loop(fmus["TwoLinkArm"], fmus["APIDSMController"], steps=PAPER_STEPS))
    assert ours.shape == reference.shape and np.max(np.abs(ours[:, 1:3] - reference[:, 1:3])) <= 1e-9


def test_arm64_without_any_python_a_default_fmu_says_it_found_none(hosts, aarch64_fmus):
    chroots.require("arm64-bookworm")

    def runner(argv, cwd, folders):
        with chroots.mounted("arm64-bookworm", *folders):
            return chroots.run("arm64-bookworm", argv, cwd=str(cwd), hide=ARM_PYTHON)

    done = native_run(hosts["aarch64", "fmi_host"], aarch64_fmus["TwoLinkArm"], *PLANT_CASE, {}, runner=runner)
    assert done.returncode == 2 and "found none on this machine" in done.stderr and "/usr/lib/aarch64-linux-gnu" in done.stderr, done.stderr[-2000:]


@pytest.fixture(scope="module")
def aarch64_norm(tmp_path_factory):
    """dave's Norm on NumPy, self-contained for aarch64 with the arm64 machine's CPython and NumPy
    carried for it (`cosim build-fmu --self-contained --arch aarch64 --target-python` its
    libpython --requirements)."""
    import subprocess
    from pathlib import Path

    from wheels import NUMPY, requirements_file

    root = chroots.require("arm64-bookworm")
    folder = tmp_path_factory.mktemp("aarch64-norm")
    script = Path(__file__).parent / "users" / "dave" / "Norm.py"
    done = subprocess.run([sys.executable, "-m", "cosim", "build-fmu", str(script), "--self-contained", "--arch", "aarch64", "--target-python",
                           str(root / "usr/lib/aarch64-linux-gnu/libpython3.11.so.1.0"), "--requirements",
                           str(requirements_file(folder, NUMPY)), "--out", str(folder / "out")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    return Path(done.stdout.split()[-1])


def test_arm64_without_any_python_runs_a_users_model_on_the_numpy_its_fmu_carries_for_the_boards_cpython(hosts, aarch64_norm):
    """A board's CPython 3.11 carried, NumPy's aarch64 wheel for it: the model's NumPy extension
    modules are aarch64 ones, and the C host on arm64 with Debian's Python hidden gives the
    model's numbers."""
    chroots.require("arm64-bookworm")
    with zipfile.ZipFile(aarch64_norm) as z:
        extensions = [z.read(n) for n in z.namelist() if n.startswith("resources/site-packages/cp311-linux-aarch64/numpy/") and n.endswith(".so")]
        assert "binaries/linux64/python/lib/libpython3.11.so.1.0" in z.namelist()
    assert extensions and {int.from_bytes(e[18:20], "little") for e in extensions} == {183}  # EM_AARCH64

    def runner(argv, cwd, folders):
        with chroots.mounted("arm64-bookworm", *folders):
            return chroots.run("arm64-bookworm", argv, cwd=str(cwd), hide=ARM_PYTHON)

    done = native_run(hosts["aarch64", "fmi_host"], aarch64_norm, {}, {"u": 2.0}, ["y"], {}, runner=runner)
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    assert rows[1][1] == rows[2][1] == 6000.0
