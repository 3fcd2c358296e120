"""The paper's system: the two-link arm and one controller law in a closed loop."""
from __future__ import annotations

from pathlib import Path

from ..master.errors import UsageError
from ..master.system import Connection, System
from ..toolchain.catalog import CONTROLLER_FMUS, PLANT_FMU


def paper_connections() -> list[Connection]:
    """The paper's closed loop between instances "plant" and "controller": q/qdot out, tau back."""
    connections = []
    for i in (1, 2):
        connections.append(Connection(f"plant.q[{i}]", f"controller.q[{i}]"))
        connections.append(Connection(f"plant.qdot[{i}]", f"controller.qdot[{i}]"))
    for i in (1, 2):
        connections.append(Connection(f"controller.tau[{i}]", f"plant.tau[{i}]"))
    return connections


def paper_system(controller: str = "apidsm", fmu_dir: str | Path | None = None, fmi_version: int = 2) -> System:
    """The paper's closed loop: the two-link arm and one controller law, 10 s at 1 ms.

    Parameters
    ----------
    controller : {"apidsm", "itsm", "anftsm"}
        The law: the paper's proposed APIDSM, or one of the two it is compared with.
    fmu_dir : str or Path, optional
        A folder holding our FMUs.  Default: the per-user cache, where they are built once.
    fmi_version : {2, 3}
        The standard of the FMUs taken from the cache (with ``fmu_dir``, its FMUs are used as
        they are).

    Returns
    -------
    System
        Instances "plant" (TwoLinkArm) and "controller", connected q, qdot -> controller and
        tau -> plant; no overrides, so every parameter is the paper's.
    """
    if controller not in CONTROLLER_FMUS:
        raise UsageError(f"controller {controller!r} is not one of {', '.join(CONTROLLER_FMUS)}")
    if fmu_dir is None:
        from ..toolchain.cache import ensure_fmus

        fmu_dir = ensure_fmus(fmi_version=fmi_version)[0].parent
    fmu_dir = Path(fmu_dir)
    return System(
        components={"plant": str(fmu_dir / f"{PLANT_FMU}.fmu"), "controller": str(fmu_dir / f"{CONTROLLER_FMUS[controller]}.fmu")},
        connections=paper_connections(),
    )


def paper_law(identifiers: dict[str, str]) -> str | None:
    """The law ("apidsm", ...) of the paper's system whose instances have these model identifiers
    ({instance: modelIdentifier}): our TwoLinkArm as "plant" and one of our controller FMUs as
    "controller"; None for any other system.  The one test of "is this the paper's system?",
    which decides where the paper's figures are computed (cosim run, cosim sweep; law_of)."""
    if identifiers.get("plant") != PLANT_FMU:
        return None
    return next((law for law, name in CONTROLLER_FMUS.items() if name == identifiers.get("controller")), None)


def law_of(system: System) -> str | None:
    """The law of ``system`` if it is the paper's system (paper_law), else None: the one place the
    paper's system is identified, once per command, from the FMUs' own descriptions."""
    return paper_law(identifiers_of(system))


def identifiers_of(system: System, instances=("plant", "controller")) -> dict[str, str]:
    """{instance: modelIdentifier} of those of ``instances`` the system has and whose FMU can be
    read (by default the two that paper_law asks about: nothing else is opened)."""
    from ..master.archive import read_fmu_description

    found = {}
    for instance in instances:
        if instance not in system.components:
            continue
        try:
            found[instance] = read_fmu_description(system.components[instance]).coSimulation.modelIdentifier
        except (AttributeError, UsageError):
            continue
    return found
