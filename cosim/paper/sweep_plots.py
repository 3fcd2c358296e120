"""Pictures of a sweep: each result against the varied values, one file per result.

One varied variable: the result against it, a line through the points.  Two, on a full grid: a
heatmap over both, the value written in each cell.  Otherwise (more variables, or the scattered
points of a Latin hypercube): small multiples, the result against each varied variable in turn,
every point a dot.  A point that failed is left out (its error is in the table).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

from . import FIGURE_FORMATS


def _number(text: str) -> float:
    if text in ("true", "false"):
        return float(text == "true")
    try:
        return float(text)
    except ValueError:
        return math.nan


def _file_name(column: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", column).strip("_")


def write_plots(table, out_dir: str | Path, fmt: str = "png", dpi: int = 110) -> list[Path]:
    """The plots of ``table`` (a cosim.studies.table.Table) into ``out_dir``; their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    if fmt not in FIGURE_FORMATS:
        raise ValueError(f"figure format {fmt!r} is not one of {', '.join(FIGURE_FORMATS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    varied = table.varied
    results = table.columns[len(varied):-1]
    rows = [table.rows[i] for i in sorted(table.rows) if not table.rows[i][-1]]
    if not rows:
        return []
    x = np.array([[_number(cells[j]) for j in range(len(varied))] for cells in rows])
    is_grid = _grid_shape(x) is not None
    written = []
    for k, column in enumerate(results):
        y = np.array([_number(cells[len(varied) + k]) for cells in rows])
        if not np.isfinite(y).any():
            continue
        if len(varied) == 1:
            order = np.argsort(x[:, 0])
            fig, ax = plt.subplots(figsize=(6.0, 3.6))
            ax.plot(x[order, 0], y[order], "o-")
            ax.set_xlabel(varied[0])
            ax.set_ylabel(column)
            ax.grid(True, alpha=0.3)
        elif len(varied) == 2 and is_grid:
            xs, ys = np.unique(x[:, 0]), np.unique(x[:, 1])
            z = np.full((len(ys), len(xs)), np.nan)
            for (a, b), value in zip(x, y):
                z[np.searchsorted(ys, b), np.searchsorted(xs, a)] = value
            fig, ax = plt.subplots(figsize=(6.4, 4.8))
            image = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), [f"{v:.4g}" for v in xs])
            ax.set_yticks(range(len(ys)), [f"{v:.4g}" for v in ys])
            ax.set_xlabel(varied[0])
            ax.set_ylabel(varied[1])
            if z.size <= 100:
                low, high = np.nanmin(z), np.nanmax(z)
                for (i, j), value in np.ndenumerate(z):
                    if np.isfinite(value):  # dark text on viridis' light end, light on its dark end
                        light = high > low and (value - low) / (high - low) > 0.6
                        ax.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize=7, color="black" if light else "white")
            fig.colorbar(image, ax=ax, label=column)
        else:
            fig, axes = plt.subplots(1, len(varied), figsize=(3.2 * len(varied), 3.2), sharey=True, squeeze=False)
            for j, ax in enumerate(axes[0]):
                ax.plot(x[:, j], y, "o", markersize=4)
                ax.set_xlabel(varied[j])
                ax.grid(True, alpha=0.3)
            axes[0, 0].set_ylabel(column)
        fig.suptitle(column)
        fig.tight_layout()
        path = out / f"{_file_name(column)}.{fmt}"
        fig.savefig(path, dpi=dpi, format=fmt)
        plt.close(fig)
        written.append(path)
    return written


def _grid_shape(x) -> tuple | None:
    """The grid's extents when the points are every combination of their distinct values."""
    import numpy as np

    extents = tuple(len(np.unique(x[:, j])) for j in range(x.shape[1]))
    return extents if math.prod(extents) == len(x) else None
