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


def _needs(folder: Path, model: str, built: dict[str, str]) -> str:
    """What the FMU's Linux binaries need of the C library: the glibc our libraries are built
    for (the README's figure), beside the newest symbol version their ELF asks for, and what the
    Python and packages it carries need, when that is more."""
    from ..toolchain.hostenv import glibc_floor
    from ..toolchain.prebuilt import GLIBC
    from ..toolchain.shim import INNER_STEM

    linux = [name for name, arch in built.items() if arch.endswith("Linux")]
    if not linux:
        return ""
    ours = glibc_floor({str(f): f.read_bytes() for name in linux for f in (folder / name / f"{model}.so", folder / name / f"{model}{INNER_STEM}.so")
                        if f.is_file()})
    every = glibc_floor({str(f): f.read_bytes() for name in linux for f in (folder / name).rglob("*") if f.is_file()})
    text = f"; its libraries are built for glibc {GLIBC} or newer (the newest symbol version they ask for: GLIBC_{ours})"
    if every and ours and tuple(map(int, every.split("."))) > tuple(map(int, ours.split("."))):
        text += f", and the CPython and packages it carries need glibc {every} or newer"
    return text


def _carries(folder: Path) -> list[str]:
    """What the FMU extracted in ``folder`` takes beside the standard library, in words."""
    from ..toolchain.requirements import carried_packages, listed_sites

    resources = folder / "resources"
    lines = []
    for where, packages in carried_packages(resources).items():
        minor, _, platform = where[len("cp3"):].partition("-")
        pythons = f"for CPython 3.{minor} on {platform}" if where else "for any CPython"
        lines.append(f"carries its requirements {pythons} (resources/site-packages{'/' + where if where else ''}): {', '.join(packages)}")
    for minor, site in listed_sites(resources):
        lines.append(f"takes this machine's site-packages in CPython 3.{minor}: {site} ({'here' if Path(site).is_dir() else 'missing here'})")
    return lines or ["imports only the standard library beyond what travels inside it (its model and modules, PythonFMU's "
                     "Python part)"]


def _report(fmu: Path) -> bool:
    """Print what ``fmu`` is and what a native host here would start; whether it would start."""
    from ..toolchain.hostenv import base_python, built_for, described, import_check, native_python, unpacked

    with unpacked(fmu) as (folder, model):
        built = built_for(folder, model)
        python = native_python(folder, model)
        if not python.ours:
            print(f"# {fmu.name}: {python.problem}")
            return True
        builder = _builder(folder, model)
        print(f"# {fmu.name}: built by this project ({builder}) for {described(built)}")
        for line in _carries(folder):
            print(f"# {fmu.name}: {line}")
        if python.problem:
            print(f"# {fmu.name}: a native host here gets: {python.problem}")
            return False
        if python.carried:
            print(f"# {fmu.name}: a native host here starts the FMU's own CPython {python.version} ({python.library}){_needs(folder, model, built)}")
        else:
            print(f"# {fmu.name}: a native host here starts CPython {python.version}, {python.library} (home {python.home})"
                  f"{_needs(folder, model, built)}")
        problem = import_check(folder, model)
        print(f"# check: {fmu.name} imports and instantiates in {base_python()} -I -S, with the folders its library adds to "
              f"sys.path: {problem or 'ok'}")
        return problem is None


def _builder(folder: Path, model: str) -> str:
    """The command that built the FMU, from its build record (python_host.inc's read_build)."""
    from ..toolchain.shim import BUILD_SUFFIX

    for record in sorted(folder.glob(f"binaries/*/{model}{BUILD_SUFFIX}")):
        for line in record.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("builder="):
                return line[len("builder="):]
    return "cosim build"


def cmd_host_env(fmus: list[str], fmu_dir: str, check: bool) -> int:
    from ..toolchain.hostenv import native_environment, shell_lines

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
    if not check:
        return 0
    starting = [_report(fmu) for fmu in _chosen(fmus, fmu_dir)]
    return 0 if all(starting) else 1
