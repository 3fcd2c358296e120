"""`cosim host-env`: what a native host needs to load our FMUs, and a check."""
from __future__ import annotations

import sys
from pathlib import Path

from ..paper.fmus import ALL as OUR_FMUS
from .common import UsageError, _ensure_fmus, _fmu_dir


def register(sub) -> None:
    p = sub.add_parser("host-env", help="print what a native tool needs to load the FMUs here, and check it")
    p.add_argument("--no-check", dest="check", action="store_false", help="print only, do not check the FMUs import")
    _fmu_dir(p)
    p.set_defaults(execute=cmd_host_env)


def cmd_host_env(fmu_dir: str, check: bool) -> int:
    from ..toolchain.hostenv import base_python, import_check, native_environment, shell_lines

    try:
        env = native_environment()
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if sys.platform.startswith("linux"):
        print("# On Linux a native FMI host (OMSimulator's command line, Dymola, Simulink, a C program) needs")
        print("# nothing set: the FMUs load this libpython themselves (or the one APIDSM_COSIM_LIBPYTHON names).")
        print("# For unusual setups (a host that preloads Python itself), the equivalent environment:")
    else:
        print("# For a native FMI host (Simulink, Dymola, OMSimulator's command line, the FMI Compliance")
        print("# Checker): set these in the environment the tool starts from.")
    for line in shell_lines(env):
        print(line)
    print("# The FMUs import only the Python standard library; their model, glue and pythonfmu travel inside.")
    if not check:
        return 0
    if fmu_dir is None:
        fmus = _ensure_fmus(None)
    else:
        fmus = [f for f in (Path(fmu_dir).absolute() / f"{n}.fmu" for n in OUR_FMUS) if f.exists()]
        if not fmus:
            raise UsageError(f"no FMUs in {str(Path(fmu_dir).absolute())!r} to check; run cosim build --out there first (or leave --fmu-dir out)")
    failures = 0
    for fmu in fmus:
        problem = import_check(fmu)
        failures += problem is not None
        print(f"# check: {fmu.name} imports and instantiates in {base_python()} -I -S: {problem or 'ok'}")
    return 1 if failures else 0
