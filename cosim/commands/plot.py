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


def plot_run(columns: list[str], rows: list[tuple], target: Path) -> Path:
    """The numeric recorded columns of ``rows`` against time into ``target`` (written whole)."""
    import matplotlib

    matplotlib.use("Agg")  # a file, never a window
    import matplotlib.pyplot as plt

    from ..master.files import AtomicFile

    numeric = {title: [k for k in ks if all(isinstance(r[k], (int, float)) for r in rows[:1])] for title, ks in groups(columns).items()}
    numeric = {title: ks for title, ks in numeric.items() if ks}
    if not numeric:
        raise UsageError("--plot: no numeric output was recorded")
    time = [r[0] for r in rows]
    figure, axes = plt.subplots(len(numeric), 1, sharex=True, figsize=(8, 1.2 + 2.0 * len(numeric)), squeeze=False)
    for ax, (title, ks) in zip(axes[:, 0], numeric.items()):
        for k in ks:
            ax.plot(time, [float(r[k]) if math.isfinite(float(r[k])) else math.nan for r in rows], label=columns[k], linewidth=1.0)
        ax.set_title(title, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        if len(ks) > 1:
            ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    figure.tight_layout()
    with AtomicFile(target, binary=True) as partial:
        figure.savefig(partial.file, format=target.suffix.lower().lstrip("."))
    plt.close(figure)
    return target
