"""`cosim export`: the paper's system as an SSP archive with the FMUs inside."""
from __future__ import annotations

from ..master.files import check_writable
from .common import CONTROLLERS, _configure, _fmu_dir, _overrides, _paper_system, _self_contained, _time_grid


def register(sub) -> None:
    p = sub.add_parser("export", help="write the paper's system as an SSP archive with the FMUs inside")
    p.add_argument("--controller", choices=CONTROLLERS, default="apidsm")
    p.add_argument("--out", required=True, metavar="FILE.ssp")
    _time_grid(p)
    _overrides(p)
    _fmu_dir(p)
    _self_contained(p)
    p.set_defaults(execute=cmd_export)


def cmd_export(controller: str, out: str, stop_time: float | None, step: float | None, set_: list[str], fmu_dir: str,
               self_contained: bool) -> int:
    from ..master.execution import Master
    from ..master.ssp import write_ssp

    out_path = check_writable(out, "--out")
    system = _configure(_paper_system(controller, fmu_dir, self_contained), stop_time, step, set_)
    with Master(system) as master:  # what a run checks before its first step, the FMUs' own checks included
        master.initialize()
    print(write_ssp(system, out_path, name=f"paper_{controller}"))
    return 0
