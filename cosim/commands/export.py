"""`cosim export`: a system as an SSP archive with the FMUs inside: the paper's, or one made of
any FMUs named on the command line (--fmu, --connect)."""
from __future__ import annotations

from pathlib import Path

from ..master.files import check_writable
from .common import (
    CONTROLLERS,
    UsageError,
    add_algorithm,
    add_fmi_version,
    add_fmu_dir,
    add_model_exchange,
    add_overrides,
    add_self_contained,
    add_time_grid,
    configure,
    paper_system_in,
)


def register(sub) -> None:
    p = sub.add_parser("export", help="write a system as an SSP archive with its FMUs inside: the paper's (the default), "
                                      "or one of the FMUs given with --fmu, connected with --connect")
    p.add_argument("--controller", choices=CONTROLLERS, help="the law of the paper's system (default apidsm)")
    p.add_argument("--fmu", action="append", default=[], metavar="INSTANCE=FILE.fmu",
                   help="a component of a system of your own: its instance name and its FMU (repeatable)")
    p.add_argument("--connect", action="append", default=[], metavar="OUT=IN",
                   help="a connection of that system, instance.output=instance.input (repeatable)")
    p.add_argument("--name", help="the system's name in the archive, an identifier (default: paper_LAW, or system)")
    p.add_argument("--out", required=True, metavar="FILE.ssp", help="the archive to write (.ssp)")
    add_time_grid(p)
    add_algorithm(p)
    add_model_exchange(p)
    add_overrides(p)
    add_fmu_dir(p)
    add_self_contained(p)
    add_fmi_version(p, "the paper system's FMUs", with_fmu_dir=True)
    p.set_defaults(execute=cmd_export)


def _own_system(fmus: list[str], connect: list[str]):
    """The System of --fmu and --connect: every part checked with a one-line error."""
    from ..master.single import fmu_system
    from ..master.system import Connection, System

    components = {}
    for item in fmus:
        instance, sep, path = item.partition("=")
        if not sep or not instance or not path:
            raise UsageError(f"--fmu {item!r} must look like INSTANCE=FILE.fmu")
        if instance in components:
            raise UsageError(f"--fmu {item!r}: instance {instance!r} is given twice")
        if not Path(path).is_file():
            raise UsageError(f"--fmu {item!r}: no such file {str(Path(path).absolute())!r}")
        components[instance] = str(Path(path).absolute())
    connections = []
    for item in connect:
        src, sep, dst = item.partition("=")
        if not sep or "." not in src or "." not in dst:
            raise UsageError(f"--connect {item!r} must look like instance.output=instance.input")
        connections.append(Connection(src.strip(), dst.strip()))
    first = fmu_system(next(iter(components.values())))  # the time grid of the first FMU's DefaultExperiment
    return System(components, connections, start_time=first.start_time, stop_time=first.stop_time, step=first.step)


def cmd_export(controller: str | None, fmu: list[str], connect: list[str], name: str | None, out: str, stop_time: float | None,
               step: float | None, set_: list[str], fmu_dir: str, self_contained: bool, fmi_version: int | None = None,
               algorithm: str | None = None, interface: list[str] = (), solver: list[str] = ()) -> int:
    from ..master.execution import Master
    from ..master.ssp import write_ssp

    if fmu and (controller or fmu_dir or self_contained or fmi_version is not None):
        raise UsageError("--fmu makes a system of your own FMUs; --controller, --fmu-dir, --self-contained and --fmi-version "
                         "are the paper's")
    if connect and not fmu:
        raise UsageError("--connect connects the components given with --fmu")
    out_path = check_writable(out, "--out")
    if fmu:
        system = configure(_own_system(fmu, connect), stop_time, step, set_, interface, solver)
    else:
        system = configure(paper_system_in(controller or "apidsm", fmu_dir, self_contained, fmi_version), stop_time, step, set_,
                           interface, solver)
    if algorithm is not None:
        system = system.copy(algorithm=algorithm)  # the archive names it, and cosim run of it runs it
    with Master(system) as master:  # what a run checks before its first step, the FMUs' own checks included
        master.initialize()
    print(write_ssp(system, out_path, name=name or ("system" if fmu else f"paper_{controller or 'apidsm'}")))
    return 0
