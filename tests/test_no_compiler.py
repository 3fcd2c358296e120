"""A machine with no C compiler and no Python headers (a slim container, most desktops), imitated
in a private mount namespace: every compiler on PATH is /dev/null, /usr/include and each pyenv
CPython's include folder are empty.  There the README's install (into a new venv, from a copy of
the project's files) and ``cosim build`` give FMUs whose libraries are the package's prebuilt ones,
byte for byte; fmusim under ``env -i`` and OMSimulator's command line run them; the master runs
its C loop."""
import os
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import machines
import pytest
from fmi_helpers import shared_tool

from cosim.toolchain import shim

ROOT = Path(__file__).resolve().parent.parent
FMUSIM = shared_tool("fmusim")
OMSIMULATOR = shared_tool("omsimulator-linux64.tar.xz")

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a Linux mount namespace")]

HIDE = r"""
set -e
for f in /usr/bin/cc /usr/bin/c89 /usr/bin/c99 /usr/bin/gcc* /usr/bin/*-linux-gnu-gcc* /usr/bin/clang* /usr/bin/tcc /usr/local/bin/cc; do
    [ -e "$f" ] && mount --bind /dev/null "$f"
done
mount -t tmpfs none /usr/include
for d in "$PYENV_VERSIONS"/*/include; do [ -d "$d" ] && mount -t tmpfs none "$d"; done
exec "$@"
"""

INSTALL = r"""
set -e
cd "$WORK"
if cc --version >/dev/null 2>&1 || gcc --version >/dev/null 2>&1; then echo "a compiler is still here"; exit 9; fi
"$PYTHON" -c "import sysconfig, os, sys; sys.exit(9 if os.path.exists(sysconfig.get_paths()['include'] + '/Python.h') else 0)"
"$PYTHON" -m venv venv
. venv/bin/activate
python -m pip install --quiet -e "$SOURCE"
cosim build --out fmus
cosim export --out paper.ssp --fmu-dir fmus --stop-time 2.2
python -c "from cosim.master import native; run, why = native.library(); print('C loop' if run else why)"
"""


def project_copy(target: Path) -> Path:
    """The project's files as a fresh clone has them (and this work tree's new ones)."""
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True,
                            check=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        if (ROOT / name).is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, target / name)
    return target


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(the work folder, what the install printed) of the README's install and cosim build on the
    imitated machine."""
    reason = machines.why_not()
    if reason:
        pytest.skip(reason)
    work = tmp_path_factory.mktemp("no-compiler")
    source = project_copy(work / "source")
    env = {**os.environ, "WORK": str(work), "SOURCE": str(source), "PYTHON": sys._base_executable if hasattr(sys, "_base_executable") else sys.executable,
           "PYENV_VERSIONS": str(machines.PYENV_VERSIONS)}
    env.pop("VIRTUAL_ENV", None)
    env["PATH"] = os.pathsep.join(p for p in env["PATH"].split(os.pathsep) if not p.startswith(str(ROOT)))
    done = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", HIDE, "hide", "sh", "-c", INSTALL], env=env,
                          capture_output=True, text=True, timeout=1500)
    assert done.returncode == 0, (done.stdout + done.stderr)[-4000:]
    return work, done.stdout


def test_the_install_builds_fmus_whose_libraries_are_the_packages_prebuilt_ones(installed):
    work, _ = installed
    for name in ("TwoLinkArm", "APIDSMController", "ITSMController", "ANFTSMController"):
        with zipfile.ZipFile(work / "fmus" / f"{name}.fmu") as z:
            for target in (shim.linux(shim.MACHINE), shim.WINDOWS):
                folder = f"binaries/{target.folder(2)}/{name}"
                assert z.read(folder + target.suffix) == (shim.PREBUILT / target.name / target.front_file(2)).read_bytes()
                assert z.read(folder + ".python" + target.suffix) == (shim.PREBUILT / target.name / target.slave_file).read_bytes()


def test_the_master_there_runs_its_c_loop(installed):
    _, said = installed
    assert said.strip().splitlines()[-1] == "C loop"


@pytest.mark.skipif(not FMUSIM.exists(), reason=f"fmusim is not here ({FMUSIM} is absent)")
def test_fmusim_with_nothing_set_runs_each_fmu_built_there(installed, tmp_path):
    work, _ = installed
    for fmu in sorted((work / "fmus").glob("*.fmu")):
        run = tmp_path / fmu.stem
        run.mkdir()
        done = subprocess.run(["env", "-i", str(FMUSIM), "--interface-type", "cs", "--stop-time", "0.5", "--output-file", "out.csv", str(fmu)],
                              cwd=run, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
        assert sorted(p.name for p in run.iterdir()) == ["out.csv"]


@pytest.mark.skipif(not OMSIMULATOR.exists(), reason=f"OMSimulator is not here ({OMSIMULATOR} is absent)")
def test_omsimulators_command_line_with_nothing_set_runs_the_closed_loop_built_there(installed, tmp_path):
    from test_omsimulator import assert_equal_to_ours, omsimulator_csv, ordered_jacobi, run_with_nothing_set

    work, _ = installed
    with tarfile.open(OMSIMULATOR) as tar:
        tar.extractall(tmp_path / "tool", filter="tar")
    run_with_nothing_set(tmp_path / "tool" / "omsimulator" / "bin" / "OMSimulator", work / "paper.ssp", tmp_path / "run")
    assert_equal_to_ours(omsimulator_csv(tmp_path / "run" / "out.csv", "paper_apidsm.paper_apidsm"), ordered_jacobi(work / "paper.ssp"))
