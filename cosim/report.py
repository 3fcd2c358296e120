"""Tables of IAE/ITAE/TV beside the paper's Table 3, as text and as JSON-ready dicts."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from fmu_src.metrics import TABLE3


def comparison_table(results: dict, horizon: float, tv_from: float = 0.5) -> str:
    """``results`` maps controller -> joint -> {"IAE", "ITAE", "TV"}."""
    head = (
        f"IAE and ITAE over [0, {horizon:g}] s beside the paper's Table 3; "
        f"TV = torque total variation per second after {tv_from:g} s\n"
        f"{'controller':<10} {'joint':<5} {'IAE':>9} {'paper':>9} {'diff':>8}"
        f" {'ITAE':>10} {'paper':>10} {'diff':>8} {'TV [N m/s]':>11}"
    )
    lines = [head]
    for law, joints in results.items():
        for joint, fig in joints.items():
            paper = TABLE3.get(law, {}).get(joint, {})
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


def write_atomically(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader sees the old file or the whole new one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: str | os.PathLike, results: dict) -> None:
    write_atomically(path, json.dumps(results, indent=2) + "\n")
