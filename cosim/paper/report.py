"""Tables of IAE/ITAE/TV beside the paper's Table 3, as text and as JSON-ready dicts."""
from __future__ import annotations

import os

from ..master.errors import UsageError
from ..master.execution import Observer
from ..master.files import write_text
from .running import RunningFigures
from .table3 import TABLE3


def comparison_table(results: dict, horizon: float, tv_from: float = 0.5, window: float | None = None) -> str:
    """``results`` maps controller -> joint -> {"IAE", "ITAE", "TV"}.  The paper's values stand
    beside them only over the paper's window, [0, 2] s.  ``window``: the horizon asked for, when
    an interrupted run covered only [0, horizon] of it (the table says it is partial)."""
    if window is not None and horizon < window:
        beside = f"(partial: the run was interrupted before the end of the window [0, {window:g}] s; not compared)"
    elif horizon == PAPER_HORIZON:
        beside = "beside the paper's Table 3"
    else:
        beside = f"(the paper's Table 3 is over [0, {PAPER_HORIZON:g}] s: not compared)"
    head = (
        f"IAE and ITAE over [0, {horizon:g}] s {beside}; "
        f"TV = torque total variation per second after {tv_from:g} s\n"
        f"{'controller':<10} {'joint':<5} {'IAE':>9} {'paper':>9} {'diff':>8}"
        f" {'ITAE':>10} {'paper':>10} {'diff':>8} {'TV [N m/s]':>11}"
    )
    lines = [head]
    for law, joints in results.items():
        for joint, fig in joints.items():
            paper = TABLE3.get(law, {}).get(joint, {}) if horizon == PAPER_HORIZON and (window is None or window <= horizon) else {}
            cells = []
            for key, width, prec in (("IAE", 9, 5), ("ITAE", 10, 6)):
                ref = paper.get(key)
                cells.append(f"{fig[key]:>{width}.{prec}f}")
                cells.append(f"{ref:>{width}.{prec}g}" if ref else f"{'-':>{width}}")
                cells.append(f"{100.0 * (fig[key] / ref - 1.0):>+7.1f}%" if ref else f"{'-':>8}")
            lines.append(f"{law:<10} {joint[-1]:<5} " + " ".join(cells) + (f" {fig['TV']:>11.1f}" if fig["TV"] is not None else f" {'-':>11}"))
    return "\n".join(lines)


def chattering_summary(results: dict, reference: str = "APIDSM") -> str:
    """One line per law: its torque's total variation per second against ``reference``'s."""
    if reference not in results or any(j["TV"] is None for j in results[reference].values()):
        return "chattering: the run is too short to measure (TV needs samples after 0.5 s)"
    lines = ["chattering (torque total variation per second after 0.5 s, relative to " + reference + "):"]
    for law, joints in results.items():
        ratios = [joints[j]["TV"] / results[reference][j]["TV"] for j in joints if joints[j]["TV"] is not None and results[reference][j]["TV"]]
        lines.append(f"  {law:<8} " + "  ".join(f"joint {j[-1]}: {joints[j]['TV']:9.1f} N m/s ({r:6.1f}x)" for j, r in zip(joints, ratios)))
    return "\n".join(lines)


def write_json(path: str | os.PathLike, results: dict) -> None:
    import json

    write_text(path, json.dumps(results, indent=2) + "\n")


PAPER_HORIZON = 2.0
"""The window of the paper's Table 3, [0, 2] s: its figures are compared over this one only."""

ERROR_COLUMNS = ("controller.e[1]", "controller.e[2]")
TORQUE_COLUMNS = ("controller.tau[1]", "controller.tau[2]")


def horizon_for(given: float | None, start_time: float, stop_time: float) -> float:
    """The IAE/ITAE horizon, one rule for every command: ``given`` if it lies within the run,
    else a UsageError; by default the paper's 2 s, or the whole run when it is shorter."""
    if given is None:
        return min(PAPER_HORIZON, stop_time)
    if given > stop_time + 1e-9 * max(1.0, abs(stop_time)) or given <= start_time:
        raise UsageError(f"--horizon {given:g} must lie within the run, in ({start_time:g}, {stop_time:g}] s (the stop time)")
    return given


class ClosedLoopFigures(Observer):
    """The paper's figures (IAE, ITAE over [0, horizon], TV) of a run that records the
    controller's error and torque, computed as the rows stream past (constant memory)."""

    def __init__(self, horizon: float):
        self.running = RunningFigures(horizon)
        self.horizon = horizon
        self._columns = None  # the indices of the time, the error and the torque in a row, once started
        self.applies = True  # the run records what the figures need (said before it starts)

    def described(self, columns) -> None:
        names = [c.name for c in columns]
        self.applies = all(c in names for c in ERROR_COLUMNS + TORQUE_COLUMNS)

    def started(self, columns, steps, start_time, step) -> None:
        if self.applies:
            index = columns.index
            self._columns = [index(c) for c in ("time",) + ERROR_COLUMNS + TORQUE_COLUMNS]

    def rows(self, block) -> None:
        if self._columns is None:
            return
        t, e1, e2, u1, u2 = self._columns
        self.running.add([r[t] for r in block], [(r[e1], r[e2]) for r in block], [(r[u1], r[u2]) for r in block])

    def figures(self) -> dict | None:
        """The figures over the window; None when the run did not record the error and the torque."""
        return self.running.figures() if self._columns is not None else None

    def partial(self, last_time: float | None):
        """(figures, the end of the window they cover) of a run that ended at ``last_time`` before
        its stop: over the whole window when the run had passed it, else over the part that ran;
        None when fewer than two rows came or the figures do not apply."""
        if self._columns is None or last_time is None:
            return None
        try:
            return self.running.figures(), min(self.horizon, last_time)
        except ValueError:
            return None
