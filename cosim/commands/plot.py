"""`cosim run --plot FILE`: the recorded outputs over time, one panel per variable (an array's or
a vector's elements, ``q[1]`` and ``q[2]``, share their variable's panel), as PNG, SVG or PDF."""
from __future__ import annotations

import math
from pathlib import Path

from ..master.errors import UsageError

FORMATS = ("png", "svg", "pdf")


def check_target(path: str | None) -> Path | None:
    """The --plot argument as a checked path, before the run."""
    from ..master.files import check_writable

    if path is None:
        return None
    target = check_writable(path, "--plot")
    if target.suffix.lower().lstrip(".") not in FORMATS:
        raise UsageError(f"--plot {path!r} must end in .{', .'.join(FORMATS)}")
    return target


def groups(columns: list[str]) -> dict[str, list[int]]:
    """{panel title: the column indices it shows}: "instance.variable" with its [index] taken off."""
    found: dict[str, list[int]] = {}
    for k, name in enumerate(columns[1:], start=1):
        found.setdefault(name.split("[", 1)[0], []).append(k)
    return found


def figure_of(columns: list[str], rows: list[tuple], units: list[str | None] | None = None):
    """The figure of the numeric recorded columns of ``rows`` against time: a panel per
    variable, its unit on the y axis (each column's ``units``, the time's first), an array's
    elements in a legend beside the panel, never over its curves."""
    import matplotlib

    matplotlib.use("Agg")  # a file, never a window
    import matplotlib.pyplot as plt

    units = units or [None] * len(columns)
    numeric = {title: [k for k in ks if all(isinstance(r[k], (int, float)) for r in rows[:1])] for title, ks in groups(columns).items()}
    numeric = {title: ks for title, ks in numeric.items() if ks}
    if not numeric:
        raise UsageError("--plot: no numeric output was recorded")
    time = [r[0] for r in rows]
    figure, axes = plt.subplots(len(numeric), 1, sharex=True, figsize=(9, 1.2 + 2.0 * len(numeric)), squeeze=False)
    for ax, (title, ks) in zip(axes[:, 0], numeric.items()):
        for k in ks:
            ax.plot(time, [float(r[k]) if math.isfinite(float(r[k])) else math.nan for r in rows], label=columns[k], linewidth=1.0)
        ax.set_title(title, fontsize=9, loc="left")
        shown = {units[k] for k in ks}
        if len(shown) == 1 and None not in shown:
            ax.set_ylabel(f"[{shown.pop()}]", fontsize=8)
        ax.grid(True, alpha=0.3)
        if len(ks) > 1:
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    axes[-1, 0].set_xlabel("time [s]")
    figure.tight_layout()
    return figure


def plot_run(columns: list[str], rows: list[tuple], target: Path, units: list[str | None] | None = None) -> Path:
    """The figure_of ``rows`` into ``target`` (written whole)."""
    import matplotlib.pyplot as plt

    from ..master.files import AtomicFile

    figure = figure_of(columns, rows, units)
    with AtomicFile(target, binary=True) as partial:
        figure.savefig(partial.file, format=target.suffix.lower().lstrip("."))
    plt.close(figure)
    return target
