"""Parameter studies of the paper's system: the paper's figures as a study's metric, and the
paper's defaults of a sweep (``PaperDefaults``: the paper's system when none is given, the
paper's figures for it), which ``cosim.sweep`` hands to the study engine's sweep
(cosim.studies.sweep).

For the paper's system (a plant TwoLinkArm and one of our controllers) each point reports the
figures `cosim run` prints: IAE and ITAE of both joints over [0, horizon] (the paper's 2 s by
default) and the torque's total variation per second after 0.5 s, computed the same way (so
the paper's own point gives `cosim run`'s table to the bit).  For any other system, the final
value and the largest absolute value of each recorded output, or the metrics named.
"""
from __future__ import annotations

from ..master.errors import UsageError
from ..master.system import System
from ..studies.metrics import DEFAULT, METRICS, Metric
from ..studies.sweep import Defaults
from .report import ERROR_COLUMNS, TORQUE_COLUMNS, horizon_for
from .running import RunningFigures
from .system import law_of


class PaperFigures(Metric):
    """IAE[i], ITAE[i] over [0, horizon] and TV[i] after 0.5 s of joints 1 and 2."""

    name = "paper"
    record = ERROR_COLUMNS + TORQUE_COLUMNS

    def __init__(self, horizon: float):
        self.horizon = horizon

    def columns(self, recorded: list[str]) -> list[str]:
        return [f"{figure}[{j}]" for figure in ("IAE", "ITAE", "TV") for j in (1, 2)]

    def compute(self, time, signals) -> list:
        running = RunningFigures(self.horizon)
        error = list(zip(*(signals[c] for c in ERROR_COLUMNS)))
        tau = list(zip(*(signals[c] for c in TORQUE_COLUMNS)))
        running.add([float(t) for t in time], [[float(x) for x in e] for e in error], [[float(x) for x in u] for u in tau])
        figures = running.figures()
        return [figures[f"joint{j}"][figure] for figure in ("IAE", "ITAE", "TV") for j in (1, 2)]


def is_paper_system(system: System) -> bool:
    """A plant "plant" of our TwoLinkArm and a controller "controller" of one of our laws (system.law_of)."""
    return law_of(system) is not None


def default_metrics(system: System, horizon: float | None) -> tuple[Metric, ...]:
    if is_paper_system(system):
        return (PaperFigures(horizon_for(horizon, system.start_time, system.stop_time)),)
    if horizon is not None:
        raise UsageError("--horizon is the window of the paper's figures; this system is not the paper's")
    return DEFAULT


def metrics_named(names: list[str], system: System, horizon: float | None) -> tuple[Metric, ...]:
    """The metrics ``--metric`` names ("paper" for the paper's figures), or the defaults."""
    if not names:
        return default_metrics(system, horizon)
    chosen = []
    for name in names:
        if name == "paper":
            if not is_paper_system(system):
                raise UsageError("--metric paper: the paper's figures need the paper's system (a plant and one of our controllers)")
            chosen.append(PaperFigures(horizon_for(horizon, system.start_time, system.stop_time)))
        elif name in METRICS:
            chosen.append(METRICS[name])
        else:
            raise UsageError(f"--metric {name!r} is not one of paper, {', '.join(METRICS)}")
    return tuple(chosen)


class PaperDefaults(Defaults):
    """The paper's defaults of a sweep (``cosim.sweep``): the paper's system with ``controller``
    when no system is given; the paper's figures over [0, ``horizon``] (None: the paper's 2 s)
    for the paper's system, any other system's defaults for the others."""

    def __init__(self, controller: str = "apidsm", horizon: float | None = None):
        self.controller, self.horizon = controller, horizon

    def system(self) -> System:
        from .system import paper_system

        return paper_system(self.controller)

    def metrics(self, system: System) -> tuple[Metric, ...]:
        return default_metrics(system, self.horizon)
