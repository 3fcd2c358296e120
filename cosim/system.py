"""A co-simulation system as data: components, connections, overrides and the time grid."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .errors import UsageError
from .fmus import CONTROLLER_FMUS, PLANT_FMU


@dataclass(frozen=True)
class Connection:
    src: str  # "instance.variable"
    dst: str

    @staticmethod
    def split(ref: str) -> tuple[str, str]:
        instance, sep, variable = ref.partition(".")
        if not sep or not instance or not variable:
            raise UsageError(f"{ref!r} is not of the form instance.variable")
        return instance, variable


@dataclass
class System:
    components: dict[str, str]  # instance -> FMU path
    connections: list[Connection]
    parameters: dict[str, object] = field(default_factory=dict)  # "instance.variable" -> value
    start_time: float = 0.0
    stop_time: float = 10.0
    step: float = 1e-3


def paper_connections() -> list[Connection]:
    """The paper's closed loop between instances "plant" and "controller": q/qdot out, tau back."""
    connections = []
    for i in (1, 2):
        connections.append(Connection(f"plant.q[{i}]", f"controller.q[{i}]"))
        connections.append(Connection(f"plant.qdot[{i}]", f"controller.qdot[{i}]"))
    for i in (1, 2):
        connections.append(Connection(f"controller.tau[{i}]", f"plant.tau[{i}]"))
    return connections


def paper_system(controller: str, fmu_dir: str | Path) -> System:
    """The paper's closed loop: TwoLinkArm and one controller law, from the FMUs in ``fmu_dir``."""
    fmu_dir = Path(fmu_dir)
    return System(
        components={"plant": str(fmu_dir / f"{PLANT_FMU}.fmu"), "controller": str(fmu_dir / f"{CONTROLLER_FMUS[controller]}.fmu")},
        connections=paper_connections(),
    )
