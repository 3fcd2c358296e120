"""`cosim build-fmu`: anyone's pythonfmu model as an FMU on our libraries."""
from __future__ import annotations

from .common import add_fmi_version, add_self_contained, add_target


def register(sub) -> None:
    p = sub.add_parser("build-fmu", help="build your own pythonfmu Fmi2Slave (or PythonFMU3 Fmi3Slave) script as an FMU, with our "
                                          "libraries")
    p.add_argument("script", help="the Python script holding the Fmi2Slave subclass, or PythonFMU3's Fmi3Slave one (built with "
                                  "--fmi-version 3); the FMU is named after the class")
    p.add_argument("files", nargs="*", metavar="FILES",
                   help="what the model needs beside it, carried in the FMU's resources folder: helper modules (.py), packages "
                        "(folders with an __init__.py), data files it reads")
    p.add_argument("--out", default=".", help="output folder (default: the current one)")
    p.add_argument("--requirements", metavar="FILE",
                   help="a pip requirements file: its packages (and their dependencies) carried in the FMU: pure-Python ones "
                        "for any CPython; compiled ones only with --self-contained, for each Python it carries (else refused)")
    p.add_argument("--site-packages", action="store_true",
                   help="the FMU takes this machine's site-packages (of this CPython's version, where it runs on this machine): "
                        "for compiled packages such as numpy; the model then imports what is installed there when it runs")
    add_self_contained(p)
    add_fmi_version(p, "the FMU built")
    add_target(p, "the FMU runs on")
    p.set_defaults(execute=cmd_build_fmu)


def cmd_build_fmu(script: str, files: list[str], out: str, self_contained: bool, fmi_version: int, requirements: str | None,
                  site_packages: bool, arch: str | None = None, target_python: str | None = None) -> int:
    from ..toolchain.user import build_user_fmu

    print(build_user_fmu(script, files, out, fmi_version=fmi_version, self_contained=self_contained, requirements=requirements,
                         site_packages=site_packages, arch=arch, target_python=target_python).resolve())
    return 0
