"""`cosim host-env`: which Python each FMU starts in a native host here, what an unusual host
needs set, and a check that the FMUs import."""
from __future__ import annotations

import sys
from pathlib import Path

from ..toolchain.catalog import ALL as OUR_FMUS
from .common import UsageError, add_fmu_dir, fmus_in


def register(sub) -> None:
    p = sub.add_parser("host-env", help="say which Python each FMU starts in a native tool here, what an unusual tool needs set, "
                                        "and check the FMUs import")
    p.add_argument("fmus", nargs="*", metavar="FMU", help="FMUs to report on (default: ours, from --fmu-dir or the cache)")
    p.add_argument("--no-check", dest="check", action="store_false",
                   help="print the environment only: no FMU is looked at (their Python is not reported, their import not checked)")
    add_fmu_dir(p)
    p.set_defaults(execute=cmd_host_env)


def _chosen(fmus: list[str], fmu_dir: str | None) -> list[Path]:
    if fmus:
        missing = [f for f in fmus if not Path(f).is_file()]
        if missing:
            raise UsageError(f"no such FMU file: {str(Path(missing[0]).absolute())!r}")
        return [Path(f).absolute() for f in fmus]
    if fmu_dir is None:
        return fmus_in(None)
    found = [f for f in (Path(fmu_dir).absolute() / f"{n}.fmu" for n in OUR_FMUS) if f.exists()]
    if not found:
        raise UsageError(f"no FMUs in {str(Path(fmu_dir).absolute())!r} to check; run cosim build --out there first (or leave --fmu-dir out)")
    return found


def _needs(fmu: Path) -> str:
    """What the FMU's Linux binaries need of the C library, from their ELF symbol versions."""
    import zipfile

    from ..toolchain.hostenv import glibc_floor
    from ..toolchain.shim import PLATFORMS

    folders = tuple(f"binaries/{p}/" for p in PLATFORMS.values())
    with zipfile.ZipFile(fmu) as z:
        floor = glibc_floor({n: z.read(n) for n in z.namelist() if n.startswith(folders)})
    return f"; its Linux binaries need glibc {floor} or newer" if floor else ""


def cmd_host_env(fmus: list[str], fmu_dir: str, check: bool) -> int:
    from ..toolchain.hostenv import base_python, import_check, native_environment, native_python, shell_lines

    if sys.platform.startswith("linux"):
        print("# On Linux a native FMI host (OMSimulator's command line, Dymola, Simulink, a C program) needs nothing set.")
    try:
        env = native_environment()
    except RuntimeError as exc:
        print(f"# ({exc})")
    else:
        if sys.platform.startswith("linux"):
            print("# For unusual setups (a host that preloads Python itself), the equivalent environment:")
        else:
            print("# For a native FMI host (Simulink, Dymola, OMSimulator's command line, the FMI Compliance")
            print("# Checker): set these in the environment the tool starts from.")
        for line in shell_lines(env):
            print(line)
    print("# The FMUs import only the Python standard library; their model, glue and pythonfmu travel inside.")
    if not check:
        return 0
    failures = 0
    for fmu in _chosen(fmus, fmu_dir):
        python = native_python(fmu)
        if not python.ours:
            print(f"# {fmu.name}: {python.problem}")
            continue
        if python.problem:
            failures += 1
            print(f"# {fmu.name}: a native host here gets: {python.problem}")
        elif python.carried:
            print(f"# {fmu.name}: a native host here starts the FMU's own CPython {python.version} ({python.library}){_needs(fmu)}")
        else:
            print(f"# {fmu.name}: a native host here starts CPython {python.version}, {python.library} (home {python.home}){_needs(fmu)}")
        problem = import_check(fmu)
        failures += problem is not None
        print(f"# check: {fmu.name} imports and instantiates in {base_python()} -I -S: {problem or 'ok'}")
    return 1 if failures else 0
