"""The FMUs' Linux libraries, prebuilt, in place of pythonfmu's.

``status_shim.c`` (FMI 2.0) or ``fmi3_shim.c`` (FMI 3.0, the same Python behind the other
standard's API) is the library the host loads; both include ``python_host.c``, which brings a
CPython 3.10 or newer into a native host that has none (the one a self-contained FMU carries, or
the machine's, the build's version first), keeps one interpreter and one thread state per host
thread for the whole process, and reports refused input as fmi2Error, not fmi2Fatal.
``python_slave.c`` beside it runs the Python slave (what pythonfmu's library does, with a fast
path for Real inputs and outputs), on Python's stable ABI as ``include/python_abi.h`` declares it.

The libraries are compiled once, by ``cosim/toolchain/prebuilt.py`` with a pinned zig for glibc
2.17 and every architecture, and travel in the package (``lib/<platform>/``): the same bytes in
every FMU of a platform.  What differs per build (the build's Python, self-contained or not)
goes into the FMU as ``<modelIdentifier>.python.cfg`` beside the library (``build_config``).
"""
from __future__ import annotations

import os
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

from ...master.errors import UsageError

HERE = Path(__file__).parent
FRONT_SOURCES = {2: HERE / "status_shim.c", 3: HERE / "fmi3_shim.c"}
SHARED_SOURCE = HERE / "python_host.c"  # included by both front libraries
SLAVE_SOURCE = HERE / "python_slave.c"
INCLUDE = HERE / "include"  # the FMI headers and python_abi.h
PREBUILT = HERE / "lib"  # lib/<arch>-linux/{front2,front3,python_slave}.so (prebuilt.py)
ARCHITECTURES = ("x86_64", "aarch64")  # the Linux machines the libraries are built for
MACHINE = {"amd64": "x86_64", "arm64": "aarch64"}.get(os.uname().machine.lower(), os.uname().machine) if hasattr(os, "uname") else ""
FRONT_FILES = {2: "front2.so", 3: "front3.so"}
SLAVE_FILE = "python_slave.so"
INNER_SUFFIX = ".python.so"  # the slave library's name: <modelIdentifier> + this
BUILD_SUFFIX = ".python.cfg"  # what the library knows of the build: <modelIdentifier> + this
BUNDLED_HOME = "python"  # a self-contained FMU's Python home, in binaries/<platform>/


def platform_folder(fmi_version: int, arch: str) -> str:
    """The folder under binaries/ of a Linux ``arch`` (x86_64, aarch64) in an FMU of ``fmi_version``.
    FMI 3.0 names one per architecture; FMI 2.0 names only linux64, which FMPy, fmusim and
    OMSimulator read on aarch64 too, so an FMI 2.0 FMU holds one architecture."""
    return "linux64" if fmi_version == 2 else f"{arch}-linux"


PLATFORMS = {2: platform_folder(2, MACHINE), 3: platform_folder(3, MACHINE)}  # this machine's folders
PLATFORM = PLATFORMS[2]


@dataclass(frozen=True)
class Libraries:
    """The two libraries of one architecture: the one the host loads, and the slave library
    behind it; ``self_contained``: the FMU runs only the Python it carries."""

    front: Path
    slave: Path
    self_contained: bool = False
    fmi_version: int = 2
    arch: str = "x86_64"

    @property
    def platform(self) -> str:
        """The folder under binaries/ the libraries go to."""
        return platform_folder(self.fmi_version, self.arch)


def prebuilt(fmi_version: int = 2, arch: str = MACHINE, self_contained: bool = False) -> Libraries:
    """The package's libraries for ``arch``; a UsageError naming the file where one is missing
    (there is no lesser FMU to build instead)."""
    if fmi_version not in FRONT_FILES:
        raise UsageError(f"FMI version {fmi_version!r} violates the rule: must be 2 or 3")
    if arch not in ARCHITECTURES:
        raise UsageError(f"architecture {arch!r} violates the rule: must be one of {', '.join(ARCHITECTURES)}")
    folder = PREBUILT / f"{arch}-linux"
    libraries = Libraries(folder / FRONT_FILES[fmi_version], folder / SLAVE_FILE, self_contained, fmi_version, arch)
    for path in (libraries.front, libraries.slave):
        if not path.is_file():
            raise UsageError(f"this installation lacks its prebuilt library {path}: reinstall apidsm-cosim, or rebuild the "
                             "libraries with python -m cosim.toolchain.prebuilt (needs ziglang)")
    return libraries


def _fmi_headers() -> Path:
    """The FMI 2.0 and 3.0 headers the libraries (and the tests' C hosts) are compiled with."""
    return INCLUDE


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


def bundled_library() -> str:
    """Where a self-contained FMU carries its libpython, relative to binaries/<platform>/."""
    lib = libpython()
    return f"{BUNDLED_HOME}/lib/{lib.name if lib else ''}"


def python_build_header() -> str:
    """The constants the libraries share with the Python side, as C: the names the Python side
    chooses and the kinds of value reference of fmu_glue.slave (nothing of the build machine:
    the same header, and so the same libraries, wherever it is written)."""
    from fmu_glue import slave

    from ..fmi3 import TIME_VALUE_REFERENCE

    kinds = ", ".join(f"{name} = {getattr(slave, name)}" for name in ("SLOW", "INPUT", "INPUT_NO_FEEDTHROUGH", "OUTPUT"))
    return (f"#define PYTHON_BUNDLED_STDLIB {_c_string(BUNDLED_HOME + '/lib/python3.')}  /* + the minor version */\n"
            f"#define LIBPYTHON_VARIABLE {_c_string(LIBPYTHON_VARIABLE)}\n"
            f"#define INNER_SUFFIX {_c_string(INNER_SUFFIX)}\n"
            f"#define BUILD_SUFFIX {_c_string(BUILD_SUFFIX)}\n"
            f"#define TIME_VALUE_REFERENCE {TIME_VALUE_REFERENCE}u  /* FMI 3.0's independent variable */\n"
            f"enum {{ {kinds} }};  /* what a value reference is to the fast path */\n")


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def build_config(self_contained: bool, glibc_floor: str = "") -> str:
    """What the library reads of the build (python_host.c's read_build): the build's CPython
    version and libpython, or for a self-contained FMU the libpython it carries and the newest
    glibc that Python needs (``glibc_floor``), which the library checks before loading it."""
    lib = libpython()
    library = bundled_library() if self_contained else (str(lib) if lib else "")
    floor = f"glibc_floor={glibc_floor}\n" if self_contained and glibc_floor else ""
    return ("# what this FMU's library knows of its build (cosim build); read when it starts Python\n"
            f"self_contained={int(self_contained)}\npython_minor={sys.version_info.minor}\npython_library={library}\n{floor}")


def install(files: dict[str, bytes], model_identifier: str, libraries: Libraries, glibc: str = "") -> dict[str, bytes]:
    """The archive entries ``files`` with our two libraries and the build's facts as the binaries
    of ``libraries.platform``, in place of pythonfmu's; ``glibc``: the floor of a carried Python."""
    out = dict(files)
    folder = f"binaries/{libraries.platform}/{model_identifier}"
    out[folder + ".so"] = libraries.front.read_bytes()
    out[folder + INNER_SUFFIX] = libraries.slave.read_bytes()
    out[folder + BUILD_SUFFIX] = build_config(libraries.self_contained, glibc).encode()
    return out
