"""The FMI status shim (``status_shim.c``): compiled at build time, wrapped around pythonfmu's
Linux library inside each FMU so that refused input is reported as fmi2Error, not fmi2Fatal."""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

SOURCE = Path(__file__).with_name("status_shim.c")
PLATFORM = "linux64"
INNER_SUFFIX = ".pythonfmu.so"  # must match INNER_SUFFIX in status_shim.c


def _fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_shim(out_dir: Path) -> tuple[Path | None, str]:
    """Compile the shim into ``out_dir``; returns (library, "") or (None, why not)."""
    if not sys.platform.startswith("linux"):
        return None, f"the status shim is built for Linux only (this is {sys.platform})"
    compiler = shlex.split(os.environ.get("CC", "cc"))
    if not shutil.which(compiler[0]):
        return None, f"no C compiler {compiler[0]!r} found (set CC)"
    library = Path(out_dir) / "status_shim.so"
    command = [*compiler, "-shared", "-fPIC", "-O2", "-Wall", "-I", str(_fmi_headers()), str(SOURCE), "-o", str(library), "-ldl", "-lpthread"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        return None, f"compiling the status shim failed: {done.stderr.strip().splitlines()[-1] if done.stderr.strip() else done.returncode}"
    return library, ""


def wrap(fmu: Path, model_identifier: str, shim: Path) -> None:
    """Put ``shim`` in ``fmu`` as its Linux library; pythonfmu's library moves beside it."""
    library = f"binaries/{PLATFORM}/{model_identifier}.so"
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(fmu) as old, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as new:
        for item in old.infolist():
            data = old.read(item)
            if item.filename == library:
                new.writestr(f"binaries/{PLATFORM}/{model_identifier}{INNER_SUFFIX}", data)
                new.writestr(library, shim.read_bytes())
            else:
                new.writestr(item, data)
    os.replace(partial, fmu)
