"""Which machine an FMU's binaries are for, read from each library's own header (ELF, PE, Mach-O),
not from the name of its platform folder alone: an FMI 2.0 ``binaries/linux64`` holds an x86_64 or
an aarch64 library alike.  What an importer here needs to say why an FMU cannot run on this
machine, in one line, before FMPy's loader fails with a message about a missing file."""
from __future__ import annotations

import platform
import sys
import zipfile
from pathlib import Path

ELF_MACHINES = {3: "x86", 40: "arm", 62: "x86_64", 183: "aarch64"}  # e_machine
PE_MACHINES = {0x14C: "x86", 0x8664: "x86_64", 0xAA64: "aarch64"}  # IMAGE_FILE_HEADER.Machine
MACHO_CPUS = {0x01000007: "x86_64", 0x0100000C: "aarch64"}  # cputype of a 64-bit Mach-O
SUFFIXES = (".so", ".dll", ".dylib")
HEADER = 4096  # bytes that hold every header read here (a PE's e_lfanew points well within)


def architecture_of(library: bytes) -> str:
    """"x86_64 Linux", "aarch64 Linux", "x86_64 Windows", "aarch64 macOS", ... of the first
    bytes of a shared library; "unknown" for anything else."""
    if library[:4] == b"\x7fELF":
        return f"{ELF_MACHINES.get(int.from_bytes(library[18:20], 'little'), 'unknown')} Linux"
    if library[:2] == b"MZ":
        at = int.from_bytes(library[0x3C:0x40], "little")
        return f"{PE_MACHINES.get(int.from_bytes(library[at + 4:at + 6], 'little'), 'unknown')} Windows"
    if library[:4] == b"\xcf\xfa\xed\xfe":
        return f"{MACHO_CPUS.get(int.from_bytes(library[4:8], 'little'), 'unknown')} macOS"
    if library[:4] == b"\xca\xfe\xba\xbe":  # a universal binary: its architectures, each a fat_arch of 20 bytes
        count = int.from_bytes(library[4:8], "big")
        cpus = [MACHO_CPUS.get(int.from_bytes(library[8 + 20 * k:12 + 20 * k], "big"), "unknown") for k in range(min(count, 8))]
        return f"{'+'.join(cpus)} macOS"
    return "unknown"


def fits(architecture: str, machine: str) -> bool:
    """Whether a library of ``architecture`` ("x86_64+aarch64 macOS") runs on ``machine``
    ("aarch64 macOS"); an unknown one is given the benefit of the doubt (the loader decides)."""
    if architecture == "unknown":
        return True
    cpus, _, system = architecture.partition(" ")
    cpu, _, here = machine.partition(" ")
    return system == here and cpu in cpus.split("+")


def this_machine() -> str:
    """This machine as architecture_of names a library built for it: "x86_64 Linux"."""
    machine = platform.machine().lower()
    machine = {"amd64": "x86_64", "arm64": "aarch64", "i686": "x86", "i386": "x86"}.get(machine, machine)
    system = "Windows" if sys.platform == "win32" else "macOS" if sys.platform == "darwin" else "Linux"
    return f"{machine} {system}"


def in_archive(fmu: str | Path, model: str) -> dict[str, str]:
    """{"binaries/<platform>/<model><suffix>": architecture} of every library of the model an FMU
    archive carries, in the archive's order."""
    out = {}
    with zipfile.ZipFile(fmu) as archive:
        for name in archive.namelist():
            parts = name.split("/")
            if len(parts) == 3 and parts[0] == "binaries" and parts[2] in {model + s for s in SUFFIXES}:
                with archive.open(name) as f:
                    out[name] = architecture_of(f.read(HEADER))
    return out


def described(libraries: dict[str, str]) -> str:
    """"binaries/linux64/M.so for aarch64 Linux, binaries/win64/M.dll for x86_64 Windows"."""
    return ", ".join(f"{name} for {arch}" for name, arch in libraries.items())


def unrunnable(fmu: str | Path, folder: str | Path, library: str, model: str) -> str:
    """Why the FMU ``fmu`` (extracted in ``folder``) cannot run here, or "" when its library for
    this platform, ``library`` (relative to ``folder``, where FMPy looks for it), is there and
    built for this machine."""
    path = Path(folder, library)
    if path.is_file():
        with open(path, "rb") as f:
            return verdict({library: architecture_of(f.read(HEADER))}, library, model)
    return verdict(in_archive(fmu, model), library, model)


def verdict(carried: dict[str, str], library: str, model: str) -> str:
    """Why an FMU that carries the libraries ``carried`` ({entry: architecture}) cannot run here,
    where an importer loads ``library``; "" when it can."""
    here = this_machine()
    if library in carried:
        if fits(carried[library], here):
            return ""
        return f"its {library} is built for {carried[library]}, and this machine is {here}"
    if not carried:
        return f"it carries no binary of model {model!r} (sources alone, which this master does not compile), and this machine is {here}"
    return f"it has no {library} for this machine ({here}): it carries {described(carried)}"
