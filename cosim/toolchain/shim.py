"""The FMUs' libraries for Linux and Windows, prebuilt, in place of pythonfmu's: which FMU gets
which, and what each is told of its build.  Their sources and binaries are what an FMU carries
(cosim/runtime/shim/).

``fmi2_front.c`` (FMI 2.0) or ``fmi3_front.c`` (FMI 3.0, the same Python behind the other
standard's API) is the library the host loads; both include ``python_host.inc``, which brings a
CPython 3.10 or newer into a native host that has none (the one a self-contained FMU carries, or
the machine's, the build's version first), keeps one interpreter and one thread state per host
thread for the whole process, and reports refused input as fmi2Error, not fmi2Fatal.
``python_slave.c`` beside it runs the Python slave (what pythonfmu's library does, with a fast
path for Real inputs and outputs), on Python's stable ABI as ``include/python_abi.h`` declares it.

The libraries are compiled once, by ``cosim/toolchain/prebuilt.py`` with a pinned zig for glibc
2.17 and every architecture, and travel in the package (``cosim/runtime/shim/lib/<platform>/``): the same bytes in
every FMU of a platform.  What differs per build (the build's Python, self-contained or not)
goes into the FMU as ``<modelIdentifier>.python.cfg`` beside the library (``build_config``).
"""
from __future__ import annotations

import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

from ..master.errors import UsageError
from ..master.native import architecture
from ..runtime import BUNDLED_HOME, SHIM

HERE = SHIM
FRONT_SOURCES = {2: HERE / "fmi2_front.c", 3: HERE / "fmi3_front.c"}
SHARED_SOURCES = (HERE / "python_host.inc", HERE / "platform.h", HERE / "python_find_posix.inc", HERE / "python_find_windows.inc",
                  HERE / "python_slave_states.inc", HERE / "python_slave_answers.inc", HERE / "python_slave_paths.inc",
                  HERE / "python_slave_exchange.inc")
SLAVE_SOURCE = HERE / "python_slave.c"
INCLUDE = HERE / "include"  # python_abi.h, ours
FMI_HEADERS = HERE / "third_party" / "fmi"  # the FMI 2.0 and 3.0 headers, the Modelica Association's
PREBUILT = HERE / "lib"  # lib/<target>/{front2,front3,python_slave}.so or .dll (prebuilt.py)
ARCHITECTURES = ("x86_64", "aarch64")  # the Linux machines the libraries are built for
MACHINE = architecture()  # this machine's
DEFAULT_ARCH = MACHINE if sys.platform.startswith("linux") and MACHINE in ARCHITECTURES else "x86_64"  # of an FMI 2.0 FMU's linux64
INNER_STEM = ".python"  # the slave library's name: <modelIdentifier> + this + the library suffix
BUILD_SUFFIX = ".python.cfg"  # what the library knows of the build: <modelIdentifier> + this


@dataclass(frozen=True)
class Target:
    """A system the libraries are built for: its architecture and its system (linux, windows),
    named as FMI 3.0 names its binaries' folder (``x86_64-linux``)."""

    arch: str
    system: str = "linux"

    @property
    def name(self) -> str:
        return f"{self.arch}-{self.system}"

    @property
    def suffix(self) -> str:
        return ".dll" if self.system == "windows" else ".so"

    def folder(self, fmi_version: int) -> str:
        """The folder under binaries/ in an FMU of ``fmi_version``.  FMI 3.0 names one per target;
        FMI 2.0 names linux64 and win64 only, and FMPy and fmusim read linux64 on aarch64 too, so
        an FMI 2.0 FMU holds one Linux architecture."""
        if fmi_version == 3:
            return self.name
        return "win64" if self.system == "windows" else "linux64"

    def front_file(self, fmi_version: int) -> str:
        return f"front{fmi_version}{self.suffix}"

    @property
    def slave_file(self) -> str:
        return f"python_slave{self.suffix}"


TARGETS = {t.name: t for t in (*(Target(a) for a in ARCHITECTURES), Target("x86_64", "windows"))}
WINDOWS = TARGETS["x86_64-windows"]


def linux(arch: str) -> Target:
    if arch not in ARCHITECTURES:
        raise UsageError(f"architecture {arch!r} violates the rule: must be one of {', '.join(ARCHITECTURES)}")
    return TARGETS[f"{arch}-linux"]


PLATFORMS = {version: linux(DEFAULT_ARCH).folder(version) for version in (2, 3)}  # this machine's Linux folders
PLATFORM = PLATFORMS[2]


@dataclass(frozen=True)
class Libraries:
    """The two libraries of one target: the one the host loads, and the slave library behind
    it; ``self_contained``: the FMU runs only the Python it carries."""

    front: Path
    slave: Path
    self_contained: bool = False
    fmi_version: int = 2
    target: Target = TARGETS["x86_64-linux"]
    carried: object = None  # a self-contained Linux FMU's CPython (selfcontained.CarriedPython) when not this machine's

    @property
    def arch(self) -> str:
        return self.target.arch

    @property
    def platform(self) -> str:
        """The folder under binaries/ the libraries go to."""
        return self.target.folder(self.fmi_version)

    @property
    def carried_python(self) -> tuple[int, str]:
        """(minor version, sysconfig platform) of the CPython a self-contained FMU of these
        libraries carries: python.org's on Windows (embed.py), the one --target-python named, else
        this machine's."""
        if self.target.system == "windows":
            from . import embed

            return embed.MINOR, "win-amd64"
        return (self.carried.minor if self.carried is not None else sys.version_info.minor), f"linux-{self.arch}"


