"""`cosim build`: our four FMUs into a folder."""
from __future__ import annotations

from .common import add_fmi_version, add_self_contained


def register(sub) -> None:
    p = sub.add_parser("build", help="build TwoLinkArm.fmu and one controller FMU per law")
    p.add_argument("--out", default="dist", help="output folder (default dist/)")
    add_self_contained(p)
    add_fmi_version(p, "the FMUs built")
    p.set_defaults(execute=cmd_build)


def cmd_build(out: str, self_contained: bool, fmi_version: int) -> int:
    from ..toolchain.build import build_all

    for path in build_all(out, self_contained=self_contained, fmi_version=fmi_version):
        print(path)
    return 0
