"""`cosim build`: our four FMUs into a folder."""
from __future__ import annotations

from ..toolchain.shim import ARCHITECTURES
from .common import add_fmi_version, add_self_contained


def register(sub) -> None:
    p = sub.add_parser("build", help="build TwoLinkArm.fmu and one controller FMU per law")
    p.add_argument("--out", default="dist", help="output folder (default dist/)")
    add_self_contained(p)
    add_fmi_version(p, "the FMUs built")
    p.add_argument("--arch", choices=ARCHITECTURES, default=None,
                   help="the Linux architecture the FMUs run on (default: this machine's for FMI 2.0, whose binaries/linux64 "
                        "holds one; every one for FMI 3.0, each in its folder)")
    p.add_argument("--target-python", metavar="LIBPYTHON",
                   help="with --self-contained and --arch: the CPython of the target machine the FMUs carry, as its shared library "
                        "(libpython3.X.so.1.0; its standard library is the lib/python3.X above it), e.g. from a board's root file system")
    p.set_defaults(execute=cmd_build)


def cmd_build(out: str, self_contained: bool, fmi_version: int, arch: str | None = None, target_python: str | None = None) -> int:
    from ..toolchain.build import build_all

    for path in build_all(out, self_contained=self_contained, fmi_version=fmi_version, arch=arch, target_python=target_python):
        print(path)
    return 0
