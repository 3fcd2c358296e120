"""The project's build step for its C: every library the FMUs and the master load, for every Linux
architecture, compiled with one pinned zig (``ziglang`` on PyPI) for glibc 2.17.

``python -m cosim.toolchain.prebuilt`` writes them into the package (``cosim/toolchain/shim/lib/``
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
TARGETS = {arch: f"{arch}-linux-gnu.{GLIBC}" for arch in shim.ARCHITECTURES}
ROOT = Path(__file__).resolve().parent.parent  # the cosim package
LOOP_SOURCE = ROOT / "master" / "native" / "loop.c"
COMMON_FLAGS = ("-shared", "-fPIC", "-O2", "-g0", "-s", "-Wall", "-Werror", "-ffp-contract=off")


@dataclass(frozen=True)
class Library:
    """One library: its path under the cosim package (``{platform}`` for the folder), its
    source, and what it links."""

    path: str
    source: Path
    links: tuple[str, ...] = ()
    std: str = "-std=gnu11"


LIBRARIES = (
    Library(f"toolchain/shim/lib/{{platform}}/{shim.FRONT_FILES[2]}", shim.FRONT_SOURCES[2], ("-ldl", "-lpthread")),
    Library(f"toolchain/shim/lib/{{platform}}/{shim.FRONT_FILES[3]}", shim.FRONT_SOURCES[3], ("-ldl", "-lpthread")),
    Library(f"toolchain/shim/lib/{{platform}}/{shim.SLAVE_FILE}", shim.SLAVE_SOURCE, ("-ldl",)),
    Library("master/native/lib/{platform}/loop.so", LOOP_SOURCE, (), "-std=c99"),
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


def _sources(work: Path) -> None:
    """The sources and headers, copied into ``work`` so that every path the compiler sees is
    relative and the same wherever the build runs; python_build.h written from the Python side."""
    for source in (shim.FRONT_SOURCES[2], shim.FRONT_SOURCES[3], shim.SHARED_SOURCE, shim.SLAVE_SOURCE, LOOP_SOURCE):
        shutil.copy(source, work / source.name)
    for header in shim.INCLUDE.glob("*.h"):
        shutil.copy(header, work / header.name)
    (work / "python_build.h").write_text(shim.python_build_header(), encoding="utf-8")


def build(out: Path, archs=shim.ARCHITECTURES) -> list[Path]:
    """Compile every library for every one of ``archs`` under ``out`` (laid out as the cosim
    package); returns the files written."""
    command = zig()
    written = []
    with tempfile.TemporaryDirectory(prefix="cosim-prebuilt-") as work:
        work = Path(work)
        _sources(work)
        env = {**os.environ, "ZIG_LOCAL_CACHE_DIR": str(work / ".zig-cache")}
        for arch in archs:
            for library in LIBRARIES:
                target = Path(out) / library.path.format(platform=f"{arch}-linux")
                target.parent.mkdir(parents=True, exist_ok=True)
                argv = [*command, "cc", "-target", TARGETS[arch], *COMMON_FLAGS, library.std, "-I.", library.source.name,
                        "-o", "out.so", *library.links]
                done = subprocess.run(argv, cwd=work, capture_output=True, text=True, env=env)
                if done.returncode != 0:
                    raise RuntimeError(f"compiling {library.source.name} for {TARGETS[arch]} failed:\n{done.stderr.strip()}")
                shutil.move(work / "out.so", target)
                written.append(target)
    return written


def differences(archs=shim.ARCHITECTURES) -> list[str]:
    """The package's libraries that are not the build of today's sources, byte for byte."""
    with tempfile.TemporaryDirectory(prefix="cosim-prebuilt-check-") as out:
        found = []
        for fresh in build(Path(out), archs):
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
