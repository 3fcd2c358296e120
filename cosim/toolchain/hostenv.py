"""What a native tool needs to run our FMUs on this machine (`cosim host-env`).

pythonfmu's binary runs the FMU's Python code in the interpreter of the process that loads it.
A Python host (FMPy, libcosimpy) has one already.  Our FMUs' own library loads one into a native
host (fmi2_front.c), on Linux and on Windows: the one a self-contained FMU carries, or the
machine's CPython 3.10 or newer; ``native_python`` asks an FMU's own library which (on Linux, the
machine this runs on), so the answer is the library's own search, not a copy of it.  The
environment a preload would need (LD_PRELOAD; PATH and PYTHONHOME on Windows) remains for
unusual setups.  An FMU imports the standard library and what it carries (its model and glue,
pythonfmu's Python part, a user's requirements), and with --site-packages this machine's
packages (requirements.py); ``import_check`` imports it so, in the bare base interpreter.
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import re
import struct
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from ..master.archive import extract_archive
from ..master.binaries import HEADER, architecture_of
from .shim import BUNDLED_HOME, libpython


def native_environment() -> dict[str, str]:
    """The variables a native host needs, as {name: value}.  On Linux only the preload: the
    interpreter our library starts finds its home beside its library and reads no PYTHONHOME."""
    lib = libpython()
    if lib is None:
        raise RuntimeError("this Python is built without a shared libpython; native hosts cannot load pythonfmu FMUs with it")
    if sys.platform == "win32":
        return {"PYTHONHOME": sys.base_prefix, "PATH": f"{lib.parent}{os.pathsep}%PATH%"}
    if sys.platform == "darwin":
        return {"PYTHONHOME": sys.base_prefix, "DYLD_INSERT_LIBRARIES": str(lib)}
    return {"LD_PRELOAD": str(lib)}


def shell_lines(env: dict[str, str]) -> list[str]:
    if sys.platform == "win32":
        return [f"set {k}={v}" for k, v in env.items()]
    return [f"export {k}={v}" for k, v in env.items()]


def base_python() -> str:
    """The interpreter a native host gets: this one's base installation, not a virtual env."""
    return getattr(sys, "_base_executable", None) or sys.executable


