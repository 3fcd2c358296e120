"""The project's build step for its C: every library the FMUs and the master load, for every Linux
architecture (for glibc 2.17) and for Windows x86_64, compiled with one pinned zig (``ziglang`` on
PyPI).

``python -m cosim.toolchain.prebuilt`` writes them into the package (``cosim/runtime/shim/lib/``
and ``cosim/master/native/lib/``), where they are kept in the repository and travel in the
wheel and the sdist: an install needs no C compiler and no Python headers, and ``cosim build``
compiles nothing.  ``--check`` builds them into a temporary folder and compares the bytes with
the package's (tests/test_prebuilt.py does the same).

Why zig: it cross-compiles every target from any host with its own copy of each libc's headers
and stubs, so the glibc floor is the one asked for (2.17, CentOS 7's), not the build machine's,
and the bytes depend only on the sources, the flags and zig's version.  The libraries need no
Python headers either: python_slave.c declares the stable ABI it calls itself (python_abi.h).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from . import shim

ZIG_VERSION = "0.15.2"  # pinned: the bytes of the libraries depend on it (pyproject's ziglang pin is this one)
GLIBC = "2.17"
ZIG_TARGETS = {**{f"{arch}-linux": f"{arch}-linux-gnu.{GLIBC}" for arch in shim.ARCHITECTURES}, "x86_64-windows": "x86_64-windows-gnu"}
ROOT = Path(__file__).resolve().parent.parent  # the cosim package
LOOP_SOURCES = (ROOT / "master" / "native" / "loop.c", ROOT / "master" / "native" / "csv_rows.c")
COMMON_FLAGS = ("-shared", "-O2", "-g0", "-s", "-Wall", "-Werror", "-ffp-contract=off")
SYSTEM_FLAGS = {"linux": ("-fPIC",), "windows": ()}
PYTHON3_IMPORTS = "libpython3.a"  # the Windows slave library links python3.dll's exports through this


@dataclass(frozen=True)
class Library:
    """One library: its path under the cosim package (``{platform}`` for the target's folder,
    ``{suffix}`` for its library suffix), its sources (compilation units), and what it links on
    each system."""

    path: str
    sources: tuple[Path, ...]
    links: dict
    std: str = "-std=gnu11"


FRONT_LINKS = {"linux": ("-ldl", "-lpthread"), "windows": ("-lpsapi", "-ladvapi32")}
LIBRARIES = (
    Library("runtime/shim/lib/{platform}/front2{suffix}", (shim.FRONT_SOURCES[2],), FRONT_LINKS),
    Library("runtime/shim/lib/{platform}/front3{suffix}", (shim.FRONT_SOURCES[3],), FRONT_LINKS),
    Library("runtime/shim/lib/{platform}/python_slave{suffix}", (shim.SLAVE_SOURCE,),
            {"linux": ("-ldl",), "windows": (PYTHON3_IMPORTS,)}),
    Library("master/native/lib/{platform}/loop{suffix}", LOOP_SOURCES, {"linux": (), "windows": ()}, "-std=c11"),
)


def zig() -> list[str]:
    """The pinned zig, as a command; a SystemExit saying how to get it otherwise."""
    try:
        import ziglang  # noqa: F401
    except ImportError:
        raise SystemExit(f"the build step needs zig {ZIG_VERSION}: pip install ziglang=={ZIG_VERSION}") from None
    command = [sys.executable, "-m", "ziglang"]
    version = subprocess.run([*command, "version"], capture_output=True, text=True, check=True).stdout.strip()
    if version != ZIG_VERSION:
        raise SystemExit(f"zig {version} is installed, and the libraries are built with zig {ZIG_VERSION}: "
                         f"pip install ziglang=={ZIG_VERSION}")
    return command


def python3_definitions() -> str:
    """python3.dll's exports that python_slave.c uses, as a module-definition file: every
    function and datum python_abi.h declares (the data marked DATA)."""
    import re

    functions, data = [], []
    for line in (shim.INCLUDE / "python_abi.h").read_text().splitlines():
        text = line.strip()
        if not text or text.startswith(("#", "*", "/*", "typedef")):
            continue
        if "extern" in text:
            data += re.findall(r"\b(_Py\w+Struct|PyExc_\w+)\b", text)
        else:
            functions += re.findall(r"\b(Py\w+)\s*\(", text)
    return "LIBRARY python3.dll\nEXPORTS\n" + "".join(f"    {n}\n" for n in functions) + "".join(f"    {n} DATA\n" for n in data)


def _sources(work: Path) -> None:
    """The sources and headers, copied into ``work`` so that every path the compiler sees is
    relative and the same wherever the build runs; python_build.h written from the Python side."""
    for source in (shim.FRONT_SOURCES[2], shim.FRONT_SOURCES[3], *shim.SHARED_SOURCES, shim.SLAVE_SOURCE, *LOOP_SOURCES):
        shutil.copy(source, work / source.name)
    for header in (*shim.INCLUDE.glob("*.h"), *shim.FMI_HEADERS.glob("*.h")):
        shutil.copy(header, work / header.name)
    (work / "python_build.h").write_text(shim.python_build_header(), encoding="utf-8")
    (work / "python3.def").write_text(python3_definitions(), encoding="utf-8")


def build(out: Path, targets=tuple(shim.TARGETS)) -> list[Path]:
    """Compile every library for every one of ``targets`` ("x86_64-linux", ...) under ``out``
    (laid out as the cosim package); returns the files written."""
    command = zig()
    written = []
    with tempfile.TemporaryDirectory(prefix="cosim-prebuilt-") as work:
        work = Path(work)
        _sources(work)
        env = {**os.environ, "ZIG_LOCAL_CACHE_DIR": str(work / ".zig-cache")}
        if any(shim.TARGETS[t].system == "windows" for t in targets):
            done = subprocess.run([*command, "dlltool", "-d", "python3.def", "-l", PYTHON3_IMPORTS, "-m", "i386:x86-64"], cwd=work,
                                  capture_output=True, text=True, env=env)
            if done.returncode != 0:
                raise RuntimeError(f"making python3.dll's import library failed:\n{done.stderr.strip()}")
        for name in targets:
            target = shim.TARGETS[name]
            for library in LIBRARIES:
                out_file = _output(out, library, target)
                _compile([*command, "cc", "-target", ZIG_TARGETS[name], *COMMON_FLAGS, *SYSTEM_FLAGS[target.system]], library, target,
                         "out" + target.suffix, work, f"for {ZIG_TARGETS[name]}", env)
                shutil.move(work / ("out" + target.suffix), out_file)
                written.append(out_file)
            for leftover in work.glob("out.*"):  # the Windows linker's import library and the like
                leftover.unlink()
    return written


def build_here(out: Path, compiler: str, flags: tuple[str, ...]) -> list[Path]:
    """Every library for this Linux machine, compiled by ``compiler`` (the machine's gcc, say)
    with ``flags`` in place of the optimisation and stripping of the shipped build, laid out under
    ``out`` as build() lays them out: the sanitizer builds of tests/test_sanitizers.py.  Never
    shipped: it links the machine's own glibc and whatever runtime the flags pull in."""
    target = shim.TARGETS[f"{shim.MACHINE}-linux"]
    written = []
    with tempfile.TemporaryDirectory(prefix="cosim-here-") as work:
        work = Path(work)
        _sources(work)
        for library in LIBRARIES:
            out_file = _output(out, library, target)
            _compile([compiler, "-shared", "-fPIC", "-Wall", "-Werror", *flags], library, target, str(out_file), work, f"with {compiler}")
            written.append(out_file)
    return written


def _output(out: Path, library: Library, target) -> Path:
    """Where ``library`` for ``target`` goes under ``out`` (its folder made)."""
    path = Path(out) / library.path.format(platform=target.name, suffix=target.suffix)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _compile(compiler: list[str], library: Library, target, output: str, work: Path, how: str, env=None) -> None:
    """``library``'s sources in ``work`` compiled by ``compiler`` (its command and flags) into
    ``output`` and linked as ``target``'s system needs; a RuntimeError with the compiler's words,
    saying ``how`` it compiled ("for x86_64-linux-gnu.2.17", "with gcc"), when it fails."""
    argv = [*compiler, library.std, "-I.", *(source.name for source in library.sources), "-o", output, *library.links[target.system]]
    done = subprocess.run(argv, cwd=work, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {', '.join(s.name for s in library.sources)} {how} failed:\n{done.stderr.strip()}")


def differences(targets=tuple(shim.TARGETS)) -> list[str]:
    """The package's libraries that are not the build of today's sources, byte for byte."""
    with tempfile.TemporaryDirectory(prefix="cosim-prebuilt-check-") as out:
        found = []
        for fresh in build(Path(out), targets):
            kept = ROOT / fresh.relative_to(out)
            if not kept.is_file():
                found.append(f"{kept} is missing")
            elif kept.read_bytes() != fresh.read_bytes():
                found.append(f"{kept} differs from the build of today's sources")
        return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cosim.toolchain.prebuilt", description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="compare the package's libraries with a fresh build; exit 1 if any differs")
    args = parser.parse_args(argv)
    if args.check:
        found = differences()
        print("\n".join(found) or "the package's libraries are the build of today's sources")
        return 1 if found else 0
    for path in build(ROOT):
        print(f"{path.relative_to(ROOT.parent)}  {path.stat().st_size} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
