"""`cosim build`: our four FMUs into a folder."""
from __future__ import annotations

from .common import add_fmi_version, add_self_contained, add_target


def register(sub) -> None:
    p = sub.add_parser("build", help="build TwoLinkArm.fmu and one controller FMU per law")
    p.add_argument("--out", default="dist", help="output folder (default dist/)")
    add_self_contained(p)
    add_fmi_version(p, "the FMUs built")
    add_target(p, "the FMUs run on")
    p.set_defaults(execute=cmd_build)


def cmd_build(out: str, self_contained: bool, fmi_version: int, arch: str | None = None, target_python: str | None = None) -> int:
    from ..toolchain.build import build_all

    for path in build_all(out, self_contained=self_contained, fmi_version=fmi_version, arch=arch, target_python=target_python):
        print(path)
    return 0
