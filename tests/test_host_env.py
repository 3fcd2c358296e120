"""`cosim host-env` on users' FMUs (`cosim build-fmu`): it says what each carries (its
requirements and for which CPython, the machine's site-packages it takes), for which machines it
is built (an aarch64 or Windows FMU named as ours, with its architecture), the glibc stated as the
README states it, and its check imports the model as the FMU's library would (its carried and
listed folders on sys.path): exit 0 when every FMU would start here, 1 when one would not."""
import sys
import zipfile
from pathlib import Path

import pytest
from fmi_helpers import copied_fmu
from wheels import requirements_file

from cosim.cli import main as cosim
from cosim.toolchain.shim import MACHINE
from cosim.toolchain.user import build_user_fmu

USERS = Path(__file__).parent / "users"
ALICE, DAVE = USERS / "alice", USERS / "dave"
OTHER = "aarch64" if MACHINE == "x86_64" else "x86_64"

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the FMUs' own libraries are asked on Linux")


def host_env(capsys, *fmus) -> tuple[int, str]:
    capsys.readouterr()
    code = cosim(["host-env", *map(str, fmus)])
    return code, capsys.readouterr().out


@pytest.fixture(scope="module")
def scale(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scale")
    return build_user_fmu(DAVE / "Scale.py", [], folder / "out", requirements=requirements_file(folder))


def test_a_default_fmu_with_a_carried_requirement_is_described_and_starts(scale, capsys):
    code, said = host_env(capsys, scale)
    assert code == 0, said
    assert (f"# Scale.fmu: built by this project (cosim build-fmu) for {MACHINE} Linux (binaries/linux64) and x86_64 Windows "
            "(binaries/win64)") in said
    assert "# Scale.fmu: carries its requirements for any CPython (resources/site-packages): tinyunits 1.0" in said
    assert "its libraries are built for glibc 2.17 or newer (the newest symbol version they ask for: GLIBC_2." in said
    assert said.rstrip().endswith("with the folders its library adds to sys.path: ok")
    assert "standard library" not in said  # no claim that it imports only that


def test_an_fmu_built_for_another_machine_is_ours_with_its_architecture_and_would_not_start_here(scale, tmp_path, capsys):
    other = build_user_fmu(ALICE / "Scaler.py", [ALICE / "model.py", ALICE / "offset.txt"], tmp_path, arch=OTHER)
    code, said = host_env(capsys, scale, other)
    assert code == 1, said
    assert f"# Scaler.fmu: built by this project (cosim build-fmu) for {OTHER} Linux (binaries/linux64) and x86_64 Windows" in said
    assert (f"# Scaler.fmu: a native host here gets: it has no library for this machine ({MACHINE} Linux): it runs on {OTHER} "
            "Linux (binaries/linux64) and x86_64 Windows (binaries/win64)") in said
    assert "not built by this project" not in said and "check: Scaler" not in said


def test_an_fmu_missing_what_it_imports_fails_the_check_and_the_exit(scale, tmp_path, capsys):
    broken = copied_fmu(scale, tmp_path / "Scale.fmu", {}, dropped="resources/site-packages/")
    code, said = host_env(capsys, broken)
    assert code == 1 and "with the folders its library adds to sys.path: ModuleNotFoundError: No module named 'tinyunits'" in said


def test_the_check_runs_the_model_with_its_resources_as_the_fmus_library_gives_them(tmp_path, capsys):
    """alice's Scaler reads offset.txt from its resources when it is made: the check gives it them."""
    code, said = host_env(capsys, build_user_fmu(ALICE / "Scaler.py", [ALICE / "model.py", ALICE / "offset.txt"], tmp_path))
    assert code == 0 and said.rstrip().endswith(": ok"), said


def test_a_site_packages_fmu_takes_numpy_from_here_and_says_so(tmp_path, capsys):
    numpy = pytest.importorskip("numpy")
    norm = build_user_fmu(DAVE / "Norm.py", [], tmp_path / "out", requirements=requirements_file(tmp_path), site_packages=True)
    code, said = host_env(capsys, norm)
    site = Path(numpy.__file__).parents[1]
    assert code == 0, said
    assert f"# Norm.fmu: takes this machine's site-packages in CPython 3.{sys.version_info.minor}: {site} (here)" in said
    assert "No module named" not in said


@pytest.mark.slow  # NumPy's wheels for two CPythons, fetched by pip
def test_a_self_contained_fmu_with_numpy_says_for_which_pythons_it_carries_it_and_starts(self_contained_norm, capsys):
    code, said = host_env(capsys, self_contained_norm)
    assert code == 0, said
    here = f"cp3{sys.version_info.minor}-linux-{MACHINE}"
    assert (f"# Norm.fmu: carries its requirements for CPython 3.{sys.version_info.minor} on linux-{MACHINE} "
            f"(resources/site-packages/{here}): numpy 2.1.3, tinyunits 1.0") in said
    assert "for CPython 3.13 on win-amd64 (resources/site-packages/cp313-win-amd64): numpy 2.1.3, tinyunits 1.0" in said
    assert "a native host here starts the FMU's own CPython" in said and "and the CPython and packages it carries need glibc 2." in said
    assert "No module named" not in said and said.rstrip().endswith(": ok")
    with zipfile.ZipFile(self_contained_norm) as z:
        assert "builder=cosim build-fmu" in z.read("binaries/linux64/Norm.python.cfg").decode()
