"""The FMUs' Linux libraries, compiled at build time, in place of pythonfmu's.

``status_shim.c`` (FMI 2.0) or ``fmi3_shim.c`` (FMI 3.0, the same Python behind the other
standard's API) is the library the host loads; both include ``python_host.c``, which it brings a CPython 3.10 or newer into a native
host that has none (the one a self-contained FMU carries, or the machine's, the build's version
first; what it needs to know of the build is written here into ``python_build.h``), keeps one
interpreter and one thread state per host thread for the whole process, and reports refused
input as fmi2Error, not fmi2Fatal.  ``python_slave.c`` beside it runs the Python slave (what
pythonfmu's library does, with a fast path for Real inputs and outputs); it is built with
Python's stable ABI, against this interpreter's headers."""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

FRONT_SOURCES = {2: Path(__file__).with_name("status_shim.c"), 3: Path(__file__).with_name("fmi3_shim.c")}
SHARED_SOURCE = Path(__file__).with_name("python_host.c")  # included by both front libraries
SLAVE_SOURCE = Path(__file__).with_name("python_slave.c")
PLATFORMS = {2: "linux64", 3: "x86_64-linux"}  # each standard's name of the Linux binaries' folder
PLATFORM = PLATFORMS[2]
INNER_SUFFIX = ".python.so"  # the slave library's name: <modelIdentifier> + this
BUNDLED_HOME = "python"  # a self-contained FMU's Python home, in binaries/linux64/


@dataclass(frozen=True)
class Libraries:
    """The two compiled libraries: the one the host loads, and the slave library behind it;
    ``self_contained``: the front library runs only the Python the FMU carries."""

    front: Path
    slave: Path
    self_contained: bool = False
    fmi_version: int = 2

    @property
    def platform(self) -> str:
        """The folder under binaries/ the libraries go to."""
        return PLATFORMS[self.fmi_version]


def _fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


LIBPYTHON_VARIABLE = "APIDSM_COSIM_LIBPYTHON"  # the user's choice of libpython for the default FMUs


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


def bundled_library() -> str:
    """Where a self-contained FMU carries its libpython, relative to binaries/linux64/."""
    lib = libpython()
    return f"{BUNDLED_HOME}/lib/{lib.name if lib else ''}"


def python_build_header() -> str:
    """What the libraries know of the build: the Python the FMUs are built with, the names the
    Python side chooses, and the kinds of value reference of fmu_glue.slave."""
    from fmu_glue import slave

    from ..fmi3 import TIME_VALUE_REFERENCE

    lib = libpython()
    kinds = ", ".join(f"{name} = {getattr(slave, name)}" for name in ("SLOW", "INPUT", "INPUT_NO_FEEDTHROUGH", "OUTPUT"))
    return (f"#define PYTHON_MINOR {sys.version_info.minor}\n"
            f"#define PYTHON_LIBRARY {_c_string(str(lib) if lib else '')}\n"
            f"#define PYTHON_BUNDLED {_c_string(bundled_library())}\n"
            f"#define PYTHON_BUNDLED_STDLIB {_c_string(BUNDLED_HOME + '/lib/python3.')}  /* + the minor version */\n"
            f"#define LIBPYTHON_VARIABLE {_c_string(LIBPYTHON_VARIABLE)}\n"
            f"#define INNER_SUFFIX {_c_string(INNER_SUFFIX)}\n"
            f"#define TIME_VALUE_REFERENCE {TIME_VALUE_REFERENCE}u  /* FMI 3.0's independent variable */\n"
            f"enum {{ {kinds} }};  /* what a value reference is to the fast path */\n")


def _compile(compiler: list[str], source: Path, library: Path, includes: list[Path], libraries: list[str], defines=()) -> str:
    """Compile one library; "" or the compiler's last line of complaint."""
    command = [*compiler, "-shared", "-fPIC", "-O2", "-Wall", *(f"-D{d}" for d in defines), *(f"-I{i}" for i in includes),
               str(source), "-o", str(library), *libraries]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode == 0:
        return ""
    return done.stderr.strip().splitlines()[-1] if done.stderr.strip() else f"exit code {done.returncode}"


def compile_shim(out_dir: Path, self_contained: bool = False, fmi_version: int = 2) -> tuple[Libraries | None, str]:
    """Compile both libraries into ``out_dir``; returns (libraries, "") or (None, why not).
    ``self_contained``: the front library for FMUs that carry their own Python; ``fmi_version``:
    the standard the front library serves (2 or 3)."""
    if not sys.platform.startswith("linux"):
        return None, f"the FMUs' own libraries are built for Linux only (this is {sys.platform})"
    compiler = shlex.split(os.environ.get("CC", "cc"))
    if not shutil.which(compiler[0]):
        return None, f"no C compiler {compiler[0]!r} found (set CC)"
    out_dir = Path(out_dir)
    python_headers = Path(sysconfig.get_paths()["include"])
    if not (python_headers / "Python.h").exists():
        return None, f"Python's C headers are not installed ({python_headers / 'Python.h'} is missing)"
    (out_dir / "python_build.h").write_text(python_build_header(), encoding="utf-8")
    if self_contained and libpython() is None:
        return None, "this Python has no shared libpython to carry"
    front = f"front{fmi_version}{'_self_contained' if self_contained else ''}.so"
    libraries = Libraries(out_dir / front, out_dir / "python_slave.so", self_contained, fmi_version)
    for source, library, includes, links, defines in (
        (FRONT_SOURCES[fmi_version], libraries.front, [out_dir, _fmi_headers()], ["-ldl", "-lpthread"], ["SELF_CONTAINED"] if self_contained else []),
        (SLAVE_SOURCE, libraries.slave, [out_dir, python_headers, _fmi_headers()], ["-ldl"], []),
    ):
        problem = _compile(compiler, source, library, includes, links, defines)
        if problem:
            return None, f"compiling {source.name} failed: {problem}"
    return libraries, ""


def install(files: dict[str, bytes], model_identifier: str, libraries: Libraries) -> dict[str, bytes]:
    """The archive entries ``files`` with our two libraries as the Linux binaries, in place of
    pythonfmu's (its win64 DLL stays in an FMI 2.0 FMU)."""
    out = dict(files)
    out[f"binaries/{libraries.platform}/{model_identifier}.so"] = libraries.front.read_bytes()
    out[f"binaries/{libraries.platform}/{model_identifier}{INNER_SUFFIX}"] = libraries.slave.read_bytes()
    return out