@contextlib.contextmanager
def unpacked(fmu: str | Path):
    """Yield (folder, model identifier) of ``fmu`` extracted into a temporary folder, removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="cosim-hostenv-") as work:
        extract_archive(fmu, work, required="modelDescription.xml")
        md = read_model_description(str(Path(work) / "modelDescription.xml"))
        yield Path(work), (md.coSimulation or md.modelExchange).modelIdentifier


def import_check(folder: Path, model: str) -> str | None:
    """Load the FMU's slave the way its library does, in the base interpreter in isolated mode (no
    site-packages, no user paths), with the FMU's resources first on sys.path and the folders its
    resources/sys_path.txt lists appended as its library appends them for that interpreter (its
    carried requirements, this machine's site-packages of a --site-packages build): None if it
    imports and instantiates, else the error."""
    from .requirements import listed_paths

    resources = folder / "resources"
    module = (resources / "slavemodule.txt").read_text().strip()
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]); sys.path += sys.argv[2:]; import importlib; "
        f"m = importlib.import_module({module!r}); getattr(m, {model!r})(instance_name='check', resources=sys.argv[1], visible=False)"
    )
    done = subprocess.run([base_python(), "-I", "-S", "-c", code, str(resources), *listed_paths(resources, *base_python_tag())],
                          capture_output=True, text=True)
    if done.returncode == 0:
        return None
    lines = done.stderr.strip().splitlines()
    return lines[-1] if lines else f"exit code {done.returncode}"


def base_python_tag() -> tuple[int, str]:
    """(minor, sysconfig platform) of base_python(): this interpreter's, of which a virtual
    environment is a copy."""
    return sys.version_info.minor, sysconfig.get_platform()


@dataclass(frozen=True)
class NativePython:
    """What an FMU's Linux library starts in a native host on this machine: ``library`` and
    ``home`` of the CPython ``version``, ``carried`` when it is the FMU's own, or the ``problem``
    that host would be told (or that keeps it from loading the FMU at all); not ``ours`` when
    the FMU's library is not this project's."""

    library: str = ""
    home: str = ""
    version: str = ""
    carried: bool = False
    problem: str = ""
    ours: bool = True


def built_for(folder: Path, model: str) -> dict[str, str]:
    """{binaries/<platform>: architecture} of an extracted FMU's ``folder``, for the platform
    folders that hold the model's library."""
    out = {}
    binaries = folder / "binaries"
    for platform in sorted(binaries.iterdir()) if binaries.is_dir() else ():
        library = next((platform / f"{model}{suffix}" for suffix in (".so", ".dll", ".dylib") if (platform / f"{model}{suffix}").is_file()), None)
        if library is not None:
            with open(library, "rb") as f:
                out[f"binaries/{platform.name}"] = architecture_of(f.read(HEADER))
    return out


def is_ours(folder: Path, model: str) -> bool:
    """Whether an extracted FMU's library is this project's: the build record beside it, or the
    entry point only ours has."""
    from .shim import BUILD_SUFFIX

    for platform in (folder / "binaries").glob("*"):
        if (platform / f"{model}{BUILD_SUFFIX}").is_file():
            return True
        library = platform / f"{model}.so"
        if library.is_file() and b"cosim_native_python" in library.read_bytes():
            return True
    return False


def native_python(folder: Path, model: str) -> NativePython:
    """Ask the library for this machine (Linux) of the FMU extracted in ``folder`` which
    interpreter it would start in a native host here."""
    from .shim import MACHINE

    if not sys.platform.startswith("linux"):
        return NativePython(problem=f"the FMUs' own libraries are Linux's (this is {sys.platform})")
    ours = is_ours(folder, model)
    platforms = built_for(folder, model)
    here = next((folder / name for name, arch in platforms.items() if arch == f"{MACHINE} Linux"), None)
    if here is None:
        return NativePython(problem=f"it has no library for this machine ({MACHINE} Linux): it runs on {described(platforms)}", ours=ours)
    try:
        answer = ctypes.CDLL(str(here / f"{model}.so")).cosim_native_python
    except (OSError, AttributeError):
        return NativePython(problem="not built by this project: its library does not say which Python it loads", ours=False)
    answer.restype = ctypes.c_char_p
    library, home, *rest = answer().decode("utf-8", "replace").split("\n", 2)
    if not library:
        return NativePython(problem="\n".join([home, *rest]))
    carried = Path(library).resolve().is_relative_to((here / BUNDLED_HOME).resolve())
    if carried:
        library, home = str(Path(library).relative_to(here)), BUNDLED_HOME
    return NativePython(library, home, rest[0] if rest else "", carried)


def described(platforms: dict[str, str]) -> str:
    """"x86_64 Linux (binaries/linux64) and x86_64 Windows (binaries/win64)"."""
    return " and ".join(f"{arch} ({name})" for name, arch in platforms.items()) or "no platform (it has no binaries)"


def glibc_floor(files: dict[str, bytes]) -> str | None:
    """The newest GLIBC_x.y symbol version any ELF file among ``files`` (an FMU's entries) needs:
    the oldest glibc it runs on.  None when none needs one."""
    versions = set()
    for data in files.values():
        if data[:4] == b"\x7fELF" and data[4] == 2:  # 64-bit
            versions |= _needed_versions(data)
    numbers = [tuple(int(x) for x in v.split(".")) for v in (m.group(1) for m in map(re.compile(r"GLIBC_([0-9.]+)$").match, versions) if m)]
    return ".".join(map(str, max(numbers))) if numbers else None


def _needed_versions(elf: bytes) -> set[str]:
    """The version names of an ELF64 little-endian file's SHT_GNU_verneed section."""
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", elf, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize) for i in range(shnum)]
    names = set()
    for _, kind, _, _, offset, _, link, count, _, _ in sections:
        if kind != 0x6FFFFFFE:  # SHT_GNU_verneed
            continue
        strings = sections[link][4]
        entry = offset
        for _ in range(count):
            _, aux_count, _, aux, following = struct.unpack_from("<HHIII", elf, entry)
            at = entry + aux
            for _ in range(aux_count):
                _, _, _, name, after = struct.unpack_from("<IHHII", elf, at)
                names.add(elf[strings + name:elf.index(b"\0", strings + name)].decode())
                at += after
            entry += following
    return names
