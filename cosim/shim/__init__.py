"""The FMUs' Linux library (``status_shim.c``): compiled at build time and put in each FMU in
front of pythonfmu's library.  It brings the Python the FMU was built with into a native host
that has none (recorded here: the libpython, its version and its home), keeps one interpreter
and one thread state per host thread for the whole process, and reports refused input as
fmi2Error, not fmi2Fatal."""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

SOURCE = Path(__file__).with_name("status_shim.c")
PLATFORM = "linux64"
INNER_SUFFIX = ".pythonfmu.so"  # must match INNER_SUFFIX in status_shim.c


def _fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


LIBPYTHON_VARIABLE = "APIDSM_COSIM_LIBPYTHON"  # must match LIBPYTHON_VARIABLE in status_shim.c


def libpython() -> Path | None:
    """The shared libpython of this interpreter, or None for a static build."""
    if sys.platform == "win32":
        dll = Path(sys.base_prefix) / f"python{sys.version_info.major}{sys.version_info.minor}.dll"
        return dll if dll.exists() else None
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL"), sys.base_prefix + "/lib"):
        if folder and name and (Path(folder) / name).exists():
            return Path(folder) / name
    return None


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def python_build_header() -> str:
    """What the library records of the Python the FMUs are built with."""
    lib = libpython()
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    return (f"#define PYTHON_VERSION {_c_string(version)}\n"
            f"#define PYTHON_LIBRARY {_c_string(str(lib) if lib else '')}\n"
            f"#define PYTHON_HOME {_c_string(sys.base_prefix)}\n")


def compile_shim(out_dir: Path) -> tuple[Path | None, str]:
    """Compile the library into ``out_dir``; returns (library, "") or (None, why not)."""
    if not sys.platform.startswith("linux"):
        return None, f"the FMUs' own library is built for Linux only (this is {sys.platform})"
    compiler = shlex.split(os.environ.get("CC", "cc"))
    if not shutil.which(compiler[0]):
        return None, f"no C compiler {compiler[0]!r} found (set CC)"
    library = Path(out_dir) / "status_shim.so"
    (Path(out_dir) / "python_build.h").write_text(python_build_header(), encoding="utf-8")
    command = [*compiler, "-shared", "-fPIC", "-O2", "-Wall", "-I", str(out_dir), "-I", str(_fmi_headers()), str(SOURCE),
               "-o", str(library), "-ldl", "-lpthread"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        return None, f"compiling the status shim failed: {done.stderr.strip().splitlines()[-1] if done.stderr.strip() else done.returncode}"
    return library, ""


def install(files: dict[str, bytes], model_identifier: str, library: Path) -> dict[str, bytes]:
    """The archive entries ``files`` with ``library`` as the Linux library; pythonfmu's library
    moves beside it."""
    entry = f"binaries/{PLATFORM}/{model_identifier}.so"
    out = dict(files)
    out[f"binaries/{PLATFORM}/{model_identifier}{INNER_SUFFIX}"] = out.pop(entry)
    out[entry] = library.read_bytes()
    return out
