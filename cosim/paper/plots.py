"""Figures of a `cosim compare` run, one per figure 4-13 of the paper, as PNG, PDF or SVG.

Figures 4-9 show the proposed law (APIDSM) alone, 10-13 compare the three laws.  The reference
trajectory is the paper's (fmu_src.trajectory), which is what the built-in system tracks.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fmu_src.trajectory import paper_reference

from . import FIGURE_FORMATS

PROPOSED = "APIDSM"
JOINTS = (1, 2)
FORMATS = FIGURE_FORMATS
ESTIMATE_UNITS = ("N m", "N m/rad", "N m s^2/rad^2")  # of a_hat[i]: the bound a0 + a1 ||q|| + a2 ||qdot||^2 is a torque


def _series(result, name: str) -> np.ndarray:
    return np.asarray(result.column(name), float)


def _reference(time: np.ndarray):
    refs = [paper_reference(float(t)) for t in time]
    q = np.array([r.q for r in refs])
    qdot = np.array([r.qdot for r in refs])
    return q, qdot


def _figure(plt, title: str, rows: int = 2, cols: int = 1):
    fig, axes = plt.subplots(rows, cols, figsize=(7.5, 2.6 * rows), sharex=True, squeeze=False)
    fig.suptitle(title)
    return fig, axes


def write_figures(results: dict, out_dir: str | Path, fmt: str = "png", dpi: int = 110) -> list[Path]:
    """``results`` maps law name -> master Result (every output recorded); ``fmt`` one of
    FORMATS, ``dpi`` the resolution of a PNG (vector formats have none)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if fmt not in FORMATS:
        raise ValueError(f"figure format {fmt!r} is not one of {', '.join(FORMATS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def _save(fig, name: str, written: list) -> None:
        for ax in fig.axes:
            ax.grid(True, alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="best", fontsize=8)
        fig.axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        path = out / f"{name}.{fmt}"
        fig.savefig(path, dpi=dpi, format=fmt)
        written.append(path)

    written: list[Path] = []
    any_result = next(iter(results.values()))
    time = _series(any_result, "time")
    q_ref, qdot_ref = _reference(time)

    def joint_plot(number, title, law_list, column, unit, reference=None, derive=None):
        fig, axes = _figure(plt, title)
        for j, ax in zip(JOINTS, axes[:, 0]):
            if reference is not None:
                ax.plot(time, reference[:, j - 1], "k--", lw=1.2, label="reference")
            for law in law_list:  # the proposed law on top: a chattering band must not hide it
                values = derive(results[law], j) if derive else _series(results[law], column.format(j=j))
                ax.plot(time, values, lw=1.0, label=law, zorder=3 if law == PROPOSED else 2)
            ax.set_ylabel(f"joint {j} [{unit}]")
        _save(fig, f"fig{number:02d}_{title.lower().replace(' ', '_').replace(',', '')}", written)
        plt.close(fig)

    proposed = [PROPOSED] if PROPOSED in results else list(results)[:1]
    laws = list(results)

    def velocity_error(result, j):
        return _series(result, f"plant.qdot[{j}]") - qdot_ref[:, j - 1]

    joint_plot(4, "Position tracking", proposed, "plant.q[{j}]", "rad", q_ref)
    joint_plot(5, "Velocity tracking", proposed, "plant.qdot[{j}]", "rad/s", qdot_ref)
    fig, axes = _figure(plt, "Position and velocity tracking errors", 2, 2)
    for j in JOINTS:
        for law in proposed:
            axes[0, j - 1].plot(time, _series(results[law], f"controller.e[{j}]"), lw=1.0, label=law)
            axes[1, j - 1].plot(time, velocity_error(results[law], j), lw=1.0, label=law)
        axes[0, j - 1].set_title(f"joint {j}")
    axes[0, 0].set_ylabel("e [rad]")
    axes[1, 0].set_ylabel("de/dt [rad/s]")
    axes[1, 1].set_xlabel("time [s]")
    _save(fig, "fig06_tracking_errors", written)
    plt.close(fig)
    joint_plot(7, "Control torque", proposed, "controller.tau[{j}]", "N m")
    if PROPOSED in results:
        estimates = [c for c in results[PROPOSED].columns if c.startswith("controller.a_hat[")]
        fig, axes = _figure(plt, "Adaptive estimates", len(estimates))
        for i, (ax, column) in enumerate(zip(axes[:, 0], estimates)):
            ax.plot(time, _series(results[PROPOSED], column), lw=1.0, label=PROPOSED)
            ax.set_ylabel(f"{column.split('.', 1)[1]} [{ESTIMATE_UNITS[i]}]")
        _save(fig, "fig08_adaptive_estimates", written)
        plt.close(fig)
    joint_plot(9, "Sliding variables", proposed, "controller.s[{j}]", "rad/s")
    joint_plot(10, "Position tracking compared", laws, "plant.q[{j}]", "rad", q_ref)
    joint_plot(11, "Velocity tracking compared", laws, "plant.qdot[{j}]", "rad/s", qdot_ref)
    joint_plot(12, "Position tracking errors compared", laws, "controller.e[{j}]", "rad")
    joint_plot(13, "Control torques compared", laws, "controller.tau[{j}]", "N m")
    return written
