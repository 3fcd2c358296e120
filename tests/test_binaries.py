"""Which machine an FMU's binaries are for (cosim.master.binaries), read from each library's
header and checked against `file` (libmagic, an independent reader) on real libraries of every
kind at hand; an FMU built for another machine refused before FMPy's loader, in one line naming
what it carries and what this machine is, in the master, `cosim run`, `cosim validate` and `cosim info`."""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmi_helpers import copied_fmu

from cosim.master.binaries import architecture_of, fits, in_archive, this_machine
from cosim.master.component import Component
from cosim.master.errors import ConfigurationError
from cosim.toolchain import shim

SHIM = shim.PREBUILT
FMPY = Path(fmpy.__file__).parent
LIBRARIES = [SHIM / "aarch64-linux" / "front2.so", SHIM / "x86_64-linux" / "front2.so", SHIM / "x86_64-windows" / "front2.dll",
             FMPY / "logging" / "win32" / "logging.dll", FMPY / "logging" / "darwin64" / "logging.dylib", Path(sys.executable).resolve()]
FILE_SAYS = {"ARM aarch64": "aarch64 Linux", "x86-64, version": "x86_64 Linux", "PE32+ executable (DLL) (GUI) x86-64": "x86_64 Windows",
             "PE32+ executable (DLL) (console) x86-64": "x86_64 Windows", "Intel 80386": "x86 Windows",
             "universal binary with 2 architectures: [x86_64": "x86_64+aarch64 macOS"}


@pytest.mark.parametrize("library", LIBRARIES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_the_architecture_read_from_the_header_is_what_file_says(library):
    if shutil.which("file") is None:
        pytest.skip("no `file` command (libmagic) to compare with")
    if not library.is_file():
        pytest.skip(f"{library} is not here")
    said = subprocess.run(["file", "-L", str(library)], capture_output=True, text=True, check=True).stdout
    expected = [arch for words, arch in FILE_SAYS.items() if words in said]
    assert len(expected) == 1, said
    assert architecture_of(library.read_bytes()[:4096]) == expected[0], said


def test_what_fits_this_machine():
    here = this_machine()
    assert fits(here, here) and fits("unknown", here)
    assert fits("x86_64+aarch64 macOS", "aarch64 macOS") and not fits("x86_64+aarch64 macOS", "aarch64 Linux")
    assert not fits("aarch64 Linux", "x86_64 Linux") and not fits("x86_64 Windows", "x86_64 Linux")
    assert architecture_of(b"not a library") == "unknown"


def foreign(fmu, folder, fmi_version: int):
    """``fmu`` with its library for this machine swapped for the aarch64 one (FMI 2.0, in the same
    binaries/linux64), or taken out with the aarch64 one beside it (FMI 3.0, binaries/aarch64-linux)."""
    model = fmu.stem
    arm = (SHIM / "aarch64-linux" / "front2.so").read_bytes()
    Path(folder).mkdir(parents=True, exist_ok=True)
    if fmi_version == 2:
        return copied_fmu(fmu, Path(folder) / fmu.name, {f"binaries/linux64/{model}.so": arm})
    return copied_fmu(fmu, Path(folder) / fmu.name, {f"binaries/aarch64-linux/{model}.so": arm}, dropped="binaries/x86_64-linux/")


needs_x86_64_linux = pytest.mark.skipif(this_machine() != "x86_64 Linux", reason="the foreign binary here is aarch64's: run on x86_64 Linux")


@needs_x86_64_linux
@pytest.mark.parametrize("version", (2, 3), ids=("FMI 2.0", "FMI 3.0"))
def test_an_fmu_for_another_machine_is_refused_naming_what_it_carries(version, toy_fmus, toy_fmus3, tmp_path):
    fmu = foreign(Path((toy_fmus if version == 2 else toy_fmus3)["Gain"]), tmp_path, version)
    with pytest.raises(ConfigurationError) as info:
        Component("g", fmu)
    said = str(info.value)
    assert said.startswith(f"instance 'g': {str(fmu)!r} cannot run here: "), said
    if version == 2:
        assert said.endswith("its binaries/linux64/Gain.so is built for aarch64 Linux, and this machine is x86_64 Linux"), said
    else:
        assert "it has no binaries/x86_64-linux/Gain.so for this machine (x86_64 Linux): it carries " \
               "binaries/aarch64-linux/Gain.so for aarch64 Linux" in said, said
    assert list(in_archive(fmu, "Gain").values()).count("aarch64 Linux") == 1


def test_an_fmu_without_binaries_says_so(toy_fmus, tmp_path):
    fmu = copied_fmu(Path(toy_fmus["Gain"]), tmp_path / "Gain.fmu", {}, dropped="binaries/")
    with pytest.raises(ConfigurationError, match=r"cannot run here: it carries no binary of model 'Gain' \(sources alone"):
        Component("g", fmu)


@pytest.mark.slow
@needs_x86_64_linux
def test_run_validate_and_info_say_it_in_one_line(cosim, toy_fmus, tmp_path):
    fmu = foreign(Path(toy_fmus["Gain"]), tmp_path / "arm", 2)
    reason = "its binaries/linux64/Gain.so is built for aarch64 Linux, and this machine is x86_64 Linux"
    ran = cosim("run", fmu, cwd=tmp_path)
    assert ran.returncode == 1 and ran.stderr.splitlines() == [f"cosim: error: instance 'Gain': {str(fmu)!r} cannot run here: {reason}"]
    checked = cosim("validate", fmu, cwd=tmp_path)
    assert f"  - error: its dynamic checks cannot run: instance 'Gain': {str(fmu)!r} cannot run here: {reason}" in checked.stdout.splitlines()
    told = cosim("info", fmu, cwd=tmp_path)
    lines = told.stdout.splitlines()
    assert told.returncode == 0 and "  binaries for:       linux64 (aarch64 Linux), win64 (x86_64 Windows)" in lines, lines
    assert f"  runs here:          no: {reason}" in lines
    home = cosim("info", toy_fmus["Gain"], cwd=tmp_path).stdout.splitlines()
    assert "  binaries for:       linux64 (x86_64 Linux), win64 (x86_64 Windows)" in home and "  runs here:          yes (x86_64 Linux)" in home
    assert zipfile.ZipFile(fmu).read("binaries/linux64/Gain.so")[:4] == b"\x7fELF"
