"""The Reference FMUs of tests/reference_fmus built from their sources with the machine's C
compiler (as their CMake build makes them: FMI_VERSION, DISABLE_PREFIX, both interfaces in one
FMU), once per process, for FMI 2.0 and 3.0; and copies offering one interface alone, as a tool
exports an FMU for someone else's solver."""
import atexit
import os
import re
import shlex
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import fmpy

SOURCES = Path(__file__).parent / "reference_fmus"
MODELS = ("BouncingBall", "VanDerPol", "Dahlquist", "Stair", "Feedthrough")
_BUILT: dict = {}
_FOLDER: list = []


def _folder() -> Path:
    if not _FOLDER:
        _FOLDER.append(Path(tempfile.mkdtemp(prefix="reference-fmus-")))
        atexit.register(shutil.rmtree, _FOLDER[0], True)
    return _FOLDER[0]


def built(model: str, version: int = 2, interface: str | None = None) -> Path:
    """The Reference FMU ``model`` for FMI ``version``: both interfaces, or ``interface`` ("me",
    "cs") alone (the other's element removed from its modelDescription.xml); the test skipped
    without a C compiler."""
    import pytest

    key = (model, version, interface)
    if key in _BUILT:
        return _BUILT[key]
    compiler = shlex.split(os.environ.get("CC", "cc"))
    if not shutil.which(compiler[0]):
        pytest.skip(f"no C compiler ({compiler[0]}) to build the Reference FMU {model} from tests/reference_fmus")
    out = _folder() / f"{model}-fmi{version}-{interface or 'both'}.fmu"
    library = _folder() / f"{model}-{version}" / f"{model}{fmpy.sharedLibraryExtension}"
    if not library.exists():
        library.parent.mkdir(exist_ok=True)
        subprocess.run([*compiler, "-shared", "-fPIC", "-O2", f"-DFMI_VERSION={version}", "-DDISABLE_PREFIX",
                        "-I", str(SOURCES / "include"), "-I", str(SOURCES / model), str(SOURCES / model / "model.c"),
                        str(SOURCES / "src" / f"fmi{version}Functions.c"), str(SOURCES / "src" / "cosimulation.c"),
                        "-o", str(library), "-lm"], check=True)
    description = (SOURCES / model / f"FMI{version}.xml").read_text()
    dropped = {"me": "CoSimulation", "cs": "ModelExchange"}.get(interface)
    if dropped:
        description, count = re.subn(rf"\s*<{dropped}\b[^>]*?(/>|>.*?</{dropped}>)", "", description, count=1, flags=re.S)
        assert count == 1, f"{model}'s FMI{version}.xml has no <{dropped}> to remove"
    platform = fmpy.platform if version == 2 else fmpy.platform_tuple
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as fmu:
        fmu.writestr("modelDescription.xml", description)
        fmu.write(library, f"binaries/{platform}/{library.name}")
    _BUILT[key] = out
    return out