def prebuilt(fmi_version: int = 2, arch: str = MACHINE, self_contained: bool = False, system: str = "linux") -> Libraries:
    """The package's libraries for ``arch`` on ``system``; a UsageError naming the file where one
    is missing (there is no lesser FMU to build instead)."""
    if fmi_version not in (2, 3):
        raise UsageError(f"FMI version {fmi_version!r} violates the rule: must be 2 or 3")
    target = linux(arch) if system == "linux" else WINDOWS
    folder = PREBUILT / target.name
    libraries = Libraries(folder / target.front_file(fmi_version), folder / target.slave_file, self_contained, fmi_version, target)
    for path in (libraries.front, libraries.slave):
        if not path.is_file():
            raise UsageError(f"this installation lacks its prebuilt library {path}: reinstall apidsm-cosim, or rebuild the "
                             "libraries with python -m cosim.toolchain.prebuilt (needs ziglang)")
    return libraries


def _fmi_headers() -> Path:
    """The FMI 2.0 and 3.0 headers the libraries (and the tests' C hosts) are compiled with."""
    return FMI_HEADERS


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

    from .fmi3 import TIME_VALUE_REFERENCE

    kinds = ", ".join(f"KIND_{name} = {getattr(slave, name)}" for name in ("SLOW", "INPUT", "INPUT_NO_FEEDTHROUGH", "OUTPUT"))
    return (f"#define BUNDLED_HOME {_c_string(BUNDLED_HOME)}\n"
            "#if defined(_WIN32)  /* the folders of a self-contained FMU's Python home: selfcontained.py's layout */\n"
            'static const char *const BUNDLED_STDLIB[] = {"python3%ld.zip", "DLLs", "Lib"};\n'
            "#else\n"
            'static const char *const BUNDLED_STDLIB[] = {"lib/python3.%ld", "lib/python3.%ld/lib-dynload"};\n'
            "#endif\n"
            f"#define LIBPYTHON_VARIABLE {_c_string(LIBPYTHON_VARIABLE)}\n"
            f"#define INNER_SUFFIX {_c_string(INNER_STEM)} PLAT_LIBRARY_SUFFIX\n"
            f"#define BUILD_SUFFIX {_c_string(BUILD_SUFFIX)}\n"
            f"#define TIME_VALUE_REFERENCE {TIME_VALUE_REFERENCE}u  /* FMI 3.0's independent variable */\n"
            f"enum {{ {kinds} }};  /* what a value reference is to the fast path */\n")


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def build_config(self_contained: bool, glibc_floor: str = "", target: Target = TARGETS["x86_64-linux"], carried=None,
                 builder: str = "cosim build") -> str:
    """What the library reads of the build (python_host.inc's read_build): the build's CPython
    version and its library where the build ran on the target's system, or for a self-contained
    FMU the library it carries and the newest glibc that Python needs (``glibc_floor``), which the
    library checks before loading it; the command that builds the FMU (``builder``), which its
    messages name when they advise another build."""
    lib = libpython()
    here = (target.system == "windows") == (sys.platform == "win32")
    minor = sys.version_info.minor
    if self_contained and target.system == "windows":  # python.org's embeddable CPython (embed.py)
        from . import embed

        library, minor = embed.library(), embed.MINOR
    elif self_contained and carried is not None:  # another machine's CPython (cosim build --target-python)
        library, minor = f"{BUNDLED_HOME}/lib/{carried.library.name}", carried.minor
    else:
        library = bundled_library() if self_contained else (str(lib) if lib and here else "")
    floor = f"glibc_floor={glibc_floor}\n" if self_contained and glibc_floor else ""
    return (f"# what this FMU's library knows of its build ({builder}); read when it starts Python\n"
            f"self_contained={int(self_contained)}\npython_minor={minor}\npython_library={library}\n{floor}builder={builder}\n")


def install(files: dict[str, bytes], model_identifier: str, libraries: Libraries, glibc: str = "",
            builder: str = "cosim build") -> dict[str, bytes]:
    """The archive entries ``files`` with our two libraries and the build's facts as the binaries
    of ``libraries.platform``, in place of pythonfmu's; ``glibc``: the floor of a carried Python;
    ``builder``: the command that builds the FMU."""
    out = dict(files)
    folder = f"binaries/{libraries.platform}/{model_identifier}"
    out[folder + libraries.target.suffix] = libraries.front.read_bytes()
    out[folder + INNER_STEM + libraries.target.suffix] = libraries.slave.read_bytes()
    out[folder + BUILD_SUFFIX] = build_config(libraries.self_contained, glibc, libraries.target, libraries.carried, builder).encode()
    return out
